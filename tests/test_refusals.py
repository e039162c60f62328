"""What the FMUs refuse, in both builds, whatever the host's loggingOn: a bad parameter, input or call."""

from __future__ import annotations

import subprocess
import sys

import pytest
from fmpy.fmi2 import fmi2Error, fmi2OK

from quadcosim.fmus import model
from quadcosim.orchestrator.engine.component import Component, ComponentError

STATES = list(model.STATE_NAMES)
PLANT = model.VEHICLE

BAD_PARAMETERS = [
    ("plant", "m", 0.0), ("plant", "m", -2.0), ("plant", "Ix", 0.0), ("plant", "Iz", -0.9),
    ("plant", "T1", 0.0), ("plant", "T2", -0.001), ("plant", "noise_variance_position", -1.0),
    ("plant", "g", float("nan")), ("plant", "x0", float("inf")),
    ("estimator", "m", 0.0), ("estimator", "Iy", 0.0), ("estimator", "T1", 0.0),
    ("estimator", "W_state", 0.0), ("estimator", "W_force", -1.0),
    ("estimator", "V_position", 0.0), ("estimator", "V_attitude", -10.0),
    ("admittance", "Mx", 0.0), ("admittance", "Mz", -2.0), ("admittance", "Dy", -0.1),
    ("admittance", "Kx", -0.9), ("admittance", "threshold", -0.3), ("admittance", "dwell", float("nan")),
    ("admittance", "switch_mode", 7),
    ("controller", "kxp", float("inf")), ("controller", "m", 0.0),
    ("trajectory", "radius", float("nan")), ("trajectory", "mode", 5),
    ("human", "t_end", float("inf")),
    ("first_order_lag", "tau", 0.0), ("first_order_lag", "k", float("nan")),
]


@pytest.mark.parametrize("component, name, value", BAD_PARAMETERS)
def test_bad_parameters_are_refused_with_their_name_and_value(open_fmu, component, name, value):
    c = open_fmu(component, {name: value}, initialize=False)
    with pytest.raises(ComponentError, match="fmi2ExitInitializationMode") as error:
        c.exit_initialization()
    assert error.value.status == 3  # fmi2Error
    assert f"parameter {name} = {value!r}" in str(error.value)


@pytest.mark.parametrize("component, name", [
    ("plant", "Fx"), ("plant", "T"), ("estimator", "meas_psi"), ("admittance", "xd"),
    ("controller", "vz"), ("first_order_lag", "u"),
])
@pytest.mark.parametrize("value", [float("nan"), float("inf")])
def test_non_finite_inputs_are_refused(open_fmu, component, name, value):
    c = open_fmu(component)
    c.step(0.0, 0.01)
    c.set({name: value})
    with pytest.raises(ComponentError, match="fmi2DoStep") as error:
        c.step(0.01, 0.01)
    assert error.value.status == 3  # fmi2Error
    assert f"input {name} = {value!r}" in str(error.value)


@pytest.mark.parametrize("h", [0.0, -0.01])
def test_non_positive_step_is_refused(open_fmu, h):
    with pytest.raises(ComponentError, match=f"step size {h!r}"):
        open_fmu("human").step(0.0, h)


def test_the_calling_sequence_is_enforced_an_error_terminates_and_reset_starts_again(open_fmu):
    """FMI 2.0's state machine: fmi2SetupExperiment belongs before initialisation, an error leaves the instance
    terminated (as FMI 3.0 says in so many words), nothing steps after fmi2Terminate, and fmi2Reset returns the
    instance to its start."""
    c = open_fmu("human", {"amplitude_x": 2.0, "t_end": 1.0})
    dll, instance = c.fmu.dll, c.fmu.component
    assert dll.fmi2SetupExperiment(instance, 0, 0.0, 0.0, 0, 0.0) == fmi2Error
    assert c.messages[-1] == (fmi2Error, "fmi2SetupExperiment is refused: the instance is in stepComplete, and "
                                         "fmi2SetupExperiment is allowed in Instantiated")
    assert dll.fmi2DoStep(instance, 0.0, 0.01, 1) == fmi2Error
    assert c.messages[-1][1].startswith("fmi2DoStep is refused: the instance is Terminated, by fmi2Terminate or an "
                                        "earlier error (fmi2Reset starts it again)")
    assert dll.fmi2Reset(instance) == fmi2OK
    c.setup(0.0, parameters={"amplitude_x": 3.0, "t_end": 1.0})
    c.exit_initialization()
    c.step(0.0, 0.01)
    assert c.get(["Fx"]) == [3.0]
    assert dll.fmi2Terminate(instance) == fmi2OK
    assert dll.fmi2DoStep(instance, 0.01, 0.01, 1) == fmi2Error
    assert "fmi2DoStep is refused: the instance is Terminated" in c.messages[-1][1]
    assert c.get(["Fx"]) == [3.0]  # the getters remain: FMI 2.0's terminated state allows them


def _refused(c: Component, action: str) -> ComponentError:
    calls = {"exit": c.exit_initialization, "step": lambda: c.step(0.0, 0.01), "zero step": lambda: c.step(0.0, 0.0),
             "NaN time": lambda: c.step(float("nan"), 0.01), "jump": lambda: c.step(1e12, 0.01)}
    with pytest.raises(ComponentError) as error:
        calls[action]()
    return error.value


