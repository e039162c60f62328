"""The native build: C FMUs with no Python at run time, held to the pythonfmu FMUs."""

from __future__ import annotations

import ctypes
import shutil
import subprocess
import zipfile
from collections.abc import Sequence
from pathlib import Path
from xml.etree import ElementTree

import fmpy
import numpy as np
import pytest
from conftest import DECLARED_FOR_TESTS, QUIET, QUIET_SET, UNDER_TEST, declared_interface, extract_member, linux_exports
from fmpy.build import build_platform_binary
from fmpy.fmi2 import fmi2Error, fmi2OK, fmi2ValueReference
from fmpy.validation import validate_fmu

from quadcosim.fmus import FMUS, model
from quadcosim.fmus.declarations import INTERFACES
from quadcosim.fmus.native import build as native
from quadcosim.orchestrator import builds
from quadcosim.orchestrator.cli import main
from quadcosim.orchestrator.engine.component import ComponentError
from quadcosim.orchestrator.engine.loading import open_component

pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")


def extract(fmu: Path, folder: Path) -> Path:
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(folder)
    return folder


@pytest.mark.parametrize("component", UNDER_TEST)
def test_native_fmu_validates_and_needs_only_libc_and_libm(native_builds, tmp_path, component):
    fmu = native_builds(component)
    assert validate_fmu(str(fmu)) == []
    md = fmpy.read_model_description(str(fmu))
    assert md.coSimulation.needsExecutionTool is False
    assert md.coSimulation.canHandleVariableCommunicationStepSize is True
    assert md.coSimulation.canGetAndSetFMUstate
    assert float(md.defaultExperiment.stepSize) == 1e-3
    binary = extract(fmu, tmp_path) / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    libraries = [line.split()[0] for line in subprocess.run(["ldd", str(binary)], capture_output=True,
                                                           text=True, check=True).stdout.splitlines()]
    assert {name.split(".so")[0] for name in libraries} <= {"linux-vdso", "libc", "libm", "/lib64/ld-linux-x86-64"}


@pytest.mark.parametrize("component", list(FMUS))
def test_native_fmu_has_the_interface_of_the_pythonfmu_fmu(native_builds, fmu_paths, component):
    def interface(fmu: Path) -> tuple:
        """The variables and their dependencies, without the native FMU's continuous states (Model Exchange)."""
        md = fmpy.read_model_description(str(fmu))
        variables = [(v.name, v.valueReference, v.type, v.causality, v.variability, v.unit, v.description)
                     for v in md.modelVariables if v.causality != "local"]
        structure = [[(u.variable.name, sorted(d.name for d in u.dependencies)) for u in unknowns
                      if u.variable.causality == "output"] for unknowns in (md.outputs, md.initialUnknowns)]
        return variables, structure
    assert interface(native_builds(component)) == interface(fmu_paths[component])


def drive(fmu: Path, component: str, steps: Sequence[float], inputs: Sequence[dict[str, float]],
          parameters: dict[str, object] | None = None) -> np.ndarray:
    """Every output at the start and after each step: ``inputs[0]`` set before initialisation ends,
    ``inputs[k]`` before step k (of length ``steps[k]``)."""
    with open_component(fmu, component) as c:
        outputs = [v.name for v in c.variables.values() if v.causality == "output"]
        quiet = QUIET if component.startswith("plant") else {}
        c.setup(0.0, parameters={**quiet, **(parameters or {})})
        c.set(inputs[0])
        c.exit_initialization()
        rows, t = [c.get(outputs)], 0.0
        for h, values in zip(steps, inputs):
            c.set(values)
            c.step(t, h)
            t += h
            rows.append(c.get(outputs))
    return np.array(rows)


def run_steps(fmu: Path, component: str, inputs: dict[str, float], steps: int, h: float,
              parameters: dict[str, object] | None = None) -> np.ndarray:
    """`drive` with the inputs held and a constant step."""
    return drive(fmu, component, [h] * steps, [inputs] * steps, parameters)


