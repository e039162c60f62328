"""The FMUs in a host that is not a Python process: small FMI 2.0 and FMI 3.0 hosts written in C.

The native FMUs' binaries for other platforms run here too, each in the host built for that platform: the
Windows DLLs under wine, and FMI 3.0's Linux arm64 binaries under qemu-aarch64.
"""

from __future__ import annotations

import io
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from collections.abc import Sequence
from pathlib import Path

import fmpy
import numpy as np
import pytest
from conftest import QUIET, extract_member, linux_exports
from test_native import run_steps

from quadcosim.fmus import FMUS, model, shim
from quadcosim.fmus.native import build as native
from quadcosim.orchestrator.container import EXPOSED_OUTPUTS, build_container
from quadcosim.orchestrator.engine.loading import open_component
from quadcosim.orchestrator.experiments import simulate

HOST_SOURCE = Path(__file__).parent / "c_host" / "fmi2_host.c"
FMI3_HOST_SOURCE = HOST_SOURCE.with_name("fmi3_host.c")
THREAD_HOST_SOURCE = HOST_SOURCE.with_name("thread_host.c")
ME_HOST_SOURCE = HOST_SOURCE.with_name("fmi3_me_host.c")
pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")
# The native FMUs need no Python at all, the pythonfmu FMUs load the one that built them.


HEADERS = Path(fmpy.__file__).parent / "c-code"


def build_host(compiler: Sequence[str], source: Path, binary: Path, *flags: str) -> Path:
    """One of the C hosts, compiled by ``compiler`` (a command) with the FMI headers."""
    subprocess.run([*compiler, "-std=c99", "-Wall", "-O1", f"-I{HEADERS}", str(source), "-o", str(binary), *flags],
                   check=True)
    return binary