# What each call is refused with, in both builds, whatever the host's loggingOn: (component,
# parameters, initialised, what is set after, the refused call, or None where the set is refused,
# and the message).
REFUSALS = {
    "bad parameter": ("plant", {"noise_variance_attitude": -2.0}, False, {}, "exit",
                      "parameter noise_variance_attitude = -2.0"),
    "negative seed": ("plant", {"seed": -1}, False, {}, "exit", "parameter seed = -1 is refused: it must be >= 0"),
    "NaN input": ("plant", {}, True, {"Fx": float("nan")}, "step", "input Fx = nan"),
    "zero step": ("human", {}, True, {}, "zero step", "step size 0.0"),
    "step before initialisation": ("human", {}, False, {}, "step",
                                   "fmi2DoStep is refused: the instance is in Initialization Mode"),
    "NaN communication point": ("human", {}, True, {}, "NaN time", "communication point nan"),
    "second exitInitializationMode": ("human", {}, True, {}, "exit", "fmi2ExitInitializationMode is refused: the "
                                      "instance is in stepComplete"),
    "tunable parameter set bad after initialisation": ("controller", {}, True, {"kxp": float("nan")}, None,
                                                       "parameter kxp = nan is refused: it must be finite"),
    "tunable threshold set bad after initialisation": ("admittance", {}, True, {"threshold": -1.0}, None,
                                                       "parameter threshold = -1.0 is refused: it must be >= 0"),
    "fixed variance set after initialisation": ("plant", {}, True, {"noise_variance_position": -1.0}, None,
                                                "noise_variance_position is fixed once initialisation has ended"),
    "fixed parameter set after initialisation": ("plant", {}, True, {"m": -5.0}, None,
                                                 "m is fixed once initialisation has ended"),
    "noise sampled too often": ("plant", {"noise_sample_time": 1e-12}, True, {}, "step",
                                "would draw 10000000000 noise samples, more than 1000000 in one step"),
    "push ending before it starts": ("human", {"t_start": 5.0, "t_end": 4.0}, False, {}, "exit",
                                     "parameter t_end = 4.0 is refused: it must be >= t_start = 5.0"),
    "push made to end before it starts": ("human", {"t_start": 1.0, "t_end": 2.0}, True, {"t_end": 0.5}, "step",
                                          "parameter t_end = 0.5 is refused: it must be >= t_start = 1.0"),
    "a jump to t = 1e12": ("plant", {}, True, {}, "jump",
                           "communication point 1000000000000.0 is refused: the FMU is at t = 0.0"),
    "a step of too many noise samples": ("plant", {"noise_sample_time": 1e-9}, True, {}, "step",
                                         "noise samples, more than 1000000 in one step: noise_sample_time = 1e-09"),
}


@pytest.mark.parametrize("logging", [True, False], ids=["logging on", "logging off"])
@pytest.mark.parametrize("case", list(REFUSALS))
def test_refusals_are_fmi2error_with_a_message_whether_logging_is_on_or_off(open_fmu, case, logging):
    component, parameters, initialize, later, action, fragment = REFUSALS[case]
    c = open_fmu(component, parameters, initialize=initialize, logging=logging)
    if action is None:  # the set itself is refused
        with pytest.raises(ComponentError) as refused:
            c.set(later)
        error = refused.value
    else:
        c.set(later)
        error = _refused(c, action)
    assert error.status == 3, error  # fmi2Error: not fmi2Discard, which fmpy retries, nor fmi2Fatal
    assert fragment in str(error)


@pytest.mark.parametrize("case", ["bad parameter", "NaN input"])
def test_fmpy_simulate_fmu_with_logging_off_stops_with_an_error(fmu_paths, case):
    """fmpy's simulate_fmu instantiates with logging off: a refusal must still stop it, not give NaN or hang."""
    script = (
        "import sys, numpy as np, fmpy\n"
        "kwargs = dict(stop_time=0.01, step_size=1e-3)\n"
        "if sys.argv[2] == 'bad parameter':\n"
        "    kwargs['start_values'] = {'m': -2.0}\n"
        "else:\n"
        "    kwargs['input'] = np.array([(0.0, np.nan), (1.0, np.nan)], dtype=[('time', float), ('Fx', float)])\n"
        "try:\n"
        "    fmpy.simulate_fmu(sys.argv[1], **kwargs)\n"
        "except Exception as error:\n"
        "    print('refused:', error)\n")
    process = subprocess.run([sys.executable, "-c", script, str(fmu_paths["plant"]), case], capture_output=True,
                             text=True, timeout=120)
    assert process.returncode == 0, process.stderr[-800:]
    assert "refused:" in process.stdout and "status 3 (error)" in process.stdout, process.stdout
    reason = "parameter m = -2.0 is refused" if case == "bad parameter" else "input Fx = nan"
    assert reason in process.stdout  # fmpy's logger printed the FMU's message, logging off or not


def test_covariances_without_a_riccati_solution_are_refused_not_fatal(open_fmu):
    """V_position = 1e-300 makes scipy's solver fail, and the native one: the FMU refuses the parameters
    with fmi2Error."""
    expected = "parameter W_state, W_force, V_position, V_attitude = (1.0, 1.0, 1e-300, 1.0) is refused"
    parameters = {"W_state": 1.0, "W_force": 1.0, "V_position": 1e-300, "V_attitude": 1.0}
    c = open_fmu("estimator", parameters, initialize=False)
    with pytest.raises(ComponentError) as error:
        c.exit_initialization()
    assert error.value.status == 3 and expected in str(error.value)
