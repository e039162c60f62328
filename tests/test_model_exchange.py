"""FMI 2.0 Model Exchange of the native FMUs, in fmpy: its validation, and its CVode runs against independent truths.

The truths: the pythonfmu FMU's co-simulation with the inputs held (an exact
zero-order hold of the same linear system), scipy's ``solve_ivp`` of
`model.nonlinear_derivative`, and the push's and the dwell's times from their
parameters.  Where the native co-simulation FMU is the comparison, the test is
named differential.
"""

from __future__ import annotations

from pathlib import Path

import fmpy
import numpy as np
import pytest
from conftest import QUIET
from fmpy.validation import validate_fmu
from scipy.integrate import solve_ivp

from quadcosim.fmus import FMUS, model
from quadcosim.fmus.declarations import INTERFACES
from quadcosim.fmus.model_description import state_names
from quadcosim.orchestrator.builds import fmu_folder
from quadcosim.orchestrator.engine.loading import open_component

#: The tolerance of CVode in these runs, and the bound of an ME run against the exact co-simulation.
TOLERANCE, BOUND = 1e-10, 1e-6
#: Held inputs and parameters under which each component moves.
CASES = {
    "plant": {"T": 9.0, "p_cmd": 0.1, "q_cmd": -0.05, "Fx": 1.0, **QUIET},
    "estimator": {"T": 9.0, "p_cmd": 0.1, "meas_x": 0.2, "meas_phi": 0.01},
    "admittance": {"Fx": 3.0, "Fy": 1.0, "xd": 0.5},
    "controller": {"x": 0.3, "xr": 1.0},
    "trajectory": {"mode": model.TRAJECTORY_CIRCLE},
    "human": {"t_start": 0.1, "t_end": 0.3},
}


#: The event indicators of the FMUs that have them: the admittance's switch, one per axis.
EVENT_INDICATORS = {"admittance": 3}


def native_fmu(native_build_dir: Path, component: str) -> str:
    return str(fmu_folder(native_build_dir, 2) / f"{component}.fmu")


def simulate(fmu: str | Path, case: dict, fmi_type: str, stop: float = 0.5, **kwargs: object) -> np.ndarray:
    """fmpy's run of ``fmu`` with the inputs of ``case`` held and its other values as start values; for Model
    Exchange under CVode, the value after each event where an instant is recorded twice."""
    description = fmpy.read_model_description(str(fmu))
    inputs = [v.name for v in description.modelVariables if v.causality == "input"]
    outputs = [v.name for v in description.modelVariables if v.causality == "output"]
    held = np.array([(t, *(case.get(n, 0.0) for n in inputs)) for t in (0.0, stop)],
                    dtype=[("time", float), *((n, float) for n in inputs)]) if inputs else None
    result = fmpy.simulate_fmu(str(fmu), fmi_type=fmi_type, stop_time=stop, output_interval=1e-3, input=held,
                               start_values={k: v for k, v in case.items() if k not in inputs}, output=outputs,
                               relative_tolerance=TOLERANCE, **kwargs)
    t = result["time"]
    return result[np.r_[t[1:] != t[:-1], True]]


def at(result: np.ndarray, times: np.ndarray) -> np.ndarray:
    return result[np.searchsorted(result["time"], times - 1e-12)]


def largest_difference(a: np.ndarray, b: np.ndarray) -> tuple[float, str]:
    return max((float(np.max(np.abs(a[n] - b[n]))), n) for n in a.dtype.names if n != "time")


@pytest.mark.parametrize("component", FMUS)
def test_native_fmu_declares_model_exchange_and_passes_fmpys_validation(native_build_dir, component):
    """fmpy's validation (the FMI 2.0 schema and its rules, Derivatives and InitialUnknowns included) passes, and
    the model description declares Model Exchange beside co-simulation, with a state per output it integrates."""
    fmu = native_fmu(native_build_dir, component)
    assert validate_fmu(fmu) == []
    description = fmpy.read_model_description(fmu)
    assert description.modelExchange is not None and description.coSimulation is not None
    assert description.numberOfEventIndicators == EVENT_INDICATORS.get(component, 0)
    states = [d.variable.derivative.name for d in description.derivatives]
    outputs = [v.name for v in INTERFACES[component].outputs]
    assert states == [state_names(name)[0] for name in outputs[:len(states)]]


