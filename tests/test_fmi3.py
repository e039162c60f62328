"""The native FMUs in FMI 3.0, co-simulation and Model Exchange: held to the FMI 3.0 schema and fmpy's checks,
to the pythonfmu FMUs' numbers, and to the FMI 2.0 FMUs bit for bit, in fmpy and in quadcosim's master.  The C
host and the other platforms' binaries are tested beside FMI 2.0's (``test_c_host.py``, ``test_native.py``)."""

from __future__ import annotations

import shutil
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from conftest import QUIET, UNDER_TEST
from fmpy.fmi3 import FMU3Slave
from fmpy.model_description import read_build_description
from fmpy.validation import validate_fmu
from test_model_exchange import BOUND, CASES, EVENT_INDICATORS, ME_REFUSED, at, largest_difference, refusal
from test_model_exchange import simulate as simulate_held
from test_native import run_steps

from quadcosim.fmus import FMUS
from quadcosim.fmus.native import build as native
from quadcosim.orchestrator import catalogue
from quadcosim.orchestrator.builds import archive_name, fmu_folder
from quadcosim.orchestrator.cli import main
from quadcosim.orchestrator.engine.component import ComponentError
from quadcosim.orchestrator.engine.loading import open_component
from quadcosim.orchestrator.experiments import simulate

pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")
# The tests of the whole FMI 3.0 build (a minute of compiling, five binaries an FMU) are among the slow ones
# (pytest -m slow); the refusals and one FMU run in the README's command.


def held_inputs(fmu: Path) -> dict[str, float]:
    md = fmpy.read_model_description(str(fmu))
    return {v.name: 0.1 * (i + 1) for i, v in enumerate(v for v in md.modelVariables if v.causality == "input")}


@pytest.mark.slow
@pytest.mark.parametrize("component", UNDER_TEST)
def test_fmi3_fmu_passes_fmpys_validation_and_builds_from_its_build_description(fmi3_fmus, component):
    """fmpy validates the model description against the FMI 3.0 schema and its own rules, and the build
    description against its schema; the build description lists the sources the binary is compiled from."""
    fmu = fmi3_fmus[component]
    assert validate_fmu(str(fmu)) == []
    md = fmpy.read_model_description(str(fmu))
    assert md.fmiVersion == "3.0" and md.modelExchange is not None
    assert md.coSimulation.canHandleVariableCommunicationStepSize and md.coSimulation.canGetAndSetFMUstate
    assert md.numberOfEventIndicators == EVENT_INDICATORS.get(component, 0)
    [configuration] = read_build_description(str(fmu), validate=True)
    with zipfile.ZipFile(fmu) as zf:
        names = zf.namelist()
    sources = configuration.sourceFileSets[0].sourceFiles
    assert "fmi3.c" in sources and "fmi2.c" not in sources
    assert all(f"sources/{name}" in names for name in sources)
    built = {p.name for p in native.platforms(fmi_version=3)[0]}
    assert {name.split("/")[1] for name in names if name.startswith("binaries/")} == built
    assert "x86_64-linux" in built


@pytest.mark.slow
@pytest.mark.parametrize("component", UNDER_TEST)
def test_fmi3_fmu_declares_the_variables_of_the_fmi2_fmu(fmi3_fmus, native_builds, component):
    """The same names, value references, causalities, variabilities, units, descriptions, start values and
    dependencies; the types in FMI 3.0's names; and the independent time after every other variable."""
    types = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}

    def variables(fmu: Path, rename: dict[str, str]) -> tuple:
        md = fmpy.read_model_description(str(fmu))
        listed = [(v.name, v.valueReference, rename.get(v.type, v.type), v.causality, v.variability, v.unit,
                   v.description, v.start) for v in md.modelVariables if v.causality != "independent"]
        # a derivative depends on every known: no list
        structure = [[(u.variable.name, u.dependencies and sorted(d.name for d in u.dependencies)) for u in unknowns]
                     for unknowns in (md.outputs, md.derivatives, md.initialUnknowns)]
        return listed, structure
    assert variables(fmi3_fmus[component], {}) == variables(native_builds(component), types)
    md = fmpy.read_model_description(str(fmi3_fmus[component]))
    [time] = [v for v in md.modelVariables if v.causality == "independent"]
    assert (time.name, time.type, time.unit, time.valueReference) == ("time", "Float64", "s",
                                                                       len(md.modelVariables) - 1)