@pytest.fixture(scope="module")
def host(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_host(["cc"], HOST_SOURCE, tmp_path_factory.mktemp("host") / "fmi2_host", "-ldl")


@pytest.fixture(scope="module")
def fmi3_host(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_host(["cc"], FMI3_HOST_SOURCE, tmp_path_factory.mktemp("host") / "fmi3_host", "-ldl")


@pytest.fixture(scope="module")
def me_host(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The FMI 3.0 Model Exchange host: its own RK4 loop, time and state events."""
    return build_host(["cc"], ME_HOST_SOURCE, tmp_path_factory.mktemp("host") / "fmi3_me_host", "-ldl")


def run_in_c(host: Path, fmu: Path, folder: Path, steps: int, h: float, inputs: dict[int, float | str],
             outputs: list[int], wrapper: tuple[str, ...] = (),
             env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    """Run ``host`` on ``fmu`` (unpacked into ``folder``); by default with no environment at all,
    so that a pythonfmu FMU must find its Python by itself.  A value given as text is passed as it is (the Model
    Exchange host's ramp, ``"VALUE:SLOPE"``)."""
    if not folder.exists():
        with zipfile.ZipFile(fmu) as zf:
            zf.extractall(folder)
    identifier = fmpy.read_model_description(str(fmu)).coSimulation.modelIdentifier
    args = [*wrapper, str(host), str(folder), identifier, str(steps), repr(h),
            *[f"{vr}={value if isinstance(value, str) else repr(value)}" for vr, value in inputs.items()], "--",
            *map(str, outputs)]
    return subprocess.run(args, capture_output=True, text=True, timeout=300, env=env or {})


def outputs_of(process: subprocess.CompletedProcess) -> dict[int, float]:
    return {int(vr): float(value) for vr, value in (line.split() for line in process.stdout.splitlines())
            if vr != "event"}


def events_of(process: subprocess.CompletedProcess) -> list[float]:
    """The times of the Model Exchange host's events, in order."""
    return [float(line.split()[1]) for line in process.stdout.splitlines() if line.startswith("event ")]


def held_outputs(host: Path, fmu: Path, folder: Path, wrapper: tuple[str, ...] = (),
                 env: dict[str, str] | None = None) -> list[float]:
    """Every output of ``fmu`` after 300 steps of 1 ms in ``host``, with input k held at 0.1 (k + 1)."""
    md = fmpy.read_model_description(str(fmu))
    inputs = {v.valueReference: 0.1 * (i + 1) for i, v in enumerate(v for v in md.modelVariables
                                                                    if v.causality == "input")}
    outputs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    process = run_in_c(host, fmu, folder, 300, 1e-3, inputs, outputs, wrapper, env)
    assert process.returncode == 0, process.stderr[-1000:]
    got = outputs_of(process)
    assert sorted(got) == sorted(outputs)
    return [got[vr] for vr in outputs]


@pytest.mark.parametrize("build", ["pythonfmu", "native"])
@pytest.mark.parametrize("component", list(FMUS))
def test_fmu_runs_in_a_c_host_with_the_same_numbers_as_under_fmpy(host, fmu_paths, native_builds, tmp_path,
                                                                  component, build):
    if build == "pythonfmu" and shim.shared_libpython() is None:
        pytest.skip("this Python has no shared libpython for a C host to load")
    fmu = fmu_paths[component] if build == "pythonfmu" else native_builds(component)
    md = fmpy.read_model_description(str(fmu))
    inputs = {v.valueReference: 0.1 * (i + 1) for i, v in enumerate(md.modelVariables) if v.causality == "input"}
    outputs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    steps, h = 300, 1e-3
    process = run_in_c(host, fmu, tmp_path / "fmu", steps, h, inputs, outputs)
    assert process.returncode == 0, process.stderr[-1000:]
    in_c = outputs_of(process)

    with open_component(fmu, component) as c:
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


# -- the interpreter a pythonfmu FMU starts in a host that is not a Python process --------------------------

needs_libpython = pytest.mark.skipif(shim.shared_libpython() is None,
                                     reason="this Python has no shared libpython for a C host to load")


def another_python3() -> Path | None:
    """A python3 of another installation than the one that built the FMUs (Debian's, say), of the same minor
    version if there is one: the installation whose standard library an interpreter that trusted PATH would take."""
    ours = Path(sys.base_prefix).resolve()
    found = {}
    for folder in ["/usr/bin", "/usr/local/bin", *os.environ.get("PATH", "").split(os.pathsep)]:
        candidate = Path(folder) / "python3"
        if candidate.is_file() and os.access(candidate, os.X_OK) and candidate.resolve() not in found.values():
            probe = subprocess.run([str(candidate), "-c", "import sys; print(sys.base_prefix, *sys.version_info[:2])"],
                                   capture_output=True, text=True, timeout=60, env={})
            prefix, *version = probe.stdout.split() or ["", ""]
            if probe.returncode == 0 and Path(prefix).resolve() != ours:
                found[tuple(map(int, version)) == sys.version_info[:2]] = candidate.resolve()
    return found.get(True, found.get(False))


def python3_without_a_standard_library(folder: Path) -> Path:
    """An executable python3 in a prefix with the landmark of a standard library (os.py) and nothing else."""
    library = folder / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}"
    (library / "lib-dynload").mkdir(parents=True)
    (library / "os.py").write_text("")
    (folder / "bin").mkdir()
    program = folder / "bin" / "python3"
    program.write_text("#!/bin/sh\nexit 1\n")
    program.chmod(0o755)
    return program


def hostile_environment(case: str, folder: Path) -> dict[str, str]:
    """The environment of a host in which the FMUs must still start the Python that built them."""
    system_path = "/usr/bin:/bin"
    if case == "another python3 first on PATH":
        other = another_python3()
        if other is None:
            pytest.skip("no other python3 on this machine")
        return {"PATH": f"{other.parent}:{system_path}"}
    if case == "a python3 without a standard library first on PATH":
        return {"PATH": f"{python3_without_a_standard_library(folder / 'fake').parent}:{system_path}"}
    if case == "PYTHONHOME wrong":
        return {"PATH": system_path, "PYTHONHOME": str(folder / "nowhere")}
    broken = folder / "site" / "numpy"  # a numpy that cannot be imported first on PYTHONPATH
    broken.mkdir(parents=True)
    (broken / "__init__.py").write_text("raise ImportError('the numpy of PYTHONPATH')\n")
    return {"PATH": system_path, "PYTHONPATH": str(broken.parent), "PYTHONHOME": str(folder / "nowhere")}


HOSTILE = ["another python3 first on PATH", "a python3 without a standard library first on PATH", "PYTHONHOME wrong",
           "PYTHONPATH and PYTHONHOME wrong"]


@needs_libpython
@pytest.mark.parametrize("case", HOSTILE)
def test_pythonfmu_fmu_starts_the_python_that_built_it_whatever_the_environment(host, fmu_paths, tmp_path, case):
    """The estimator (numpy and scipy) in the C host: the same numbers as with an empty environment."""
    md = fmpy.read_model_description(str(fmu_paths["estimator"]))
    inputs = {v.valueReference: 0.1 * (i + 1) for i, v in enumerate(md.modelVariables) if v.causality == "input"}
    outputs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    clean = run_in_c(host, fmu_paths["estimator"], tmp_path / "fmu", 50, 1e-3, inputs, outputs)
    hostile = run_in_c(host, fmu_paths["estimator"], tmp_path / "fmu", 50, 1e-3, inputs, outputs,
                       env=hostile_environment(case, tmp_path))
    assert clean.returncode == 0, clean.stderr[-1000:]
    assert hostile.returncode == 0, hostile.stderr[-1000:]
    assert hostile.stdout == clean.stdout


@needs_libpython
def test_host_threads_free_their_python_thread_states_as_they_exit(fmu_paths, tmp_path):
    """100 steps, each on a thread of its own that then exits, in each of two copies of the plant loaded and
    unloaded in turn, one thread lingering past the unloading of its copy: CPython is left holding the thread
    state of the host's main thread alone, which started it."""
    binary = tmp_path / "thread_host"
    subprocess.run(["cc", "-std=c99", "-Wall", "-O1", f"-I{HEADERS}", str(THREAD_HOST_SOURCE), "-o", str(binary),
                    "-ldl", "-lpthread"], check=True)
    folders = [tmp_path / "first", tmp_path / "second"]
    for folder in folders:
        with zipfile.ZipFile(fmu_paths["plant"]) as archive:
            archive.extractall(folder)
    identifier = fmpy.read_model_description(str(fmu_paths["plant"])).coSimulation.modelIdentifier
    process = subprocess.run([str(binary), identifier, "100", *map(str, folders)], capture_output=True, text=True,
                             timeout=300, env={})
    assert process.returncode == 0, process.stderr[-2000:]
    assert process.stdout.splitlines() == ["python-thread-states 1"] * 2


@needs_libpython
@pytest.mark.parametrize("case", HOSTILE)
def test_pythonfmu_archive_runs_in_the_ecos_command_line_whatever_the_environment(ecos_cli, archive, tmp_path, case):
    """All six pythonfmu FMUs in ecos, fig. 7's first 50 ms: the same CSV as with an empty environment."""
    csvs = []
    for label, env in (("clean", {}), ("hostile", hostile_environment(case, tmp_path))):
        folder = tmp_path / label
        folder.mkdir()
        process = subprocess.run([str(ecos_cli), "simulate", "--path", str(archive), "--stepSize", "0.001",
                                  "--stopTime", "0.05", "--parameterSet", "fig7-force-k09", "--logLevel", "warn"],
                                 capture_output=True, text=True, timeout=300, cwd=folder, env=env)
        assert process.returncode == 0, (label, process.stdout[-1000:], process.stderr[-1000:])
        csvs.append((folder / f"{archive.stem}.csv").read_text())
    assert csvs[1] == csvs[0]


def runtime_with(folder: Path, key: str, value: str | None) -> None:
    """Change line ``key`` of the unpacked FMU's python-runtime.txt to ``value``; None removes the file."""
    runtime = folder / "resources" / shim.PYTHON_RUNTIME
    if value is None:
        runtime.unlink()
        return
    lines = [f"{key} {value}" if line.split(" ", 1)[0] == key else line for line in runtime.read_text().splitlines()]
    runtime.write_text("\n".join(lines) + "\n")


@needs_libpython
@pytest.mark.parametrize("key, value, message", [
    ("executable", "/nonexistent/bin/python3",
     "the Python that built this FMU is missing: /nonexistent/bin/python3 (No such file or directory)"),
    ("library", "/nonexistent/lib/libpython3.so",
     "the Python library that built this FMU cannot be loaded: /nonexistent/lib/libpython3.so"),
    ("executable", "FAKE", "did not start: init_fs_encoding"),
    ("library", "", "names no Python library"),
    (None, None, f"resources/{shim.PYTHON_RUNTIME}, which names the Python that built this FMU, cannot be read"),
])
def test_a_missing_python_fails_instantiation_with_a_message_naming_it(host, fmu_paths, tmp_path, key, value,
                                                                       message):
    folder = tmp_path / "fmu"
    with zipfile.ZipFile(fmu_paths["plant"]) as zf:
        zf.extractall(folder)
    if value == "FAKE":
        value = str(python3_without_a_standard_library(tmp_path / "fake"))
    runtime_with(folder, key, value)
    process = run_in_c(host, fmu_paths["plant"], folder, 10, 1e-3, {}, [])
    assert process.returncode == 1, process.stderr[-2000:]  # the host's own failure, not a crash
    assert "fmi2Instantiate failed: " in process.stderr and message in process.stderr, process.stderr[-2000:]


def with_runtime(fmu: bytes, folder: Path, key: str, value: str) -> bytes:
    """The FMU ``fmu`` (its bytes) with line ``key`` of its python-runtime.txt changed to ``value``."""
    with zipfile.ZipFile(io.BytesIO(fmu)) as zf:
        zf.extractall(folder)
    runtime_with(folder, key, value)
    changed = io.BytesIO()
    with zipfile.ZipFile(changed, "w") as zf:
        for path in sorted(folder.rglob("*")):
            zf.write(path, path.relative_to(folder).as_posix())
    return changed.getvalue()


def ecos_log(ecos_cli: Path, path: Path) -> subprocess.CompletedProcess:
    return subprocess.run([str(ecos_cli), "simulate", "--path", str(path), "--stepSize", "0.001", "--stopTime", "0.01",
                           "--noCsv", "--logLevel", "debug", "--parameterSet", "fig7-force-k09"],
                          capture_output=True, text=True, timeout=300, cwd=path.parent, env={})


@needs_libpython
def test_a_missing_python_is_named_in_the_ecos_log(ecos_cli, fmu_paths, tmp_path):
    """ecos logs the failed instantiation (at debug level) and goes on without the FMU; it does not crash."""
    fmu = tmp_path / "plant.fmu"
    fmu.write_bytes(with_runtime(fmu_paths["plant"].read_bytes(), tmp_path / "plant", "executable",
                                 "/nonexistent/bin/python3"))
    process = ecos_log(ecos_cli, fmu)
    assert process.returncode >= 0, process.returncode  # not killed by a signal
    assert "the Python that built this FMU is missing: /nonexistent/bin/python3" in process.stdout + process.stderr


@needs_libpython
def test_after_a_python_that_did_not_start_the_other_fmus_say_so(ecos_cli, archive, tmp_path):
    """The archive's six FMUs each name a python3 without a standard library: the first FMU that tries says why
    Python did not start; the others do not start it again, and say that another FMU could not."""
    fake = str(python3_without_a_standard_library(tmp_path / "fake"))
    changed = tmp_path / archive.name
    with zipfile.ZipFile(archive) as source, zipfile.ZipFile(changed, "w") as target:
        for info in source.infolist():
            data = source.read(info)
            if info.filename.endswith(".fmu"):
                data = with_runtime(data, tmp_path / info.filename, "executable", fake)
            target.writestr(info.filename, data)
    process = ecos_log(ecos_cli, changed)
    log = process.stdout + process.stderr
    assert process.returncode >= 0, process.returncode
    assert log.count("did not start: init_fs_encoding") == 1, log[-3000:]
    assert log.count("another FMU could not start it") == 5, log[-3000:]


@pytest.mark.skipif(not (Path(sysconfig.get_paths()["include"]) / "Python.h").is_file(),
                    reason="this Python's headers are not installed")
def test_the_shims_room_for_a_pyconfig_holds_this_pythons(tmp_path):
    """The shim hands CPython a PyConfig of its own size, without CPython's headers: it must be large enough."""
    room = int(re.search(r"#define PYCONFIG_ROOM (\d+)", (shim.HERE / "python.c").read_text()).group(1))
    source = tmp_path / "size.c"
    source.write_text('#include <Python.h>\n#include <stdio.h>\nint main(void) { printf("%zu", sizeof(PyConfig)); }\n')
    subprocess.run(["cc", f"-I{sysconfig.get_paths()['include']}", str(source), "-o", str(tmp_path / "size")],
                   check=True)
    size = int(subprocess.run([str(tmp_path / "size")], capture_output=True, text=True, check=True).stdout)
    assert size <= room // 4, (size, room)  # with room to spare for the versions to come


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed")
def test_native_fmu_in_the_c_host_is_clean_under_valgrind(host, native_builds, tmp_path):
    fmu = native_builds("admittance")
    md = fmpy.read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    valgrind = (shutil.which("valgrind"), "--error-exitcode=1", "--leak-check=full", "--errors-for-leak-kinds=definite")
    process = run_in_c(host, fmu, tmp_path / "fmu", 200, 1e-3, {vr["Fx"]: 1.0, vr["xd"]: 0.5},
                       [vr["xr"], vr["axr"]], wrapper=valgrind)
    assert process.returncode == 0, process.stderr[-2000:]
    assert "ERROR SUMMARY: 0 errors" in process.stderr


@pytest.mark.slow
@pytest.mark.parametrize("component", list(FMUS))
def test_fmi3_fmu_runs_in_a_c_host_with_the_fmi2_numbers(host, fmi3_host, fmi3_fmus, native_builds, tmp_path,
                                                         component):
    """FMI 3.0's calling sequence in C (fmi3InstantiateCoSimulation, fmi3EnterInitializationMode with the start
    time, fmi3DoStep and its results): FMI 2.0's numbers, bit for bit."""
    assert held_outputs(fmi3_host, fmi3_fmus[component], tmp_path / "3") == \
        held_outputs(host, native_builds(component), tmp_path / "2")


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed")
def test_fmi3_fmu_in_the_c_host_is_clean_under_valgrind(fmi3_host, fmi3_fmus, tmp_path):
    valgrind = (shutil.which("valgrind"), "--error-exitcode=1", "--leak-check=full", "--errors-for-leak-kinds=definite")
    held_outputs(fmi3_host, fmi3_fmus["estimator"], tmp_path / "fmu", wrapper=valgrind)


# -- FMI 3.0 Model Exchange in C: the host's own RK4 loop, with time and state events -------------------------

@pytest.mark.parametrize("component", ["plant", "estimator", "admittance"])
def test_fmi3_model_exchange_in_a_c_hosts_rk4_loop_gives_the_pythonfmu_cosimulation(me_host, native_builds,
                                                                                     fmu_paths, tmp_path, component):
    """0.3 s of RK4 at 1 ms on the FMU's derivatives (fmi3GetContinuousStateDerivatives, inputs held) against the
    pythonfmu FMU's exact zero-order hold of the same system: RK4's error, O(h^4)."""
    fmu = native_builds(component, fmi_version=3)
    md = fmpy.read_model_description(str(fmu))
    names = {v.valueReference: v.name for v in md.modelVariables}
    vr = {name: reference for reference, name in names.items()}
    inputs = {v.valueReference: 0.1 * (i + 1) for i, v in enumerate(v for v in md.modelVariables
                                                                    if v.causality == "input")}
    quiet = {vr[name]: value for name, value in QUIET.items()} if component == "plant" else {}
    outputs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    process = run_in_c(me_host, fmu, tmp_path / "fmu", 300, 1e-3, {**inputs, **quiet}, outputs)
    assert process.returncode == 0, process.stderr[-1000:]
    in_c = outputs_of(process)
    exact = run_steps(fmu_paths[component], component, {names[r]: value for r, value in inputs.items()}, 300, 1e-3,
                      {names[r]: value for r, value in quiet.items()})[-1]
    np.testing.assert_allclose([in_c[r] for r in outputs], exact, rtol=0, atol=1e-9)


def test_fmi3_model_exchange_in_a_c_host_meets_the_push_edges_and_the_switch_crossing(me_host, native_builds,
                                                                                      tmp_path):
    """The push's edges come as time events at t_start and t_end (less the edge tolerance), exactly; a force ramp
    F = 10 t N through the admittance's threshold 0.5 N is a state event that the host's bisection finds at
    t = 0.05 s (to its 1e-12 s), after which the switch passes the force."""
    human = native_builds("human", fmi_version=3)
    vr = {v.name: v.valueReference for v in fmpy.read_model_description(str(human)).modelVariables}
    process = run_in_c(me_host, human, tmp_path / "human", 500, 1e-3,
                       {vr["t_start"]: 0.1234, vr["t_end"]: 0.3456, vr["amplitude_x"]: 2.0}, [vr["Fx"]])
    assert process.returncode == 0, process.stderr[-1000:]
    assert events_of(process) == [0.1234 - model.EDGE_TOLERANCE, 0.3456 - model.EDGE_TOLERANCE]
    assert outputs_of(process) == {vr["Fx"]: 0.0}

    admittance = native_builds("admittance", fmi_version=3)
    vr = {v.name: v.valueReference for v in fmpy.read_model_description(str(admittance)).modelVariables}
    process = run_in_c(me_host, admittance, tmp_path / "admittance", 100, 1e-3,
                       {vr["threshold"]: 0.5, vr["Fx"]: "0:10"}, [vr["Fx_applied"]])
    assert process.returncode == 0, process.stderr[-1000:]
    [crossing] = events_of(process)
    assert abs(crossing - 0.05) <= 1e-12
    assert outputs_of(process)[vr["Fx_applied"]] == pytest.approx(1.0, abs=1e-12)  # F at t = 0.1 s


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed")
def test_fmi3_model_exchange_in_the_c_host_is_clean_under_valgrind(me_host, native_builds, tmp_path):
    admittance = native_builds("admittance", fmi_version=3)
    vr = {v.name: v.valueReference for v in fmpy.read_model_description(str(admittance)).modelVariables}
    valgrind = (shutil.which("valgrind"), "--error-exitcode=1", "--leak-check=full", "--errors-for-leak-kinds=definite")
    process = run_in_c(me_host, admittance, tmp_path / "fmu", 100, 1e-3, {vr["threshold"]: 0.5, vr["Fx"]: "0:10"},
                       [vr["xr"], vr["Fx_applied"]], wrapper=valgrind)
    assert process.returncode == 0, process.stderr[-2000:]
    assert "ERROR SUMMARY: 0 errors" in process.stderr and len(events_of(process)) == 1


# -- aarch64-linux: FMI 3.0's Linux arm64 binaries, cross-compiled with zig, run under qemu-aarch64 -----------

#: Debian's arm64 C library (libc6-arm64-cross), which qemu-aarch64 loads the host and the FMU with.
ARM64_SYSROOT = Path("/usr/aarch64-linux-gnu")
QEMU = shutil.which("qemu-aarch64")
aarch64 = pytest.mark.skipif(QEMU is None or not (ARM64_SYSROOT / "lib" / "ld-linux-aarch64.so.1").exists()
                             or native.zig_cc() is None,
                             reason="qemu-aarch64 (qemu-user), the arm64 C library (libc6-arm64-cross) or zig "
                             "(pip install ziglang) is not installed")


@pytest.fixture(scope="module")
def aarch64_host(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The FMI 3.0 C host, built for Linux on arm64 by zig."""
    return build_host([*native.zig_cc(), "-target", native.ZIG_TARGETS["aarch64-linux"]], FMI3_HOST_SOURCE,
                      tmp_path_factory.mktemp("aarch64") / "fmi3_host", "-ldl")


@pytest.mark.slow
@aarch64
@pytest.mark.parametrize("component", list(FMUS))
def test_aarch64_binary_runs_under_qemu_with_the_x86_64_numbers(fmi3_host, aarch64_host, fmi3_fmus, tmp_path,
                                                                component):
    """Bit for bit: the binaries are compiled without contracting a * b + c into one fused multiply-add
    (``-ffp-contract=off``), which arm64 has and x86_64's baseline has not, and glibc's libm gives both CPUs
    the same results."""
    arm64 = held_outputs(aarch64_host, fmi3_fmus[component], tmp_path / "fmu", wrapper=(QEMU, "-L", str(ARM64_SYSROOT)))
    assert arm64 == held_outputs(fmi3_host, fmi3_fmus[component], tmp_path / "fmu")


@pytest.mark.slow
@aarch64
@pytest.mark.parametrize("component", list(FMUS))
def test_aarch64_binary_is_an_arm64_library_needing_only_libc_and_libm(fmi3_fmus, tmp_path, component):
    fmu = fmi3_fmus[component]
    identifier = fmpy.read_model_description(str(fmu)).coSimulation.modelIdentifier
    binary = extract_member(fmu, f"binaries/aarch64-linux/{identifier}.so", tmp_path)
    header = subprocess.run(["readelf", "-h", "-d", str(binary)], capture_output=True, text=True, check=True).stdout
    assert re.search(r"Machine:\s+AArch64", header) and re.search(r"Type:\s+DYN", header)
    assert set(re.findall(r"Shared library: \[([^]]+)\]", header)) <= {"libc.so.6", "libm.so.6"}
    exported = subprocess.run(["nm", "-D", "--defined-only", str(binary)], capture_output=True, text=True,
                              check=True).stdout.split()
    assert {name for name in exported if name.startswith("fmi3")} == linux_exports(fmu, tmp_path / "linux")


# -- win64: the native FMUs' DLLs, cross-compiled with mingw-w64, run under wine ---------------------

WINE = shutil.which("wine")
win64 = pytest.mark.skipif(shutil.which(native.WIN64_COMPILER) is None or WINE is None,
                           reason=f"{native.WIN64_COMPILER} or wine is not installed")
#: What a DLL may import: Windows' own system DLLs, no compiler runtime beside it (zig's links the universal C
#: runtime, ucrtbase, through its API sets).
SYSTEM_DLLS = {"kernel32.dll", "msvcrt.dll", "ucrtbase.dll", "user32.dll", "advapi32.dll",
               *(f"api-ms-win-crt-{part}-l1-1-0.dll" for part in ("convert", "environment", "filesystem", "heap",
                                                                  "locale", "math", "private", "runtime", "stdio",
                                                                  "string", "time", "utility"))}


def objdump(dll: Path) -> str:
    """What mingw's objdump says of ``dll``'s headers, its import and export tables among them."""
    return subprocess.run([shutil.which("x86_64-w64-mingw32-objdump"), "-p", str(dll)], capture_output=True,
                          text=True, check=True).stdout


def imported_dlls(dll: Path) -> set[str]:
    """The DLLs that ``dll`` imports from, in lower case."""
    return {line.split(":", 1)[1].strip().lower() for line in objdump(dll).splitlines() if "DLL Name:" in line}


@pytest.fixture(scope="module")
def win64_hosts(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict[int, Path], dict[str, str]]:
    """The C hosts built for Windows, by FMI version, and the environment that runs them under wine in a prefix
    of their own."""
    folder = tmp_path_factory.mktemp("win64")
    hosts = {version: build_host([native.WIN64_COMPILER], source, folder / f"{source.stem}.exe", "-static")
             for version, source in ((2, HOST_SOURCE), (3, FMI3_HOST_SOURCE))}
    return hosts, {"WINEPREFIX": str(folder / "prefix"), "WINEDEBUG": "-all", "HOME": str(folder)}


@win64
@pytest.mark.parametrize("component", list(FMUS))
def test_native_fmu_runs_on_win64_under_wine_with_the_linux64_numbers(host, win64_hosts, native_builds, tmp_path,
                                                                     component):
    assert_wine_gives_the_linux_numbers(host, win64_hosts, native_builds(component, every_platform=True),
                                        tmp_path / "fmu")


@pytest.mark.slow
@win64
@pytest.mark.parametrize("component", list(FMUS))
def test_fmi3_dll_runs_on_x86_64_windows_under_wine_with_the_x86_64_linux_numbers(fmi3_host, win64_hosts,
                                                                                  fmi3_fmus, tmp_path, component):
    assert_wine_gives_the_linux_numbers(fmi3_host, win64_hosts, fmi3_fmus[component], tmp_path / "fmu", 3)


def assert_wine_gives_the_linux_numbers(host: Path, win64_hosts: tuple[dict[int, Path], dict[str, str]], fmu: Path,
                                        folder: Path, fmi_version: int = 2) -> None:
    """Every output of ``fmu`` after 300 steps with its inputs held: the Windows DLL under wine, to 1e-12 (mingw's
    and Windows' libm are not glibc's), gives what the Linux x86_64 binary does."""
    hosts, env = win64_hosts
    windows = held_outputs(hosts[fmi_version], fmu, folder, wrapper=(WINE,), env=env)
    np.testing.assert_allclose(windows, held_outputs(host, fmu, folder), rtol=1e-12, atol=1e-12)


@win64
@pytest.mark.parametrize("fmi_version", [2, pytest.param(3, marks=pytest.mark.slow)])
@pytest.mark.parametrize("component", list(FMUS))
def test_windows_dll_exports_every_entry_point_and_needs_only_windows_system_dlls(native_builds, request, tmp_path,
                                                                                  component, fmi_version):
    """Each DLL (FMI 2.0's win64, FMI 3.0's x86_64-windows) exports every fmi2 or fmi3 function the Linux binary
    does, and imports from Windows' own DLLs alone."""
    fmu = (request.getfixturevalue("fmi3_fmus")[component] if fmi_version == 3
           else native_builds(component, every_platform=True))
    identifier = fmpy.read_model_description(str(fmu)).coSimulation.modelIdentifier
    folder = {2: "win64", 3: "x86_64-windows"}[fmi_version]
    with zipfile.ZipFile(fmu) as zf:
        dll = tmp_path / f"{identifier}.dll"
        dll.write_bytes(zf.read(f"binaries/{folder}/{identifier}.dll"))
    imported = imported_dlls(dll)
    assert imported and imported <= SYSTEM_DLLS, imported
    exported = set(re.findall(rf"\]\s+(fmi{fmi_version}\w+)", objdump(dll)))
    assert exported == linux_exports(fmu, tmp_path / "linux")
    assert {f"fmi{fmi_version}DoStep", f"fmi{fmi_version}FreeInstance"} <= exported


@win64
@pytest.mark.slow
def test_a_win64_dll_from_zig_runs_under_wine_with_the_linux64_numbers(host, win64_hosts, tmp_path, monkeypatch):
    """Where mingw-w64 is missing, zig's C compiler builds the win64 DLL (its first build compiles zig's own
    mingw C library, a few minutes, then cached): the same numbers under wine, Windows' own DLLs alone."""
    if native.zig_cc() is None:
        pytest.skip("zig is not installed: pip install ziglang")
    monkeypatch.setattr(native, "WIN64_COMPILER", "no-such-mingw-gcc")
    fmu = native.build_native_fmu("plant", tmp_path / "plant.fmu")
    assert_wine_gives_the_linux_numbers(host, win64_hosts, fmu, tmp_path / "fmu")
    assert imported_dlls(tmp_path / "fmu" / "binaries" / "win64" / "Plant.dll") <= SYSTEM_DLLS


def test_a_container_of_the_loop_runs_in_the_c_host_as_the_jacobi_master(host, native_archive, tmp_path):
    """The whole loop as one FMU (``quadcosim build --container``), in a host that is no Python process."""
    pytest.importorskip("fmu_manipulation_toolbox", reason="pip install fmu-manipulation-toolbox")
    fmu = build_container(native_archive, "fig7-force-k09", tmp_path / "fig7-force-k09.fmu")
    md = fmpy.read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    steps, h = 3000, 1e-3
    process = run_in_c(host, fmu, tmp_path / "fmu", steps, h, {vr["admittance.Kx"]: 0.5},
                       [vr[name] for name in EXPOSED_OUTPUTS])
    assert process.returncode == 0, process.stderr[-1000:]
    in_c = outputs_of(process)
    jacobi = simulate(native_archive, "fig7-force-k09", algorithm="jacobi", stop_time=steps * h,
                      overrides={"admittance.Kx": 0.5}, progress=False)
    assert [in_c[vr[name]] for name in EXPOSED_OUTPUTS] == [float(jacobi[name][-1]) for name in EXPOSED_OUTPUTS]

