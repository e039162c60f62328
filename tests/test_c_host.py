"""The pythonfmu FMUs in a host that is not a Python process: a small FMI 2.0 host written in C."""

from __future__ import annotations

import shutil
import subprocess
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest

from fmus import FMUS, shim
from orchestrator.component import Component

HOST_SOURCE = Path(__file__).parent / "c_host" / "fmi2_host.c"
pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")
# The native FMUs need no Python at all, the pythonfmu FMUs load the one that built them.


@pytest.fixture(scope="module")
def host(tmp_path_factory: pytest.TempPathFactory) -> Path:
    binary = tmp_path_factory.mktemp("host") / "fmi2_host"
    headers = Path(fmpy.__file__).parent / "c-code"
    subprocess.run(["cc", "-std=c99", "-Wall", "-O1", f"-I{headers}", str(HOST_SOURCE), "-o", str(binary), "-ldl"],
                   check=True)
    return binary


def run_in_c(host: Path, fmu: Path, folder: Path, steps: int, h: float, inputs: dict[int, float],
             outputs: list[int], wrapper: tuple[str, ...] = ()) -> subprocess.CompletedProcess:
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(folder)
    identifier = fmpy.read_model_description(str(fmu)).coSimulation.modelIdentifier
    args = [*wrapper, str(host), str(folder), identifier, str(steps), repr(h),
            *[f"{vr}={value!r}" for vr, value in inputs.items()], "--", *map(str, outputs)]
    # no environment at all: a pythonfmu FMU must find its Python by itself
    return subprocess.run(args, capture_output=True, text=True, timeout=300, env={})


@pytest.mark.parametrize("build", ["pythonfmu", "native"])
@pytest.mark.parametrize("component", list(FMUS))
def test_fmu_runs_in_a_c_host_with_the_same_numbers_as_under_fmpy(host, fmu_paths, native_builds, tmp_path,
                                                                  component, build):
    if build == "pythonfmu" and shim.shared_libpython() is None:
        pytest.skip("this Python has no shared libpython for a C host to load")
    fmu = fmu_paths[component] if build == "pythonfmu" else native_builds(component, 1e-3, {})
    md = fmpy.read_model_description(str(fmu))
    inputs = {v.valueReference: 0.1 * (i + 1) for i, v in enumerate(md.modelVariables) if v.causality == "input"}
    outputs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    steps, h = 300, 1e-3
    process = run_in_c(host, fmu, tmp_path / "fmu", steps, h, inputs, outputs)
    assert process.returncode == 0, process.stderr[-1000:]
    in_c = {int(vr): float(value) for vr, value in (line.split() for line in process.stdout.splitlines())}

    with Component(fmu, component) as c:
        names = {v.valueReference: v.name for v in md.modelVariables}
        c.setup(0.0)
        c.set({names[vr]: value for vr, value in inputs.items()})
        c.exit_initialization()
        for k in range(steps):
            c.step(k * h, h)
        in_python = dict(zip(outputs, c.get([names[vr] for vr in outputs])))
    np.testing.assert_allclose([in_c[vr] for vr in outputs], [in_python[vr] for vr in outputs],
                               rtol=1e-12, atol=1e-12)


def test_refusal_in_a_c_host_is_fmi2_error(host, fmu_paths, tmp_path):
    if shim.shared_libpython() is None:
        pytest.skip("this Python has no shared libpython for a C host to load")
    md = fmpy.read_model_description(str(fmu_paths["plant"]))
    m = next(v.valueReference for v in md.modelVariables if v.name == "m")
    process = run_in_c(host, fmu_paths["plant"], tmp_path / "fmu", 10, 1e-3, {m: -1.0}, [])
    assert process.returncode == 1
    assert "parameter m = -1.0 is refused" in process.stderr
    assert "fmi2ExitInitializationMode(c) returned 3" in process.stderr  # fmi2Error


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed")
def test_native_fmu_in_the_c_host_is_clean_under_valgrind(host, native_builds, tmp_path):
    fmu = native_builds("admittance", 1e-3, {})
    md = fmpy.read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    valgrind = (shutil.which("valgrind"), "--error-exitcode=1", "--leak-check=full", "--errors-for-leak-kinds=definite")
    process = run_in_c(host, fmu, tmp_path / "fmu", 200, 1e-3, {vr["Fx"]: 1.0, vr["xd"]: 0.5},
                       [vr["xr"], vr["axr"]], wrapper=valgrind)
    assert process.returncode == 0, process.stderr[-2000:]
    assert "ERROR SUMMARY: 0 errors" in process.stderr
