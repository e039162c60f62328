"""FMU instances and their states, in both builds: reset, saved and serialised states, memory safety."""

from __future__ import annotations

import gc
import math

import numpy as np
import pytest
from conftest import QUIET, UNDER_TEST, declared_interface
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Error, fmi2OK

from quadcosim.fmus import FMUS, model, slave_class
from quadcosim.fmus.model_description import state_names
from quadcosim.orchestrator.engine.component import Component, ComponentError
from quadcosim.orchestrator.engine.loading import open_component

STATES = list(model.STATE_NAMES)
PLANT = model.VEHICLE

def test_a_component_declared_in_a_few_lines_follows_its_analytic_solution_in_both_builds(open_fmu):
    """The test-only first_order_lag (``fmus_for_tests/first_order_lag.py``: an interface and three methods; its
    native C beside it): tau y' = k u - y gives y(t) = k u + (y0 - k u) exp(-t / tau) for a constant u, at steps
    of any size, and e = k u - y fed through."""
    tau, k, y0, u = 0.4, 3.0, 0.5, 2.0
    c = open_fmu("first_order_lag", {"tau": tau, "k": k, "y0": y0})
    declared = [v.name for v in declared_interface("first_order_lag").variables]
    names = [v.name for v in c.description.modelVariables]
    # the native build adds its continuous state for Model Exchange after the declared variables
    assert names[:len(declared)] == declared and names[len(declared):] in ([], list(state_names("y")))
    c.set({"u": u})
    t = 0.0
    for h in (0.05, 0.2, 0.001, 0.5, 0.249):
        c.step(t, h)
        t += h
        y, e = c.get(["y", "e"])
        assert y == pytest.approx(k * u + (y0 - k * u) * math.exp(-t / tau), rel=1e-12)
        assert e == pytest.approx(k * u - y, rel=1e-12)


def test_two_instances_stay_independent(open_fmu):
    a = open_fmu("plant", QUIET, name="a")
    b = open_fmu("plant", {**QUIET, "x0": 1.0}, name="b")
    a.set({"T": -1.0})
    b.set({"Fx": 1.0})
    for k in range(100):
        a.step(k * 0.01, 0.01)
        b.step(k * 0.01, 0.01)
    # z = -T t^2 / (2 m) and x = x0 + F t^2 / (2 m) at t = 1 s
    assert a.get(["x"]) == [0.0] and a.get(["z"])[0] == pytest.approx(0.25, rel=1e-9)
    assert b.get(["z"]) == [0.0] and b.get(["x"])[0] == pytest.approx(1.25, rel=1e-9)


@pytest.mark.parametrize("component, parameters, inputs", [
    ("plant", {"seed": 3}, {"T": 0.3, "Fx": 1.0, "q_cmd": 0.1}),
    ("estimator", {}, {"meas_x": 0.4, "T": 0.2}),
    ("admittance", {"switch_mode": model.SWITCH_DWELL, "dwell": 0.05}, {"Fx": 1.0, "xd": 0.3}),
    ("first_order_lag", {"y0": 0.2}, {"u": 1.5}),
])
def test_saved_state_reproduces_a_step_exactly(open_fmu, component, parameters, inputs):
    c = open_fmu(component, parameters)
    outputs = [v.name for v in c.variables.values() if v.causality == "output"]
    c.set(inputs)
    for k in range(10):
        c.step(k * 0.01, 0.01)
    saved = c.get_state()
    first = [c.get(outputs)]
    for k in range(10, 20):
        c.step(k * 0.01, 0.01)
        first.append(c.get(outputs))
    c.set_state(saved)
    second = [c.get(outputs)]
    for k in range(10, 20):
        c.step(k * 0.01, 0.01)
        second.append(c.get(outputs))
    assert first == second
    c.set_state(saved)  # a state can be restored more than once
    assert c.get(outputs) == first[0]


def live_instance(component: str, instance_name: str):
    """The Python instance behind an FMU that fmpy loaded into this process (its binary holds the only reference
    the test does not have)."""
    return next(o for o in gc.get_objects() if type(o).__name__ == slave_class(component).__name__
                and getattr(o, "instance_name", None) == instance_name)