@pytest.mark.parametrize("component", list(FMUS))
def test_native_outputs_equal_pythonfmu_outputs(native_builds, fmu_paths, component):
    md = fmpy.read_model_description(str(fmu_paths[component]))
    rng = np.random.default_rng(4)
    inputs = {v.name: float(rng.normal()) for v in md.modelVariables if v.causality == "input"}
    native = run_steps(native_builds(component), component, inputs, 500, 1e-3)
    python = run_steps(fmu_paths[component], component, inputs, 500, 1e-3)
    np.testing.assert_allclose(native, python, rtol=1e-12, atol=1e-12)


#: Parameters that the native FMUs compute their matrices from, changed from the defaults.
CHANGED = {
    "plant": {"m": 1.3, "Ix": 0.2, "T1": 0.004, "T2": 0.002, "g": 9.7},
    "estimator": {"m": 2.4, "Iz": 1.4, "T2": 0.003, "W_state": 50.0, "W_force": 2000.0, "V_position": 0.5},
    "admittance": {"Mx": 0.7, "My": 4.0, "Dz": 2.5, "Kx": 0.0, "Ky": 3.0, "track_desired_motion": True},
    "plant_nonlinear": {"m": 2.2, "Iy": 0.4, "variant": 1, "Omega_r": 70.0, "max_substep": 2e-4},
}


@pytest.mark.parametrize("component", list(CHANGED))
@pytest.mark.parametrize("h", [1e-3, 4e-3])
def test_native_fmu_takes_other_parameters_and_steps_with_the_pythonfmu_outputs(native_builds, fmu_paths,
                                                                                component, h):
    md = fmpy.read_model_description(str(fmu_paths[component]))
    rng = np.random.default_rng(5)
    inputs = {v.name: 0.1 * float(rng.normal()) for v in md.modelVariables if v.causality == "input"}
    native = run_steps(native_builds(component), component, inputs, 300, h, CHANGED[component])
    python = run_steps(fmu_paths[component], component, inputs, 300, h, CHANGED[component])
    np.testing.assert_allclose(native, python, rtol=1e-10, atol=1e-10)


def test_native_fmu_takes_a_step_that_changes_from_step_to_step(native_builds, fmu_paths):
    """canHandleVariableCommunicationStepSize: each new step size gets its own discretisation."""
    steps = np.random.default_rng(6).choice([1e-4, 1e-3, 2e-3, 7.5e-3], size=400)
    times = np.concatenate([[0.0], np.cumsum(steps)])
    rows = {}
    for build, fmu in (("native", native_builds("estimator")), ("pythonfmu", fmu_paths["estimator"])):
        with open_component(fmu, "estimator") as c:
            c.setup(0.0)
            c.exit_initialization()
            out = []
            for k, h in enumerate(steps):
                c.set({"T": np.sin(times[k]), "meas_x": 0.1 * times[k], "meas_theta": -0.01})
                c.step(times[k], h)
                out.append(c.get(["x", "vx", "theta", "Fx"]))
        rows[build] = np.array(out)
    np.testing.assert_allclose(rows["native"], rows["pythonfmu"], rtol=1e-10, atol=1e-10)


def test_native_build_with_set_changes_the_default_only(native_builds):
    fmu = native_builds("plant", {"m": 2.5})
    [m] = [v for v in fmpy.read_model_description(str(fmu)).modelVariables if v.name == "m"]
    assert float(m.start) == 2.5
    for mass in (None, 3.0):
        with open_component(fmu, "plant") as c:
            c.setup(0.0, parameters={**QUIET, **({"m": mass} if mass else {})})
            c.set({"Fx": 5.0})
            c.exit_initialization()
            for k in range(1000):
                c.step(k * 1e-3, 1e-3)
            assert c.get(["x"])[0] == pytest.approx(5.0 / (mass or 2.5) / 2, rel=1e-9)  # x = F t^2 / (2 m)