@pytest.mark.slow
@pytest.mark.parametrize("component", list(FMUS))
def test_fmpy_simulates_the_fmi3_fmu_as_the_fmi2_fmu_and_the_pythonfmu_fmu(fmi3_fmus, native_builds, fmu_paths,
                                                                            component):
    """fmpy's own co-simulation loop, inputs held: FMI 3.0 gives FMI 2.0's numbers bit for bit, and the pythonfmu
    FMU's to 1e-12 (the native build's bound against it)."""
    fmu = fmi3_fmus[component]
    start = {**held_inputs(fmu), **(QUIET if component.startswith("plant") else {})}

    def simulated(path: Path) -> np.ndarray:
        result = fmpy.simulate_fmu(str(path), stop_time=0.5, output_interval=1e-3, start_values=start)
        return np.array(result.tolist())
    fmi3 = simulated(fmu)
    np.testing.assert_array_equal(fmi3, simulated(native_builds(component)))
    np.testing.assert_allclose(fmi3, simulated(fmu_paths[component]), rtol=1e-12, atol=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("component", list(CASES))
def test_fmi3_model_exchange_under_cvode_gives_the_pythonfmu_cosimulation_and_the_fmi2_numbers(
        fmi3_fmus, native_builds, fmu_paths, component):
    """fmpy's CVode on FMI 3.0's Model Exchange, inputs held: the pythonfmu FMU's exact co-simulation to 1e-6 (as
    FMI 2.0's), and FMI 2.0's Model Exchange run bit for bit (the same derivatives in fmpy's two loops)."""
    case = CASES[component]
    me = simulate_held(fmi3_fmus[component], case, "ModelExchange")
    cs = simulate_held(fmu_paths[component], case, "CoSimulation")
    difference, name = largest_difference(at(me, cs["time"]), cs)
    assert difference < BOUND, (name, difference)
    np.testing.assert_array_equal(np.array(me.tolist()),
                                  np.array(simulate_held(native_builds(component), case, "ModelExchange").tolist()))


@pytest.mark.slow
@pytest.mark.parametrize("case", list(ME_REFUSED))
def test_fmi3_model_exchange_refuses_what_fmi2_refuses_with_the_same_message(fmi3_fmus, case):
    component, starts, held, message = ME_REFUSED[case]
    assert message in refusal(fmi3_fmus[component], {**starts, **held}, "ModelExchange")


def test_one_fmi3_fmu_validates_and_steps_to_the_fmi2_numbers(native_builds, fmu_paths):
    """One FMU of each version, in fmpy's validation and through quadcosim's Component, inputs held; and its
    Model Exchange under fmpy's CVode against the pythonfmu FMU's exact co-simulation."""
    fmu3, fmu2 = native_builds("admittance", fmi_version=3), native_builds("admittance")
    assert validate_fmu(str(fmu3)) == []
    inputs = held_inputs(fmu3)
    np.testing.assert_array_equal(run_steps(fmu3, "admittance", inputs, 200, 1e-3),
                                  run_steps(fmu2, "admittance", inputs, 200, 1e-3))
    me = simulate_held(fmu3, CASES["admittance"], "ModelExchange")
    cs = simulate_held(fmu_paths["admittance"], CASES["admittance"], "CoSimulation")
    assert largest_difference(at(me, cs["time"]), cs)[0] < BOUND


#: Calls that an FMU refuses, each as what the Component does before it fails.
REFUSED = {
    "a parameter out of range": lambda c: (c.setup(0.0, parameters={"Mx": -1.0}), c.exit_initialization()),
    "a fixed parameter after initialisation": lambda c: (c.setup(0.0), c.exit_initialization(), c.set({"Mx": 2.0})),
    "a non-finite input": lambda c: (c.setup(0.0), c.exit_initialization(), c.set({"Fx": float("nan")}),
                                     c.step(0.0, 1e-3)),
    "a zero step": lambda c: (c.setup(0.0), c.exit_initialization(), c.step(0.0, 0.0)),
    "an output set": lambda c: (c.setup(0.0), c.set({"xr": 1.0})),
    "a set after terminate": lambda c: (c.setup(0.0), c.exit_initialization(), c.fmu.terminate(),
                                        c.set({"Fx": 1.0})),
}


@pytest.mark.parametrize("case", list(REFUSED))
def test_fmi3_fmu_refuses_what_the_fmi2_fmu_refuses_with_the_same_message(native_builds, case):
    """The same refusal, fmi3Error for fmi2Error, and the same message but for the calls' names (and FMI 2.0's
    name of Step Mode, stepComplete)."""
    def refusal(fmu: Path) -> tuple[str, str]:
        with open_component(fmu, "admittance") as c, pytest.raises(ComponentError) as error:
            REFUSED[case](c)
        return error.value.call, str(error.value)
    call3, text3 = refusal(native_builds("admittance", fmi_version=3))
    call2, text2 = refusal(native_builds("admittance"))
    assert call3.startswith("fmi3") and call2.startswith("fmi2")
    assert "returned fmi3Error" in text3
    expected = (text2.replace(call2, call3).replace("fmi2Error", "fmi3Error").replace("fmi2", "fmi3")
                .replace("stepComplete", "Step Mode"))
    assert text3 == expected


@pytest.mark.slow
def test_fmi3_state_is_saved_restored_and_serialised(fmi3_fmus):
    """fmi3GetFMUState, fmi3SetFMUState and the serialised state, through fmpy: a restored state steps to the
    same outputs as the original; a corrupted serialised state is refused."""
    fmu = fmi3_fmus["estimator"]
    md = fmpy.read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    outputs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    slave = FMU3Slave(guid=md.guid, unzipDirectory=fmpy.extract(str(fmu)), modelIdentifier=md.coSimulation.
                      modelIdentifier, instanceName="estimator")
    messages = []
    slave.instantiate(logMessage=lambda env, status, category, message: messages.append(message.decode()))
    slave.enterInitializationMode(startTime=0.0)
    slave.setFloat64([vr["meas_x"], vr["T"]], [0.2, 19.6])
    slave.exitInitializationMode()

    def steps(k0: int, n: int) -> list[float]:
        for k in range(k0, k0 + n):
            slave.doStep(k * 1e-3, 1e-3)
        return slave.getFloat64(outputs)
    steps(0, 10)
    saved = slave.getFMUState()
    serialised = slave.serializeFMUState(saved)
    after = steps(10, 20)
    slave.setFMUState(saved)
    assert steps(10, 20) == after
    slave.setFMUState(slave.deserializeFMUState(serialised))
    assert steps(10, 20) == after
    corrupt = bytearray(serialised)
    corrupt[-1] ^= 0xFF
    with pytest.raises(Exception, match="fmi3DeserializeFMUState"):
        slave.deserializeFMUState(bytes(corrupt))
    assert messages[-1] == "the serialised state is corrupt: its checksum does not match"
    slave.freeFMUState(saved)
    with pytest.raises(Exception, match="fmi3DoStep"):  # the refusal left the instance Terminated (FMI 3.0, 2.3.1)
        slave.doStep(0.03, 1e-3)
    assert messages[-1].startswith("fmi3DoStep is refused: the instance is Terminated")
    slave.freeInstance()


@pytest.mark.slow
@pytest.mark.parametrize("name", catalogue.names())
def test_every_experiment_runs_from_the_fmi3_archive_as_from_the_fmi2_archive(native3_build_dir, native_archive,
                                                                              name):
    """quadcosim's master runs the FMI 3.0 archive (fmi3GetFloat64, fmi3SetFloat64 and fmi3DoStep, from C) to
    the FMI 2.0 archive's numbers, bit for bit."""
    fmi3 = simulate(native3_build_dir / archive_name(native=True, fmi_version=3), name, progress=False)
    fmi2 = simulate(native_archive, name, progress=False)
    assert fmi3.names == fmi2.names
    np.testing.assert_array_equal(fmi3.data, fmi2.data)


@pytest.mark.slow
def test_differential_python_loop_runs_the_fmi3_archive_as_the_compiled_loop(native3_build_dir):
    """The plain-Python loop calls FMI 3.0's functions through ctypes, to the compiled loop's numbers."""
    archive = native3_build_dir / archive_name(native=True, fmi_version=3)
    python = simulate(archive, "fig8-circle-force", stop_time=4.0, progress=False, loop="python")
    compiled = simulate(archive, "fig8-circle-force", stop_time=4.0, progress=False, loop="compiled")
    np.testing.assert_array_equal(python.data, compiled.data)


@pytest.mark.slow
def test_a_system_of_fmi2_and_fmi3_fmus_runs_as_either(native3_build_dir, native_archive, tmp_path):
    """The FMI 2.0 archive with its plant and estimator replaced by their FMI 3.0 FMUs: the same numbers."""
    mixed = tmp_path / "mixed.ssp"
    replaced = {f"resources/{name}.fmu": fmu_folder(native3_build_dir, 3) / f"{name}.fmu"
                for name in ("plant", "estimator")}
    with zipfile.ZipFile(native_archive) as source, zipfile.ZipFile(mixed, "w") as target:
        for item in source.infolist():
            data = replaced[item.filename].read_bytes() if item.filename in replaced else source.read(item)
            target.writestr(item, data)
    fmi2 = simulate(native_archive, "fig7-force-k09", stop_time=3.0, progress=False)
    both = simulate(mixed, "fig7-force-k09", stop_time=3.0, progress=False)
    np.testing.assert_array_equal(both.data, fmi2.data)


@pytest.mark.slow
def test_build_native_fmi3_says_which_platforms_it_built(native3_build_dir, capsys):
    """``--fmi 3`` names FMI 3.0's platform tuples; without ``--native`` it is refused, with no traceback."""
    assert "quadcosim: FMI 3.0 binaries for x86_64-linux (cc)" in native.platform_line(3)
    assert main(["build", "--fmi", "3"]) == 1
    err = capsys.readouterr().err
    assert "--fmi 3 applies to native builds only" in err and "Traceback" not in err