@pytest.mark.parametrize("component", list(FMUS))
def test_the_binarys_fast_path_gives_what_the_python_class_gives(fmu_paths, component):
    """Random interleavings of set, get, step, parameter changes (admissible and refused) and state restore,
    through the FMU's binary (which serves every variable from its buffers once stepping) and on the Python class
    called directly: every value read, of every Real, Integer and Boolean variable, is the same, bit for bit.
    And the binary did serve them: no read reached pythonfmu's get_* after initialisation."""
    rng = np.random.default_rng(11)
    truth = slave_class(component)(instance_name="truth")
    truth.setup_experiment(0.0)
    truth.enter_initialization_mode()
    truth.exit_initialization_mode()
    fmu = open_component(fmu_paths[component], "fast")
    fmu.setup(0.0)
    fmu.exit_initialization()
    forwarded = []
    instance = live_instance(component, "fast")
    for kind in ("real", "integer", "boolean"):
        python_get = getattr(instance, f"get_{kind}")
        setattr(instance, f"get_{kind}", lambda vrs, get=python_get: forwarded.append(vrs) or get(vrs))
    variables = list(fmu.variables.values())
    of_type = {kind: [v.valueReference for v in variables if v.type == kind] for kind in ("Real", "Integer", "Boolean")}
    inputs = [v.valueReference for v in variables if v.causality == "input"]
    ordered = {name for pair in truth.interface.ordered for name in pair}  # tuning those at random breaks their order
    tunable = [v.valueReference for v in variables if v.variability == "tunable" and v.type == "Real"
               and v.name not in ordered]
    fixed = {kind: [v.valueReference for v in variables if v.variability == "fixed" and v.type == kind]
             for kind in of_type}
    pick = lambda pool: [int(vr) for vr in rng.choice(pool, rng.integers(1, len(pool) + 1), replace=False)]
    getters = {"Real": (fmu.fmu.getReal, truth.get_real), "Integer": (fmu.fmu.getInteger, truth.get_integer),
               "Boolean": (fmu.fmu.getBoolean, truth.get_boolean)}
    setters = {"Real": (fmu.fmu.setReal, truth.set_real), "Integer": (fmu.fmu.setInteger, truth.set_integer),
               "Boolean": (fmu.fmu.setBoolean, truth.set_boolean)}
    t, h, saved = 0.0, 0.01, None
    for _ in range(500):
        action = rng.choice(["set", "get", "get", "get", "step", "step", "save", "restore", "tune", "tune with inputs",
                             "refused"])
        if action == "set" and inputs:
            refs = pick(inputs)
            values = list(rng.normal(0.0, 0.5, len(refs)))
            fmu.fmu.setReal(refs, values)
            truth.set_real(refs, values)
        elif action == "get":
            kind = rng.choice([k for k, pool in of_type.items() if pool])
            refs = pick(of_type[kind])
            served, expected = getters[kind][0](refs), getters[kind][1](refs)
            assert served == [type(x)(e) for x, e in zip(served, expected)], (component, kind, refs, t)
        elif action == "step":
            fmu.step(t, h)
            assert truth.do_step(t, h)
            t += h
        elif action == "save":
            saved = (fmu.get_state(), truth._get_fmu_state(), t)
        elif action == "restore" and saved:
            fmu.set_state(saved[0])
            truth._set_fmu_state(saved[1])
            t = saved[2]
        elif action.startswith("tune") and tunable:
            refs = pick(tunable)[:1] + (pick(inputs) if action == "tune with inputs" and inputs else [])
            values = [float(rng.uniform(0.1, 2.0)) for _ in refs]
            fmu.fmu.setReal(refs, values)
            truth.set_real(refs, values)
        elif action == "refused" and any(fixed.values()):  # a fixed parameter set between steps: refused
            kind = rng.choice([k for k, pool in fixed.items() if pool])
            refs = pick(fixed[kind])[:1]
            value = {"Real": 3.5, "Integer": 1, "Boolean": True}[kind]
            before = (fmu.get_state(), truth._get_fmu_state())
            with pytest.raises(FMICallException):
                setters[kind][0](refs, [value])
            setters[kind][1](refs, [value])
            truth.log_queue.clear()
            fmu.set_state(before[0])  # the refusal left the instance terminated: back to before it
            truth._set_fmu_state(before[1])
    assert forwarded == [[]] * len(forwarded), "a read went to Python instead of the buffers"
    fmu.close()