@pytest.mark.parametrize("component", [c for c in FMUS if c in CASES])
def test_model_exchange_under_cvode_gives_the_pythonfmu_cosimulation(native_build_dir, fmu_paths, component):
    """With the inputs held, a zero-order hold is exact: CVode at rtol 1e-10 on the native FMU's derivatives must
    give the pythonfmu FMU's co-simulation numbers at every communication point, to 1e-6."""
    case = CASES[component]
    me = simulate(native_fmu(native_build_dir, component), case, "ModelExchange")
    cs = simulate(fmu_paths[component], case, "CoSimulation")
    difference, name = largest_difference(at(me, cs["time"]), cs)
    assert difference < BOUND, (name, difference)


def test_nonlinear_vehicle_under_cvode_follows_scipys_solution_of_the_model(native_build_dir):
    """The rigid body (variant 0) under CVode against scipy's solve_ivp of model.nonlinear_derivative, both to
    tight tolerances, inputs held."""
    case = {"T": 9.0, "p_cmd": 0.1, "q_cmd": -0.05, "Fx": 1.0, "variant": model.NONLINEAR_RIGID_BODY, **QUIET}
    me = simulate(native_fmu(native_build_dir, "plant_nonlinear"), case, "ModelExchange")
    interface = INTERFACES["plant_nonlinear"]
    values = {**interface.start_values(), **case}
    u = [case.get(n, 0.0) for n in interface.input_arrays["u"]]
    parameters = [values[n] for n in (*model.VEHICLE_PARAMETERS, *model.NONLINEAR_PARAMETERS)]
    xi0 = [values[f"{n}0"] for n in model.STATE_NAMES]
    truth = solve_ivp(lambda t, xi: model.nonlinear_derivative(list(xi), u, *parameters, model.NONLINEAR_RIGID_BODY),
                      (0.0, 0.5), xi0, method="DOP853", rtol=1e-12, atol=1e-12, t_eval=me["time"])
    for k, name in enumerate(model.STATE_NAMES):
        np.testing.assert_allclose(me[name], truth.y[k], rtol=0, atol=BOUND, err_msg=name)


def events_of(fmu: str, component: str, starts: dict, inputs: dict, stop: float) -> list[tuple[float, list]]:
    """The FMU's own time events through FMI 2.0's Model Exchange calls (Component, interface "me"), from its
    first event update to ``stop``: at each, the time and the outputs before and after it."""
    with open_component(fmu, component, interface="me") as c:
        outputs = c.names("output", "Real")
        c.setup(0.0, parameters=starts)
        c.set(inputs)
        c.exit_initialization()
        t, events = c.event_update(at_initialisation=True), []
        for _ in range(100):  # bounded: the tests' FMUs have a few events
            if not t <= stop:
                break
            c.set_time(t)
            before = c.get(outputs)
            following = c.event_update()
            events.append((t, before, c.get(outputs)))
            t = following
        return events


def test_push_edges_are_time_events_at_t_start_and_t_end(native_build_dir):
    """The push is on from t_start to t_end exactly: the FMU announces both edges as its next time events, and
    its output changes at each, held in between."""
    case = {"t_start": 0.1234, "t_end": 0.3456, "amplitude_x": 2.0}
    events = events_of(native_fmu(native_build_dir, "human"), "human", case, {}, stop=1.0)
    assert [t for t, _, _ in events] == [case["t_start"] - model.EDGE_TOLERANCE,
                                        case["t_end"] - model.EDGE_TOLERANCE]
    assert [(before[0], after[0]) for _, before, after in events] == [(0.0, 2.0), (2.0, 0.0)]


def test_dwell_switch_turns_on_at_a_time_event_dwell_seconds_after_the_force_rose(native_build_dir):
    """Switch rule 2 (model.DwellSwitch) in continuous time: a held force above the threshold from t = 0 makes
    the FMU announce a time event at t = dwell exactly, where the switch passes it."""
    dwell = 0.0375
    case = {"switch_mode": model.SWITCH_DWELL, "dwell": dwell, "threshold": 1.0}
    events = events_of(native_fmu(native_build_dir, "admittance"), "admittance", case, {"Fx": 3.0}, stop=1.0)
    [(t, before, after)] = events
    applied = INTERFACES["admittance"].outputs.index(INTERFACES["admittance"]["Fx_applied"])
    assert t == dwell and (before[applied], after[applied]) == (0.0, 3.0)


