"""The native build: C FMUs generated from the model, with no Python at run time."""

from __future__ import annotations

import shutil
import subprocess
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.build import build_platform_binary
from fmpy.validation import validate_fmu
from quadcosim.fmus import FMUS
from quadcosim.orchestrator.cli import main
from quadcosim.orchestrator.component import Component, ComponentError

pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")


def extract(fmu: Path, folder: Path) -> Path:
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(folder)
    return folder


@pytest.mark.parametrize("component", list(FMUS))
def test_native_fmu_validates_and_needs_only_libc_and_libm(native_builds, tmp_path, component):
    fmu = native_builds(component, 1e-3, {})
    assert validate_fmu(str(fmu)) == []
    md = fmpy.read_model_description(str(fmu))
    assert md.coSimulation.needsExecutionTool is False
    assert md.coSimulation.canHandleVariableCommunicationStepSize is False
    assert md.coSimulation.canGetAndSetFMUstate
    assert float(md.defaultExperiment.stepSize) == 1e-3
    binary = extract(fmu, tmp_path) / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    libraries = [line.split()[0] for line in subprocess.run(["ldd", str(binary)], capture_output=True,
                                                           text=True, check=True).stdout.splitlines()]
    assert {name.split(".so")[0] for name in libraries} <= {"linux-vdso", "libc", "libm", "/lib64/ld-linux-x86-64"}


@pytest.mark.parametrize("component", list(FMUS))
def test_native_fmu_has_the_interface_of_the_pythonfmu_fmu(native_builds, fmu_paths, component):
    def interface(fmu: Path) -> tuple:
        md = fmpy.read_model_description(str(fmu))
        variables = [(v.name, v.valueReference, v.type, v.causality, v.variability, v.unit, v.description)
                     for v in md.modelVariables]
        structure = [[(u.variable.name, sorted(d.name for d in u.dependencies)) for u in unknowns]
                     for unknowns in (md.outputs, md.initialUnknowns)]
        return variables, structure
    assert interface(native_builds(component, 1e-3, {})) == interface(fmu_paths[component])


def run_both(fmu: Path, component: str, inputs: dict[str, float], steps: int, h: float) -> np.ndarray:
    with Component(fmu, component) as c:
        outputs = [v.name for v in c.variables.values() if v.causality == "output"]
        c.setup(0.0, parameters={"noise_variance": 0.0} if component.startswith("plant") else {})
        c.set(inputs)
        c.exit_initialization()
        rows = [c.get(outputs)]
        for k in range(steps):
            c.step(k * h, h)
            rows.append(c.get(outputs))
    return np.array(rows)


@pytest.mark.parametrize("component", list(FMUS))
def test_native_outputs_equal_pythonfmu_outputs(native_builds, fmu_paths, component):
    md = fmpy.read_model_description(str(fmu_paths[component]))
    rng = np.random.default_rng(4)
    inputs = {v.name: float(rng.normal()) for v in md.modelVariables if v.causality == "input"}
    native = run_both(native_builds(component, 1e-3, {}), component, inputs, 500, 1e-3)
    python = run_both(fmu_paths[component], component, inputs, 500, 1e-3)
    np.testing.assert_allclose(native, python, rtol=1e-12, atol=1e-12)


def test_native_fmu_refuses_another_step_size(native_builds):
    with Component(native_builds("human", 1e-3, {}), "human") as c:
        c.setup(0.0)
        c.exit_initialization()
        c.step(0.0, 1e-3)
        with pytest.raises(ComponentError, match=r"fmi2DoStep .*fmi2Error: communication step size 0\.002 "
                                                 r"is refused: this native FMU was built for 0\.001 s"):
            c.step(1e-3, 2e-3)


def test_compiled_in_parameters_are_fixed_and_name_the_rebuild(native_builds):
    fmu = native_builds("plant", 1e-3, {"m": 2.5})
    with Component(fmu, "plant") as c:
        c.setup(0.0, parameters={"m": 2.5, "noise_variance": 0.0})  # the built value is accepted
        with pytest.raises(ComponentError, match=r"parameter m = 3\.0 is refused: this native FMU was built with "
                                                 r"m = 2\.5; rebuild it with quadcosim build --native --set "
                                                 r"plant\.m=VALUE"):
            c.set({"m": 3.0})
        c.set({"Fx": 5.0})
        c.exit_initialization()
        for k in range(1000):
            c.step(k * 1e-3, 1e-3)
        assert c.get(["x"])[0] == pytest.approx(5.0 / 2.5 / 2, rel=1e-9)  # x = F t^2 / (2 m)


def test_fmpy_compile_rebuilds_the_binary_from_the_sources(native_builds, tmp_path):
    if shutil.which("cmake") is None:
        pytest.skip("cmake is not installed")
    original = native_builds("controller", 1e-3, {})
    folder = extract(original, tmp_path / "unpacked")
    shutil.rmtree(folder / "binaries")
    (tmp_path / "cmake").mkdir()
    build_platform_binary(folder, build_dir=tmp_path / "cmake")
    rebuilt = tmp_path / "rebuilt.fmu"
    with zipfile.ZipFile(rebuilt, "w") as zf:
        for path in folder.rglob("*"):
            if path.is_file():
                zf.write(path, path.relative_to(folder).as_posix())
    inputs = {"x": 0.3, "vy": -0.2, "theta": 0.01, "xr": 1.0, "azr": 0.5, "psir": 0.1}
    np.testing.assert_array_equal(run_both(rebuilt, "controller", inputs, 5, 1e-3),
                                  run_both(original, "controller", inputs, 5, 1e-3))


def test_run_native_builds_for_the_experiment_and_matches_pythonfmu(archive, cache, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    quiet = ["--set", "plant.noise_variance=0", "--stop-time", "3"]
    # fig6 needs K = 0, which the native admittance compiles in: --native builds it so
    assert main(["run", "fig6-force-k0", "--native", *quiet, "--out", "native"]) == 0
    assert len(list((cache / "native" / "fig6-force-k0").glob("*/quadcopter-native.ssp"))) == 1
    assert not (tmp_path / "build").exists()  # nothing is built into the working folder unasked
    assert main(["run", "fig6-force-k0", "--system", str(archive), *quiet, "--out", "python"]) == 0
    [native], [python] = ((tmp_path / folder).glob("fig6-force-k0--*.csv") for folder in ("native", "python"))
    native, python = (np.genfromtxt(csv, delimiter=",", names=True, deletechars="") for csv in (native, python))
    for name in ("plant.x", "plant.y", "estimator.Fx", "admittance.xr"):
        np.testing.assert_allclose(native[name], python[name], atol=1e-9, rtol=0)