@pytest.mark.parametrize("fmi_version", [2, pytest.param(3, marks=pytest.mark.slow)])
def test_fmpy_compile_rebuilds_the_binary_from_the_sources(native_builds, request, tmp_path, fmi_version):
    """fmpy's own build (CMake) from the sources the FMU lists: its model description's in FMI 2.0, its
    ``sources/buildDescription.xml`` in FMI 3.0."""
    if shutil.which("cmake") is None:
        pytest.skip("cmake is not installed")
    original = request.getfixturevalue("fmi3_fmus")["controller"] if fmi_version == 3 else native_builds("controller")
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
    np.testing.assert_array_equal(run_steps(rebuilt, "controller", inputs, 5, 1e-3),
                                  run_steps(original, "controller", inputs, 5, 1e-3))


@pytest.mark.parametrize("fmi_version", [2, pytest.param(3, marks=pytest.mark.slow)])
def test_the_sources_alone_rebuild_the_binary_with_a_plain_cc(native_builds, request, tmp_path, fmi_version):
    """``sources/`` is complete: the files the model description (FMI 2.0) or ``sources/buildDescription.xml``
    (FMI 3.0) lists, compiled by ``cc`` with no option but those any shared library needs, give the FMU's
    outputs bit for bit."""
    original = request.getfixturevalue("fmi3_fmus")["estimator"] if fmi_version == 3 else native_builds("estimator")
    folder = extract(original, tmp_path / "unpacked")
    md = fmpy.read_model_description(str(original))
    platform = "x86_64-linux" if fmi_version == 3 else "linux64"
    binary = folder / "binaries" / platform / f"{md.coSimulation.modelIdentifier}.so"
    binary.unlink()
    listed = (ElementTree.parse(folder / "sources" / "buildDescription.xml").findall(".//SourceFile")
              if fmi_version == 3 else ElementTree.parse(folder / "modelDescription.xml").findall(
                  "CoSimulation/SourceFiles/File"))
    sources = [str(folder / "sources" / f.get("name")) for f in listed]
    subprocess.run(["cc", "-shared", "-fPIC", *sources, "-o", str(binary), "-lm"], check=True)
    rebuilt = tmp_path / "rebuilt.fmu"
    with zipfile.ZipFile(rebuilt, "w") as zf:
        for path in folder.rglob("*"):
            if path.is_file():
                zf.write(path, path.relative_to(folder).as_posix())
    inputs = {"T": 9.9, "p_cmd": 0.01, "meas_x": 0.2, "meas_theta": -0.01}
    np.testing.assert_array_equal(run_steps(rebuilt, "estimator", inputs, 50, 1e-3),
                                  run_steps(original, "estimator", inputs, 50, 1e-3))


def lief_macho():
    return pytest.importorskip("lief", reason="pip install lief: it reads the macOS binaries").MachO


def assert_exports_and_links_libsystem_alone(binary: object, exported: set[str]) -> None:
    """A Mach-O ``binary`` (as LIEF reads it) exports every function of ``exported``, loads libSystem alone, and
    takes every symbol it does not define from it."""
    macho = lief_macho()
    assert {f"_{name}" for name in exported} <= {symbol.name for symbol in binary.exported_symbols}
    loaded = [command.name for command in binary.libraries if command.command == macho.LoadCommand.TYPE.LOAD_DYLIB]
    assert loaded == ["/usr/lib/libSystem.B.dylib"]
    defined = {symbol.name for symbol in binary.exported_symbols}
    undefined = [s for s in binary.imported_symbols if s.name not in defined]
    assert undefined and all(s.has_binding_info and s.binding_info.library.name == "/usr/lib/libSystem.B.dylib"
                             for s in undefined), [s.name for s in undefined]


@pytest.mark.parametrize("component", list(FMUS))
def test_darwin64_binary_is_universal_exports_fmi2_and_links_libsystem_alone(native_builds, tmp_path, component):
    """macOS cannot run here: each darwin64 binary is checked as a file.  One universal binary with an x86_64
    and an arm64 slice; each exports every fmi2 function the linux64 binary does, loads libSystem alone, and
    takes every symbol it does not define from it."""
    macho = lief_macho()
    fmu = native_builds(component, every_platform=True)
    identifier = fmpy.read_model_description(str(fmu)).coSimulation.modelIdentifier
    folder = extract(fmu, tmp_path)
    dylib = folder / "binaries" / "darwin64" / f"{identifier}.dylib"
    if not dylib.exists():
        pytest.skip("no darwin64 binary: pip install ziglang")
    exported = linux_exports(fmu, tmp_path / "linux")
    assert {"fmi2Instantiate", "fmi2DoStep", "fmi2SerializeFMUstate"} <= exported
    universal = macho.parse(str(dylib))
    slices = [universal.at(k) for k in range(universal.size)]
    assert sorted(str(b.header.cpu_type) for b in slices) == ["CPU_TYPE.ARM64", "CPU_TYPE.X86_64"]
    for binary in slices:
        assert_exports_and_links_libsystem_alone(binary, exported)


