"""The engine on its own: it imports nothing of the study, and runs an SSP system that is not the study's.

The system is two of the tests' first-order lags (``fmus_for_tests/first_order_lag.py``) in a loop,

    tau_a y_a' = k_a y_b - y_a,    tau_b y_b' = k_b y_a - y_b,

written as an SSD by hand and run through `quadcosim.orchestrator.engine.simulate` alone.  Its
truth is analytic: with Y = (y_a, y_b), Y' = A Y and Y(t) = expm(A t) Y(0).  Each lag integrates
its own equation exactly for its input held over a step, so the co-simulation at step h is the
recurrence Y_{k+1} = M Y_k with M = diag(a) + diag((1 - a) k) P, a = exp(-h / tau) and P the swap of
the two lags; M^k Y(0) is its exact solution, and it converges to expm(A t) Y(0) like h.
"""

from __future__ import annotations

import ast
import shutil
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm

from quadcosim.orchestrator.engine import RunOptions, simulate

ENGINE = Path(__file__).resolve().parents[1] / "orchestrator" / "engine"
#: What an engine module may import of quadcosim: the engine itself and the atomic file writes.
ALLOWED = ("quadcosim.orchestrator.engine", "quadcosim.atomic")

TAU = {"a": 0.5, "b": 0.2}
K = {"a": 0.8, "b": -1.5}
Y0 = {"a": 1.0, "b": -0.5}
STOP = 2.0


def _imported(source: str, package: str = "quadcosim.orchestrator.engine") -> list[str]:
    """The absolute names of the modules that ``source``, a module of ``package``, imports, wherever in it (a
    function's import too); ``from .. import x`` names the module ``x`` of the parent package."""
    names = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = package.rsplit(".", node.level - 1)[0] if node.level else ""
            if node.module is None:
                names += [f"{base}.{alias.name}" for alias in node.names]
            else:
                names.append(f"{base}.{node.module}" if base else node.module)
    return names


@pytest.mark.parametrize("module", sorted(p.name for p in ENGINE.glob("*.py")))
def test_no_engine_module_imports_the_study_or_the_fmus(module):
    ours = [n for n in _imported((ENGINE / module).read_text()) if n.split(".")[0] == "quadcosim"]
    beyond = [n for n in ours if not n.startswith(ALLOWED)]
    assert beyond == [], f"{module} reaches above the engine: {beyond}"


def test_the_import_reader_resolves_what_would_reach_above_the_engine():
    source = ("from .. import builds\nfrom ...fmus import model\nfrom .structure import read_ssd\n"
              "def later():\n    from ..figures import figure\n")
    assert sorted(_imported(source)) == ["quadcosim.fmus", "quadcosim.orchestrator.builds",
                                         "quadcosim.orchestrator.engine.structure", "quadcosim.orchestrator.figures"]


def _loop_ssd(folder: Path, fmu: Path) -> Path:
    """An SSD of the two lags in a loop, their FMUs copied beside it."""
    for name in TAU:
        shutil.copy(fmu, folder / f"{name}.fmu")
    components = "".join(f"""
      <ssd:Component name="{name}" source="{name}.fmu" type="application/x-fmu-sharedlibrary">
        <ssd:Connectors>
          <ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
      </ssd:Component>""" for name in TAU)
    ssd = folder / "SystemStructure.ssd"
    ssd.write_text(f"""<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" version="1.0" name="lags">
  <ssd:System name="loop">
    <ssd:Elements>{components}
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="a" startConnector="y" endElement="b" endConnector="u"/>
      <ssd:Connection startElement="b" startConnector="y" endElement="a" endConnector="u"/>
    </ssd:Connections>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0" stopTime="{STOP}"/>
</ssd:SystemStructureDescription>
""")
    return ssd


def _parameters() -> dict[str, float]:
    return {f"{name}.{p}": value[name] for name in TAU for p, value in (("tau", TAU), ("k", K), ("y0", Y0))}


def _A() -> np.ndarray:
    return np.array([[-1 / TAU["a"], K["a"] / TAU["a"]], [K["b"] / TAU["b"], -1 / TAU["b"]]])


def _continuous(time: np.ndarray) -> np.ndarray:
    """expm(A t) Y(0) at each t: the loop's analytic solution."""
    A, Y = _A(), np.array([Y0["a"], Y0["b"]])
    return np.array([expm(A * t) @ Y for t in time])


def _zero_order_hold(h: float, n: int) -> np.ndarray:
    """M^k Y(0), k = 0 … n: the co-simulation's own exact solution."""
    a = np.array([np.exp(-h / TAU[name]) for name in TAU])
    gain = (1 - a) * np.array([K[name] for name in TAU])
    M = np.diag(a) + np.diag(gain) @ np.array([[0.0, 1.0], [1.0, 0.0]])
    Y, out = np.array([Y0["a"], Y0["b"]]), []
    for _ in range(n + 1):
        out.append(Y)
        Y = M @ Y
    return np.array(out)


@pytest.fixture(params=["pythonfmu", "native"])
def lag_fmu(request, fmu_paths, native_builds) -> Path:
    if request.param == "native":
        if shutil.which("cc") is None:
            pytest.skip("no C compiler for the native build")
        return native_builds("first_order_lag")
    return fmu_paths["first_order_lag"]


@pytest.mark.parametrize("step", [1e-2, 1e-3])
def test_the_engine_co_simulates_a_loop_of_two_lags_to_its_analytic_solution(tmp_path, lag_fmu, step):
    result = simulate(_loop_ssd(tmp_path, lag_fmu), options=RunOptions(step_size=step, progress=False),
                      overrides=_parameters())
    Y = np.column_stack([result["a.y"], result["b.y"]])
    n = round(STOP / step)
    np.testing.assert_allclose(result.time, np.arange(n + 1) * step, rtol=0, atol=1e-12)
    np.testing.assert_allclose(Y, _zero_order_hold(step, n), rtol=0, atol=1e-12)
    # the zero-order hold deviates from the continuous loop like h: within a few h of the solution's scale
    deviation = np.abs(Y - _continuous(result.time)).max()
    assert deviation < 2 * step * np.abs(_A()).max() * max(abs(v) for v in Y0.values())
    assert deviation > 0.05 * step


def test_the_engines_continuous_time_master_integrates_the_loop_to_its_analytic_solution(tmp_path, native_builds):
    if shutil.which("cc") is None:
        pytest.skip("no C compiler for the native build")
    result = simulate(_loop_ssd(tmp_path, native_builds("first_order_lag")),
                      options=RunOptions(step_size=1e-2, interface="me", progress=False), overrides=_parameters())
    Y = np.column_stack([result["a.y"], result["b.y"]])
    np.testing.assert_allclose(Y, _continuous(result.time), rtol=0, atol=1e-7)


def _parameters_of(function: ast.FunctionDef) -> int:
    a = function.args
    names = [*a.posonlyargs, *a.args, *a.kwonlyargs]
    return len(names) - (1 if names and names[0].arg in ("self", "cls") else 0)


#: The one public function allowed more: quadcosim.simulate's keywords, a layer over RunOptions and Setting.
KEYWORD_LAYER = {("experiments.py", "simulate")}


def test_no_public_function_of_the_engine_or_the_study_takes_more_than_eight_parameters():
    too_many = [(path.name, node.name, _parameters_of(node))
                for path in sorted(ENGINE.parent.rglob("*.py"))
                for node in ast.walk(ast.parse(path.read_text()))
                if isinstance(node, ast.FunctionDef) and not node.name.startswith("_")
                and _parameters_of(node) > 8 and (path.name, node.name) not in KEYWORD_LAYER]
    assert too_many == []