@pytest.mark.parametrize("component", UNDER_TEST)
def test_setting_and_getting_no_variables_is_allowed(fmu_paths, component):
    """FMI 2.0 allows nvr = 0; pythonfmu's library passes it to Python, which must not fail."""
    fmu = open_component(fmu_paths[component], "empty")
    fmu.setup(0.0)
    for stage in ("initialisation", "stepping"):
        fmu.fmu.setReal([], [])
        assert fmu.fmu.getReal([]) == [], stage
        if stage == "initialisation":
            fmu.exit_initialization()
    fmu.step(0.0, 0.01)
    fmu.close()


# -- memory safety and state, in both builds (the third reliability pass) --------------------------------------

def _vr(c: Component, name: str) -> int:
    return c.variable(name).valueReference


def _raw_status(call: object) -> int:
    """The FMI status of a call through fmpy, which raises for fmi2Error and worse."""
    try:
        call()
    except FMICallException as error:
        return error.status
    return fmi2OK


def test_unknown_and_mistyped_value_references_are_refused_and_the_instance_lives_on(open_fmu):
    """pythonfmu alone makes each of these fmi2Fatal, and the third crashes the host.  Here each is fmi2Error,
    which leaves the instance terminated (FMI 2.0's error state); a state taken before brings it back."""
    c = open_fmu("plant", QUIET)
    m, seed = _vr(c, "m"), _vr(c, "seed")
    before = c.get_state()
    for call in (lambda: c.fmu.setReal([10**6], [1.0]), lambda: c.fmu.getReal([10**6]),
                 lambda: c.fmu.setReal([2**32 - 1], [1.0]), lambda: c.fmu.setReal([seed], [1e300]),
                 lambda: c.fmu.setInteger([m], [3]), lambda: c.fmu.getInteger([m]),
                 lambda: c.fmu.getBoolean([seed]), lambda: c.fmu.setString([0], ["x"])):
        c.set_state(before)
        assert _raw_status(call) == fmi2Error
    said = " ".join(t for _, t in c.messages)
    assert "value reference 1000000 is not a Real variable of this FMU" in said
    assert f"value reference {m} is not an Integer variable of this FMU" in said
    assert "the instance is Terminated" not in said  # each was refused for its reference, not for its state
    c.set_state(before)
    c.step(0.0, 1e-3)  # alive
    assert c.get(["m"]) == [2.0] and c.fmu.getInteger([seed]) == [0]


def test_serialising_refuses_a_short_buffer_and_writes_the_state_alone_into_a_long_one(open_fmu):
    import ctypes

    c = open_fmu("plant", QUIET)
    c.step(0.0, 1e-3)
    state = c.get_state()
    whole = bytes(c.fmu.serializeFMUstate(state))
    serialize = c.fmu.dll.fmi2SerializeFMUstate
    short = (ctypes.c_char * 16)()
    assert serialize(c.fmu.component, state, short, 16) == fmi2Error
    room = len(whole) + 4096
    long_buffer = (ctypes.c_char * room)(*([b"\xab"] * room))
    assert serialize(c.fmu.component, state, long_buffer, room) == fmi2OK
    assert long_buffer.raw[:len(whole)] == whole and set(long_buffer.raw[len(whole):]) == {0xAB}


def test_a_state_taken_into_an_existing_one_replaces_it(open_fmu):
    """fmi2GetFMUstate with a state given: the host keeps one state, the current one (pythonfmu makes a new one
    each time; the shim frees the old, which is then refused as freed)."""
    import ctypes

    from fmpy.fmi2 import fmi2FMUstate

    c = open_fmu("plant", QUIET)
    held = fmi2FMUstate()
    get = c.fmu.dll.fmi2GetFMUstate
    assert get(c.fmu.component, ctypes.byref(held)) == fmi2OK
    first = held.value
    c.step(0.0, 1e-3)
    assert get(c.fmu.component, ctypes.byref(held)) == fmi2OK
    after_one_step = c.get(["x", "vx"])
    c.step(1e-3, 1e-3)
    assert c.fmu.dll.fmi2SetFMUstate(c.fmu.component, held) == fmi2OK
    assert c.get(["x", "vx"]) == after_one_step
    if held.value != first:  # a new state: the old one is gone
        assert c.fmu.dll.fmi2SetFMUstate(c.fmu.component, fmi2FMUstate(first)) == fmi2Error