@pytest.mark.slow
@pytest.mark.parametrize("platform, cpu", [("x86_64-darwin", "CPU_TYPE.X86_64"), ("aarch64-darwin", "CPU_TYPE.ARM64")])
@pytest.mark.parametrize("component", list(FMUS))
def test_fmi3_darwin_binaries_are_of_their_cpu_export_fmi3_and_link_libsystem_alone(fmi3_fmus, tmp_path, component,
                                                                                    platform, cpu):
    """FMI 3.0 has a folder per CPU: each holds a Mach-O of that CPU alone, checked as darwin64's slices are."""
    fmu = fmi3_fmus[component]
    identifier = fmpy.read_model_description(str(fmu)).coSimulation.modelIdentifier
    if platform not in {p.name for p in native.platforms(fmi_version=3)[0]}:
        pytest.skip(f"no {platform} binary: pip install ziglang")
    dylib = extract_member(fmu, f"binaries/{platform}/{identifier}.dylib", tmp_path)
    fat = lief_macho().parse(str(dylib))
    assert fat.size == 1 and str(fat.at(0).header.cpu_type) == cpu
    exported = linux_exports(fmu, tmp_path / "linux")
    assert {"fmi3InstantiateCoSimulation", "fmi3DoStep", "fmi3GetFloat64"} <= exported
    assert_exports_and_links_libsystem_alone(fat.at(0), exported)