@pytest.mark.parametrize("switch_mode", model.SWITCH_MODES)
def test_event_indicators_are_where_the_admittances_switch_turns_and_read_as_variables(native_build_dir,
                                                                                       switch_mode):
    """Each rule's indicators from the held estimated force (F^ = (3, -1, 0) N, threshold 0.5 N): F^i - 0.5 for
    rule 0, |F^i| - 0.5 for rule 1, |F^| - 0.5 (then 1, 1) for rule 2; fmi2GetReal of switch.x, .y, .z gives
    fmi2GetEventIndicators' values."""
    force, threshold = np.array([3.0, -1.0, 0.0]), 0.5
    expected = {model.SWITCH_POSITIVE: force - threshold, model.SWITCH_ABSOLUTE: np.abs(force) - threshold,
                model.SWITCH_DWELL: [np.linalg.norm(force) - threshold, 1.0, 1.0]}[switch_mode]
    with open_component(native_fmu(native_build_dir, "admittance"), "admittance", interface="me") as c:
        c.setup(0.0, parameters={"threshold": threshold, "switch_mode": switch_mode})
        c.set(dict(zip(("Fx", "Fy", "Fz"), force)))
        c.exit_initialization()
        np.testing.assert_allclose(c.event_indicators(), expected, rtol=0, atol=1e-15)
        np.testing.assert_array_equal(c.get(["switch.x", "switch.y", "switch.z"]), c.event_indicators())


def test_differential_noise_samples_are_time_events_with_the_cosimulation_samples(native_build_dir):
    """The measurement noise is drawn at a time event per sample: y - C xi under Model Exchange is the native
    co-simulation's noise, sample for sample."""
    case = {"T": 9.0, "noise_sample_time": 0.01}
    fmu = native_fmu(native_build_dir, "plant")
    me, cs = simulate(fmu, case, "ModelExchange", stop=0.2), simulate(fmu, case, "CoSimulation", stop=0.2)
    me = at(me, cs["time"])
    for measured, index in zip(model.MEASUREMENT_NAMES, model.MEASURED_STATES):
        state = model.STATE_NAMES[index]
        np.testing.assert_allclose(me[measured] - me[state], cs[measured] - cs[state], rtol=0, atol=1e-12)
    assert np.ptp(cs["meas_x"] - cs["x"]) > 0  # the noise is on


#: What a Model Exchange run is refused for: (component, start values, held inputs, the co-simulation's message).
ME_REFUSED = {
    "a parameter out of range": ("admittance", {"Mx": -1.0}, {}, "parameter Mx = -1.0 is refused: it must be > 0"),
    "a non-finite input": ("plant", {}, {"Fx": float("nan")},
                           "input Fx = nan at t = 0.0 is refused: it must be finite"),
    "the authors' vehicle": ("plant_nonlinear", {"variant": model.NONLINEAR_AUTHORS}, {},
                             "parameter variant = 1 is refused: the authors' model sets its torques after each step, "
                             "which Model Exchange cannot integrate (co-simulation can; variant 0 is the rigid body)"),
}


def refusal(fmu: str | Path, values: dict, fmi_type: str) -> list[str]:
    """The messages of ``fmu``'s refused run with the start values and held inputs ``values``."""
    messages: list[str] = []
    with pytest.raises(Exception, match="status 3"):  # the message is the logger's last argument in either FMI
        simulate(fmu, values, fmi_type, stop=0.01, logger=lambda *arguments: messages.append(arguments[-1].decode()))
    return messages


@pytest.mark.parametrize("case", list(ME_REFUSED))
def test_model_exchange_refuses_what_cosimulation_refuses_with_the_same_message(native_build_dir, case):
    component, starts, held, message = ME_REFUSED[case]
    fmu = native_fmu(native_build_dir, component)
    assert message in refusal(fmu, {**starts, **held}, "ModelExchange")
    if case != "the authors' vehicle":  # co-simulation integrates that one
        assert message in refusal(fmu, {**starts, **held}, "CoSimulation")
