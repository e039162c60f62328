"""The FMI state machines, as the standard's tables give them: every entry point in every state an instance
reaches, walked by C hosts (``c_host/fmi2_state_walk.c``, ``c_host/fmi3_state_walk.c``).

The native FMUs are compiled from the sources they ship with AddressSanitizer and UndefinedBehaviorSanitizer,
and so are the walkers: a report fails the test.  The pythonfmu FMUs (FMI 2.0 co-simulation) are walked by the
same FMI 2.0 walker without the sanitizers, which the Python they start cannot run under.

The tables below are the standard's, written out here from its text: FMI 2.0's tables of sections 3.2.3
(Model Exchange) and 4.2.4 (co-simulation), and FMI 3.0's state descriptions (sections 2.3, 3.2 and 4.2), for
the states these FMUs reach.  A call allowed there must succeed, or be one the FMU does not implement; any
other is fmi2Error or fmi3Error with a message that names the call and the state (or the interface).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import fmpy
import pytest
from conftest import NativeBuilds
from test_c_host import HEADERS

from quadcosim.fmus import FMUS, shim

pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")

WALKERS = Path(__file__).parent / "c_host"
I, INIT, EVENT, CT, STEP, TERM = ("Instantiated", "InitializationMode", "EventMode", "ContinuousTimeMode", "StepMode",
                                  "Terminated")
ALL = {I, INIT, EVENT, CT, STEP, TERM}
#: The standard's words for each state, one of which a refusal must name.
WORDS = {I: ["Instantiated"], INIT: ["Initialization Mode"], EVENT: ["Event Mode"], CT: ["Continuous-Time Mode"],
         STEP: ["stepComplete", "Step Mode"], TERM: ["Terminated"]}
FMU_STATE_CALLS = ("GetFMUstate", "SetFMUstate", "FreeFMUstate", "SerializedFMUstateSize", "SerializeFMUstate",
                   "DeSerializeFMUstate")

# -- FMI 2.0: the state each function may be called in, by interface ------------------------------------------
FMI2_COMMON = {"SetDebugLogging": ALL, "SetupExperiment": {I}, "EnterInitializationMode": {I},
               "ExitInitializationMode": {INIT}, "Reset": ALL, **{name: ALL for name in FMU_STATE_CALLS}}
FMI2 = {
    "me": {**FMI2_COMMON, "Terminate": {EVENT, CT},
           **dict.fromkeys(["GetReal", "GetInteger", "GetBoolean", "GetString"], {INIT, EVENT, CT, TERM}),
           "SetReal": {I, INIT, EVENT, CT},
           **dict.fromkeys(["SetInteger", "SetBoolean", "SetString"], {I, INIT, EVENT}),
           "GetDirectionalDerivative": {INIT, EVENT, CT, TERM}, "EnterEventMode": {EVENT, CT},
           "NewDiscreteStates": {EVENT}, "EnterContinuousTimeMode": {EVENT}, "CompletedIntegratorStep": {CT},
           "SetTime": {EVENT, CT}, "SetContinuousStates": {CT}, "GetEventIndicators": {INIT, EVENT, CT, TERM},
           "GetContinuousStates": {INIT, EVENT, CT, TERM}, "GetDerivatives": {EVENT, CT, TERM},
           "GetNominalsOfContinuousStates": {I, EVENT, CT, TERM}},
    "cs": {**FMI2_COMMON, "Terminate": {STEP},
           **dict.fromkeys(["GetReal", "GetInteger", "GetBoolean", "GetString"], {INIT, STEP, TERM}),
           **dict.fromkeys(["SetReal", "SetInteger", "SetBoolean", "SetString"], {I, INIT, STEP}),
           "GetDirectionalDerivative": {INIT, STEP, TERM}, "SetRealInputDerivatives": {I, INIT, STEP},
           "GetRealOutputDerivatives": {STEP, TERM}, "DoStep": {STEP}, "CancelStep": set(),  # a step in progress
           **dict.fromkeys(["GetStatus", "GetRealStatus", "GetIntegerStatus", "GetBooleanStatus",
                            "GetStringStatus"], {STEP, TERM})},
}
#: What the FMUs do not implement: refused wherever they are called.
FMI2_UNSUPPORTED = {"SetRealInputDerivatives", "GetRealOutputDerivatives", "CancelStep"}
#: The status inquiries the walker makes of a step that is neither pending nor discarded: FMI 2.0 answers
#: fmi2Discard, the status not being available (section 4.2.3).
FMI2_NOT_AVAILABLE = {"GetStatus", "GetIntegerStatus", "GetStringStatus"}

# -- FMI 3.0 ----------------------------------------------------------------------------------------------------
_FMI3_GETS = ["GetFloat64", "GetInt32", "GetBoolean", "GetFloat32", "GetUInt64", "GetString", "GetBinary"]
_FMI3_DISCRETE_SETS = ["SetInt32", "SetBoolean", "SetUInt64", "SetString", "SetBinary"]
FMI3_COMMON = {"SetDebugLogging": ALL, "EnterInitializationMode": {I}, "ExitInitializationMode": {INIT},
               "Reset": ALL, **{name.replace("state", "State").replace("DeSerialize", "Deserialize"): ALL
                                for name in FMU_STATE_CALLS}, **dict.fromkeys(_FMI3_GETS, ALL)}
FMI3 = {
    "me": {**FMI3_COMMON, "Terminate": {EVENT, CT}, "EnterEventMode": {CT},
           **dict.fromkeys(["SetFloat64", "SetFloat32"], {I, INIT, EVENT, CT}),
           **dict.fromkeys(_FMI3_DISCRETE_SETS, {I, INIT, EVENT}),
           **dict.fromkeys(["GetDirectionalDerivative", "GetAdjointDerivative"], {INIT, EVENT, CT, TERM}),
           "EnterConfigurationMode": {I, EVENT}, "UpdateDiscreteStates": {EVENT}, "EnterContinuousTimeMode": {EVENT},
           "CompletedIntegratorStep": {CT}, "SetTime": {EVENT, CT}, "SetContinuousStates": {CT},
           **dict.fromkeys(["GetContinuousStates", "GetContinuousStateDerivatives", "GetEventIndicators",
                            "GetNominalsOfContinuousStates"], {INIT, EVENT, CT, TERM}),
           **dict.fromkeys(["GetNumberOfContinuousStates", "GetNumberOfEventIndicators"], ALL)},
    # co-simulation without event mode (eventModeUsed = false, which the FMUs require)
    "cs": {**FMI3_COMMON, "Terminate": {STEP},
           **dict.fromkeys(["SetFloat64", "SetFloat32", *_FMI3_DISCRETE_SETS], {I, INIT, STEP}),
           **dict.fromkeys(["GetDirectionalDerivative", "GetAdjointDerivative"], {INIT, STEP, TERM}),
           "EnterConfigurationMode": {I, STEP}, "DoStep": {STEP}},
}
FMI3_UNSUPPORTED = {"GetAdjointDerivative", "EnterConfigurationMode", "EnterStepMode"}


def walker(source: str, binary: Path, sanitized: bool) -> Path:
    flags = ["-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-g"] if sanitized else []
    subprocess.run(["cc", "-std=c99", "-Wall", "-O1", *flags, f"-I{HEADERS}", str(WALKERS / source), "-o",
                    str(binary), "-ldl"], check=True)
    return binary


@pytest.fixture(scope="module")
def walkers(tmp_path_factory: pytest.TempPathFactory) -> dict[tuple[int, bool], Path]:
    folder = tmp_path_factory.mktemp("walkers")
    return {(version, sanitized): walker(f"fmi{version}_state_walk.c", folder / f"walk{version}{sanitized}",
                                         sanitized) for version in (2, 3) for sanitized in (True, False)}


def sanitized_fmu(fmu: Path, folder: Path) -> Path:
    """``fmu`` unpacked into ``folder``, its binary for this platform compiled again from the sources it ships, with
    the sanitizers."""
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(folder)
    md = fmpy.read_model_description(str(folder))
    platform = "linux64" if md.fmiVersion.startswith("2") else "x86_64-linux"
    sources = folder / "sources"
    binary = folder / "binaries" / platform / f"{md.coSimulation.modelIdentifier}.so"
    subprocess.run(["cc", "-std=c99", "-O1", "-g", "-shared", "-fPIC", "-ffp-contract=off",
                    "-fsanitize=address,undefined", "-fno-sanitize-recover=all", f"-I{sources}",
                    *map(str, sorted(sources.glob("*.c"))), "-o", str(binary)], check=True)
    return folder


def walk(walker_binary: Path, folder: Path, interface: str) -> list[tuple[str, str, str, str]]:
    """Each walked (state, call, status, message); the walker's own exit and stderr checked (no sanitizer's
    report)."""
    md = fmpy.read_model_description(str(folder))

    def first(test) -> int:
        return next((v.valueReference for v in md.modelVariables if test(v)), -1)
    arguments = [str(folder), md.coSimulation.modelIdentifier, interface, str(len(md.derivatives)),
                 str(md.numberOfEventIndicators or 0), str(first(lambda v: v.causality == "output")),
                 str(first(lambda v: v.causality == "input")), str(first(lambda v: v.type in ("Integer", "Int32"))),
                 str(first(lambda v: v.type == "Boolean"))]
    environment = {**os.environ, "ASAN_OPTIONS": "detect_leaks=1", "UBSAN_OPTIONS": "print_stacktrace=1"}
    process = subprocess.run([str(walker_binary), *arguments], capture_output=True, text=True, timeout=600,
                             env=environment)
    assert process.returncode == 0 and not process.stderr.strip(), process.stderr[-3000:]
    return [tuple(line.split(" ", 3)) for line in process.stdout.splitlines()]


def hold_to_the_table(walked: list[tuple[str, str, str, str]], folder: Path, interface: str) -> None:
    md = fmpy.read_model_description(str(folder))
    version = int(md.fmiVersion[0])
    table, unsupported = (FMI2, FMI2_UNSUPPORTED) if version == 2 else (FMI3, FMI3_UNSUPPORTED)
    allowed_in = table[interface]
    element = ElementTree.parse(folder / "modelDescription.xml").find("ModelExchange" if interface == "me"
                                                                      else "CoSimulation")
    if "true" not in (element.get("providesDirectionalDerivative"), element.get("providesDirectionalDerivatives")):
        unsupported = {*unsupported, "GetDirectionalDerivative"}  # (fmpy does not read FMI 3.0's flag)
    prefix = f"fmi{version}"
    other = {name for tables in table.values() for name in tables} - set(allowed_in)
    assert {call for _, call, _, _ in walked} >= {prefix + name for name in allowed_in}, "a call was not walked"
    for state, call, status, message in walked:
        name = call.removeprefix(prefix)
        if status == "absent":  # the pythonfmu FMUs have no Model Exchange
            assert not allowed_in.get(name), (state, call)
            continue
        if state in allowed_in.get(name, set()) and name not in unsupported:
            assert status == ("2" if version == 2 and name in FMI2_NOT_AVAILABLE else "0"), (state, call, message)
        elif name in unsupported and "not supported" in message.lower():
            assert status == "3", (state, call, message)
        else:
            assert status == "3", (state, call, message)  # fmi2Error, fmi3Error
            assert call in message, (state, call, message)
            assert (any(word in message for word in WORDS[state])
                    or name in other and "instantiated for" in message), (state, call, message)


@pytest.mark.parametrize("interface", ["cs", "me"])
@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("component", [pytest.param(c, marks=() if c == "plant" else pytest.mark.slow)
                                       for c in FMUS])
def test_native_fmus_hold_to_the_standards_state_tables_under_the_sanitizers(walkers, native_builds: NativeBuilds,
                                                                            tmp_path, component, version, interface):
    folder = sanitized_fmu(native_builds(component, fmi_version=version), tmp_path / "fmu")
    hold_to_the_table(walk(walkers[version, True], folder, interface), folder, interface)


@pytest.mark.skipif(shim.shared_libpython() is None, reason="this Python has no shared libpython for a C host")
@pytest.mark.parametrize("component", ["plant", pytest.param("human", marks=pytest.mark.slow)])
def test_pythonfmu_fmus_hold_to_the_standards_co_simulation_table(walkers, fmu_paths, tmp_path, component):
    folder = tmp_path / "fmu"
    with zipfile.ZipFile(fmu_paths[component]) as zf:
        zf.extractall(folder)
    hold_to_the_table(walk(walkers[2, False], folder, "cs"), folder, "cs")