def test_run_native_uses_one_build_for_every_experiment(archive, cache, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    quiet = [*QUIET_SET, "--stop-time", "3"]
    for experiment in ("fig6-force-k0", "fig7-force-k09"):  # K = 0 and K = 0.9 from one archive
        assert main(["run", experiment, "--native", *quiet, "--out", "native"]) == 0
        assert main(["run", experiment, "--system", str(archive), *quiet, "--out", "python"]) == 0
    assert list(builds.cached_build(native=True).glob("*.ssp")) != []  # the cache's build
    assert not (tmp_path / "build").exists()  # nothing is built into the working folder unasked
    for experiment in ("fig6-force-k0", "fig7-force-k09"):
        [native], [python] = ((tmp_path / folder).glob(f"{experiment}--*.csv") for folder in ("native", "python"))
        native, python = (np.genfromtxt(csv, delimiter=",", names=True, deletechars="") for csv in (native, python))
        for name in ("plant.x", "plant.y", "estimator.Fx", "admittance.xr"):
            np.testing.assert_allclose(native[name], python[name], atol=1e-9, rtol=0)


# -- the rules written in both languages, driven over random inputs -------------------------

@pytest.mark.parametrize("mode", [0, 1, 2])
@pytest.mark.parametrize("seed", range(3))
def test_switch_and_dwell_rules_are_the_same_in_both_builds(native_builds, fmu_paths, mode, seed):
    """model.switch_force and model.DwellSwitch against admittance.c, with F^ hovering about the threshold."""
    rng = np.random.default_rng(seed)
    threshold, dwell = float(rng.uniform(0.1, 1.0)), float(rng.uniform(0.0, 0.02))
    parameters = {"switch_mode": mode, "threshold": threshold, "dwell": dwell}
    steps = rng.choice([5e-4, 1e-3, 3e-3], size=600)
    F = np.zeros(3)
    inputs = []
    for _ in steps:
        if rng.random() < 0.1:  # a new estimate now and then, near the threshold, of either sign
            F = threshold * rng.normal(0.0, 1.2, size=3)
        inputs.append(dict(zip(("Fx", "Fy", "Fz"), F.tolist())))
    native = drive(native_builds("admittance"), "admittance", steps, inputs, parameters)
    python = drive(fmu_paths["admittance"], "admittance", steps, inputs, parameters)
    np.testing.assert_allclose(native, python, rtol=1e-10, atol=1e-12)
    applied = python[:, -3:]
    assert np.any(applied != 0) and np.any(applied == 0)  # the switch did switch


@pytest.mark.parametrize("seed", range(5))
def test_push_rule_is_the_same_in_both_builds(native_builds, fmu_paths, seed):
    """model.push against human.c: edges on the time grid, or just off it within and beyond the tolerance."""
    rng = np.random.default_rng(seed)
    offsets = [0.0, 3e-10, -3e-10, 2e-6, -2e-6]
    start = round(float(rng.uniform(0.01, 0.3)), 3) + float(rng.choice(offsets))
    end = start + round(float(rng.uniform(0.01, 0.3)), 3) + float(rng.choice(offsets))
    parameters = {"t_start": start, "t_end": end, "amplitude_x": float(rng.normal()), "amplitude_z": -1.0}
    steps = rng.choice([5e-4, 1e-3, 2e-3], size=500)
    inputs = [{}] * len(steps)
    native = drive(native_builds("human"), "human", steps, inputs, parameters)
    python = drive(fmu_paths["human"], "human", steps, inputs, parameters)
    np.testing.assert_array_equal(native, python)
    assert np.any(python[:, 2] != 0) and np.any(python[:, 2] == 0)


@pytest.mark.parametrize("sample_time", [1e-3, 2.5e-3, 7e-3, 0.0101])
def test_noise_sample_times_are_the_same_in_both_builds(native_builds, fmu_paths, sample_time):
    """The native plant draws its own stream, not numpy's, but a new sample at the same instants."""
    rng = np.random.default_rng(int(sample_time * 1e4))
    steps = rng.choice([1e-3, 4e-3, 1.3e-3, 2.5e-3], size=400)
    parameters = {"noise_variance_position": 1e-3, "noise_variance_attitude": 1e-3, "noise_sample_time": sample_time,
                  "seed": 3}
    inputs = [{}] * len(steps)
    changed = {}
    for build, fmu in (("native", native_builds("plant")), ("pythonfmu", fmu_paths["plant"])):
        rows = drive(fmu, "plant", steps, inputs, parameters)
        noise = rows[:, model.N_STATES:] - rows[:, list(model.MEASURED_STATES)]
        changed[build] = np.any(np.diff(noise, axis=0) != 0, axis=1)
    np.testing.assert_array_equal(changed["native"], changed["pythonfmu"])
    assert 0 < changed["pythonfmu"].sum() < len(steps) or sample_time == 1e-3


def test_every_entry_point_checks_its_instance_and_its_pointers(native_builds):
    """As Reference-FMUs do: a NULL instance is fmi2Error, and a NULL array or out-pointer is a refusal that
    names the call and the argument, never a crash.  Each refusal leaves the instance terminated (FMI's error
    state): it is restored from a state taken before each call."""
    with open_component(native_builds("plant"), "plant") as c:
        c.setup(0.0)
        c.exit_initialization()
        dll, instance = c.fmu.dll, c.fmu.component
        before = c.get_state()
        assert dll.fmi2DoStep(None, 0.0, 0.01, 1) == fmi2Error
        assert dll.fmi2GetReal(None, None, 0, None) == fmi2Error
        refused = {
            "fmi2GetReal is refused: its argument vr is NULL": lambda: dll.fmi2GetReal(instance, None, 1, None),
            "fmi2SetReal is refused: its argument values is NULL": lambda: dll.fmi2SetReal(
                instance, (fmi2ValueReference * 1)(0), 1, None),
            "fmi2GetInteger is refused: its argument vr is NULL": lambda: dll.fmi2GetInteger(instance, None, 2, None),
            "fmi2SetBoolean is refused: its argument vr is NULL": lambda: dll.fmi2SetBoolean(instance, None, 1, None),
            "fmi2GetFMUstate is refused: its argument state is NULL": lambda: dll.fmi2GetFMUstate(instance, None),
            "fmi2SerializedFMUstateSize is refused: its argument size is NULL": lambda: dll.fmi2SerializedFMUstateSize(
                instance, None, None),
            "fmi2DeSerializeFMUstate is refused: its argument bytes is NULL": lambda: dll.fmi2DeSerializeFMUstate(
                instance, None, 8, None),
            "fmi2GetRealStatus is refused: its argument value is NULL": lambda: dll.fmi2GetRealStatus(
                instance, 0, None),
        }
        for message, call in refused.items():
            c.set_state(before)
            assert call() == fmi2Error, message
            assert c.messages[-1] == (fmi2Error, message)
        c.set_state(before)
        assert dll.fmi2GetReal(instance, None, 0, None) == fmi2OK  # no values: nothing to point at
        c.step(0.0, 0.01)  # and the instance runs on


#: Each native FMU's discrete state beyond its continuous states (its ``ModelData``, fmus/native/*_data.h), as
#: ctypes lays C structs out.
_VEHICLE_DATA = [("rng", ctypes.c_uint64), ("index", ctypes.c_int64), ("sample_time", ctypes.c_double),
                 ("sample", ctypes.c_double * 6)]
MODEL_DATA = {"plant": _VEHICLE_DATA, "plant_nonlinear": _VEHICLE_DATA,
              "admittance": [("switch_on", ctypes.c_int), ("elapsed", ctypes.c_double),
                             ("dwell_since", ctypes.c_double), ("passing", ctypes.c_int * 3)],
              "human": [("push_on", ctypes.c_int)]}


@pytest.mark.parametrize("component", UNDER_TEST)
def test_a_native_fmus_serialised_state_is_the_runtimes_part_and_its_models_own(native_builds, component):
    """The size of a serialised state: a header of three 64-bit words, then the runtime's State, whose model part
    is the component's own ModelData alone (an empty one holds a char), laid out as C lays it out."""
    from quadcosim.fmus.native.generate import NATIVE_MODELS

    native = DECLARED_FOR_TESTS.get(component) or NATIVE_MODELS[component]
    interface = declared_interface(component) if component in DECLARED_FOR_TESTS else INTERFACES[component]

    class ModelData(ctypes.Structure):
        _fields_ = MODEL_DATA.get(component, [("unused", ctypes.c_char)])

    class State(ctypes.Structure):
        _fields_ = [("v", ctypes.c_double * len(interface.variables)),
                    ("x", ctypes.c_double * max(native.n_states, 1)), ("time", ctypes.c_double),
                    ("start_time", ctypes.c_double), ("state", ctypes.c_int), ("model_exchange", ctypes.c_int),
                    ("m", ModelData)]

    fmu = native_builds(component)
    with open_component(fmu, component) as c:
        c.setup(0.0)
        c.exit_initialization()
        serialised = bytes(c.fmu.serializeFMUstate(c.get_state()))
    assert len(serialised) == 3 * 8 + ctypes.sizeof(State)


def _stand_in(folder: Path, ziglang: bool = False, cc: bool = False) -> dict[str, str]:
    """An environment whose ``ziglang`` (a Python package) or ``cc`` (on PATH) is a stand-in that fails."""
    import os
    import sys

    folder.mkdir(parents=True)
    if ziglang:
        (folder / "ziglang").mkdir()
        (folder / "ziglang" / "__init__.py").write_text("")
        (folder / "ziglang" / "__main__.py").write_text("import sys\nsys.exit(126)\n")
    if cc:
        (folder / "cc").write_text("#!/bin/sh\necho 'cc: error: a stand-in that fails' >&2\nexit 1\n")
        (folder / "cc").chmod(0o755)
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(folder), *sys.path]),
            "PATH": os.pathsep.join([str(folder), os.environ["PATH"]]) if cc else os.environ["PATH"]}