@pytest.mark.parametrize("reinitialise", [True, False])
def test_a_state_restored_after_a_reset_runs_with_its_own_parameters(open_fmu, reinitialise):
    """Saved with m = 2, restored after fmi2Reset into an instance initialised with m = 4 (or not initialised
    again): the saved run's trajectory, bit for bit."""
    push = {"Fx": 2.0, "Fy": -1.0}
    c = open_fmu("plant", {**QUIET, "m": 2.0})
    c.set(push)
    c.step(0.0, 1e-3)
    saved = c.get_state()
    expected = []
    for k in range(1, 101):
        c.step(k * 1e-3, 1e-3)
        expected.append(c.get(["x", "y", "z", "vz"]))
    c.reset()
    if reinitialise:
        c.setup(0.0, parameters={**QUIET, "m": 4.0})
        c.exit_initialization()
    c.set_state(saved)
    assert c.get(["m"]) == [2.0]
    got = []
    for k in range(1, 101):
        c.step(k * 1e-3, 1e-3)
        got.append(c.get(["x", "y", "z", "vz"]))
    assert got == expected


def test_a_deserialised_state_of_another_shape_or_with_a_refused_parameter_is_refused(open_fmu):
    import json

    c = open_fmu("plant", QUIET)
    whole = bytes(c.fmu.serializeFMUstate(c.get_state()))
    if c.description.generationTool.startswith("quadcosim native"):  # binary: its checks are test_native's
        pytest.skip("the native state is not JSON")
    header, _, body = whole.partition(b"\n")
    for change, fragment in [(lambda s: s["xi"].update(shape=[3], data=[0.0] * 3), "xi is not an array of shape"),
                             (lambda s: s.update(m=-5.0), "parameter m = -5.0 is refused: it must be > 0")]:
        state = json.loads(body)
        change(state["$dict"] if "$dict" in state else state)
        data = header + b"\n" + json.dumps(state).encode()
        with pytest.raises(ComponentError, match="fmi2DeSerializeFMUstate") as error:
            c._call("fmi2DeSerializeFMUstate", lambda data=data: c.fmu.deSerializeFMUstate(data))
        assert fragment in str(error.value)


def test_a_subnormal_noise_sample_time_is_refused_at_the_step_not_fatal(open_fmu):
    c = open_fmu("plant", {"noise_sample_time": 5e-324})
    with pytest.raises(ComponentError, match="noise_sample_time = 5e-324") as error:  # too short for any clock
        c.step(0.0, 1e-3)
    assert error.value.status == fmi2Error


@pytest.mark.parametrize("variance", [1e-300, 1e-200, 1e-100])
def test_covariances_that_make_the_gain_not_finite_are_refused(open_fmu, variance):
    """The README's own example: the filter's Riccati equation is refused as scipy refuses it, in both builds."""
    with pytest.raises(ComponentError, match="no finite stabilising solution") as error:
        open_fmu("estimator", {"V_position": variance})
    assert error.value.status == fmi2Error


def test_an_fmu_of_another_guid_is_not_instantiated(fmu_paths, native_builds, tmp_path):
    import fmpy
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave

    for fmu in (fmu_paths["human"], native_builds("human")):
        unzipped = fmpy.extract(str(fmu), str(tmp_path / fmu.parent.name))
        md = read_model_description(unzipped)
        other = FMU2Slave(guid="{00000000-0000-0000-0000-000000000000}", unzipDirectory=unzipped,
                          modelIdentifier=md.coSimulation.modelIdentifier, instanceName="human")
        with pytest.raises(Exception, match="instantiate"):
            other.instantiate()
        other.freeLibrary()
