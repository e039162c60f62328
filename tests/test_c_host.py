"""The pythonfmu FMUs in a host that is not a Python process: a small FMI 2.0 host written in C."""

from __future__ import annotations

import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from quadcosim.fmus import FMUS, native, shim
from quadcosim.orchestrator.component import Component

HOST_SOURCE = Path(__file__).parent / "c_host" / "fmi2_host.c"
pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")
# The native FMUs need no Python at all, the pythonfmu FMUs load the one that built them.


HEADERS = Path(fmpy.__file__).parent / "c-code"


@pytest.fixture(scope="module")
def host(tmp_path_factory: pytest.TempPathFactory) -> Path:
    binary = tmp_path_factory.mktemp("host") / "fmi2_host"
    subprocess.run(["cc", "-std=c99", "-Wall", "-O1", f"-I{HEADERS}", str(HOST_SOURCE), "-o", str(binary), "-ldl"],
                   check=True)
    return binary


def run_in_c(host: Path, fmu: Path, folder: Path, steps: int, h: float, inputs: dict[int, float],
             outputs: list[int], wrapper: tuple[str, ...] = (),
             env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    """Run ``host`` on ``fmu`` (unpacked into ``folder``); by default with no environment at all,
    so that a pythonfmu FMU must find its Python by itself."""
    if not folder.exists():
        with zipfile.ZipFile(fmu) as zf:
            zf.extractall(folder)
    identifier = fmpy.read_model_description(str(fmu)).coSimulation.modelIdentifier
    args = [*wrapper, str(host), str(folder), identifier, str(steps), repr(h),
            *[f"{vr}={value!r}" for vr, value in inputs.items()], "--", *map(str, outputs)]
    return subprocess.run(args, capture_output=True, text=True, timeout=300, env=env or {})


def outputs_of(process: subprocess.CompletedProcess) -> dict[int, float]:
    return {int(vr): float(value) for vr, value in (line.split() for line in process.stdout.splitlines())}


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
    fmu = native_builds("admittance")
    md = fmpy.read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    valgrind = (shutil.which("valgrind"), "--error-exitcode=1", "--leak-check=full", "--errors-for-leak-kinds=definite")
    process = run_in_c(host, fmu, tmp_path / "fmu", 200, 1e-3, {vr["Fx"]: 1.0, vr["xd"]: 0.5},
                       [vr["xr"], vr["axr"]], wrapper=valgrind)
    assert process.returncode == 0, process.stderr[-2000:]
    assert "ERROR SUMMARY: 0 errors" in process.stderr


# -- win64: the native FMUs' DLLs, cross-compiled with mingw-w64, run under wine ---------------------

WINE = shutil.which("wine")
win64 = pytest.mark.skipif(shutil.which(native.WIN64_COMPILER) is None or WINE is None,
                           reason=f"{native.WIN64_COMPILER} or wine is not installed")
#: What a DLL may import: Windows' own system DLLs, no compiler runtime beside it.
SYSTEM_DLLS = {"kernel32.dll", "msvcrt.dll", "ucrtbase.dll", "user32.dll", "advapi32.dll"}


@pytest.fixture(scope="module")
def win64_host(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, str]]:
    """The C host built for Windows, and the environment that runs it under wine in a prefix of its own."""
    folder = tmp_path_factory.mktemp("win64")
    binary = folder / "fmi2_host.exe"
    subprocess.run([native.WIN64_COMPILER, "-std=c99", "-Wall", "-O1", f"-I{HEADERS}", str(HOST_SOURCE), "-o",
                    str(binary), "-static"], check=True)
    return binary, {"WINEPREFIX": str(folder / "prefix"), "WINEDEBUG": "-all", "HOME": str(folder)}


@win64
@pytest.mark.parametrize("component", list(FMUS))
def test_native_fmu_runs_on_win64_under_wine_with_the_linux64_numbers(host, win64_host, native_builds, tmp_path,
                                                                     component):
    fmu = native_builds(component)
    md = fmpy.read_model_description(str(fmu))
    inputs = {v.valueReference: 0.1 * (i + 1) for i, v in enumerate(md.modelVariables) if v.causality == "input"}
    outputs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    linux = run_in_c(host, fmu, tmp_path / "fmu", 300, 1e-3, inputs, outputs)
    exe, env = win64_host
    windows = run_in_c(exe, fmu, tmp_path / "fmu", 300, 1e-3, inputs, outputs, wrapper=(WINE,), env=env)
    assert linux.returncode == 0 and windows.returncode == 0, windows.stderr[-1000:]
    got, expected = outputs_of(windows), outputs_of(linux)
    assert sorted(got) == sorted(expected) == sorted(outputs)
    np.testing.assert_allclose([got[vr] for vr in outputs], [expected[vr] for vr in outputs], rtol=1e-12, atol=1e-12)


@win64
@pytest.mark.parametrize("component", list(FMUS))
def test_win64_dll_exports_fmi2_and_needs_only_windows_system_dlls(native_builds, tmp_path, component):
    fmu = native_builds(component)
    identifier = fmpy.read_model_description(str(fmu)).coSimulation.modelIdentifier
    with zipfile.ZipFile(fmu) as zf:
        dll = tmp_path / f"{identifier}.dll"
        dll.write_bytes(zf.read(f"binaries/win64/{identifier}.dll"))
    objdump = shutil.which("x86_64-w64-mingw32-objdump")
    text = subprocess.run([objdump, "-p", str(dll)], capture_output=True, text=True, check=True).stdout
    imported = {line.split(":", 1)[1].strip().lower() for line in text.splitlines() if "DLL Name:" in line}
    assert imported and imported <= SYSTEM_DLLS, imported
    exported = set(re.findall(r"\]\s+(fmi2\w+)", text))
    assert {"fmi2Instantiate", "fmi2DoStep", "fmi2GetReal", "fmi2SetReal", "fmi2FreeInstance",
            "fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2SerializeFMUstate"} <= exported