def _build(tmp_path: Path, environment: dict[str, str]) -> subprocess.CompletedProcess:
    import sys

    return subprocess.run([sys.executable, "-m", "quadcosim", "build", "--native", "--out", "out"], cwd=tmp_path,
                          env=environment, capture_output=True, text=True, timeout=600)


ON_LINUX = pytest.mark.skipif(fmpy.platform_tuple != "x86_64-linux", reason="the platforms named are a Linux host's")


@ON_LINUX
@pytest.mark.slow  # a whole build
def test_a_failing_cross_compiler_leaves_its_platform_out_in_one_line_and_the_hosts_binary_is_built(tmp_path):
    process = _build(tmp_path, _stand_in(tmp_path / "stand-in", ziglang=True))
    assert process.returncode == 0 and "Traceback" not in process.stderr, process.stderr
    warned = [line for line in process.stderr.splitlines() if line.startswith("quadcosim: warning: zig failed")]
    assert warned and all(": exit status 126; the FMUs carry no " in line for line in warned)
    assert "darwin64 binary (target x86_64-darwin)" in process.stderr  # Linux builds macOS's with zig alone
    assert "none for " in process.stderr and "darwin64 (zig failed)" in process.stderr.splitlines()[-1]
    for fmu in FMUS:
        with zipfile.ZipFile(tmp_path / "out" / f"{fmu}.fmu") as zf:
            folders = {Path(name).parts[1] for name in zf.namelist() if name.startswith("binaries/")}
        assert "linux64" in folders and "darwin64" not in folders


@ON_LINUX
def test_a_failing_host_compiler_ends_the_build_in_one_line_naming_it(tmp_path):
    process = _build(tmp_path, _stand_in(tmp_path / "stand-in", cc=True))
    assert process.returncode == 1 and "Traceback" not in process.stderr
    assert process.stderr.strip().splitlines()[-1] == (
        "quadcosim: error: cc failed to compile the linux64 binary (target x86_64-linux): exit status 1: cc: error: "
        "a stand-in that fails")


@pytest.mark.parametrize("version", [2, 3])
def test_a_serialised_state_of_the_other_interface_is_refused(native_builds, version):
    """A co-simulation instance's state made a Model Exchange instance of the same FMU a co-simulation one (its
    Model Exchange calls refused, fmi2DoStep taken), and the other way round."""
    fmu = native_builds("plant", fmi_version=version)
    call = "fmi2DeSerializeFMUstate" if version == 2 else "fmi3DeserializeFMUState"
    opened = {interface: open_component(fmu, f"plant-{interface}", interface=interface) for interface in ("cs", "me")}
    try:
        for c in opened.values():
            c.setup(0.0)
            c.exit_initialization()
        serialise = "serializeFMUstate" if version == 2 else "serializeFMUState"
        deserialise = "deSerializeFMUstate" if version == 2 else "deserializeFMUState"
        for made, into in (("cs", "me"), ("me", "cs")):
            data = bytes(getattr(opened[made].fmu, serialise)(opened[made].get_state()))
            target = opened[into]
            with pytest.raises(ComponentError, match=call) as error:
                target._call(call, lambda data=data, target=target: getattr(target.fmu, deserialise)(data))
            kinds = {"cs": "co-simulation", "me": "Model Exchange"}
            assert (f"the serialised state is of an instance for {kinds[made]}, and this one was instantiated for "
                    f"{kinds[into]}") in str(error.value)
        same = bytes(getattr(opened["me"].fmu, serialise)(opened["me"].get_state()))
        opened["me"].set_state(getattr(opened["me"].fmu, deserialise)(same))  # its own kind: restored
    finally:
        for c in opened.values():
            c.close()


def test_the_build_a_run_makes_carries_the_hosts_binary_alone(native_build_dir):
    """A run's build (`ensure_built`, which the session's archives are) compiles what the run needs: the host's
    binary, whatever cross-compilers are installed; `quadcosim build --native` builds every platform's."""
    fmus = sorted(native_build_dir.glob("*.fmu"))
    assert len(fmus) == len(FMUS)
    for fmu in fmus:
        with zipfile.ZipFile(fmu) as zf:
            assert {name.split("/")[1] for name in zf.namelist() if name.startswith("binaries/")} == {"linux64"}
