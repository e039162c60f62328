"""The six FMUs, driven through fmpy, against independent truths."""

from __future__ import annotations

import gc
import hashlib
import math
import pickle
import shutil
import subprocess
import sys
from pathlib import Path

import control
import numpy as np
import pytest
from conftest import QUIET, UNDER_TEST, declared_interface
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Error, fmi2OK
from fmpy.validation import validate_fmu

from quadcosim.fmus import FMUS, model, shim, slave_class
from quadcosim.fmus.build import build_fmu, build_fmus
from quadcosim.fmus.model_description import state_names
from quadcosim.orchestrator.engine.component import Component, ComponentError
from quadcosim.orchestrator.engine.loading import open_component

STATES = list(model.STATE_NAMES)
PLANT = model.VEHICLE


def run(component, inputs_at, h, n, outputs):
    """Step ``n`` times, setting inputs_at(t) before each step; outputs at t_0 … t_n."""
    rows = [component.get(outputs)]
    for k in range(n):
        t = k * h
        values = inputs_at(t)
        if values:
            component.set(values)
        component.step(t, h)
        rows.append(component.get(outputs))
    return np.array(rows)


# -- plant ---------------------------------------------------------------------

def continuous_plant_response(segments, h, x0=None):
    """python-control's response of eq. (18), inputs constant on each (duration, input) segment."""
    s = model.plant_matrices(**PLANT)
    sys = control.ss(s.A, s.B, np.eye(15), np.zeros((15, 7)))
    x = np.zeros(15) if x0 is None else x0
    out = [x]
    for duration, u in segments:
        n = int(round(duration / h))
        T = np.linspace(0, n * h, n + 1)
        response = control.forced_response(sys, T, np.tile(np.asarray(u, float)[:, None], n + 1), X0=x)
        out.extend(response.states.T[1:])
        x = response.states[:, -1]
    return np.array(out)


@pytest.mark.parametrize("u", [
    [1.0, 0, 0, 0, 0, 0, 0],          # thrust step
    [0, 0.2, 0, 0, 0, 0, 0],          # roll-rate step
    [0, 0, -0.1, 0.3, 0, 0, 0],       # pitch- and yaw-rate steps
])
def test_plant_step_responses_match_python_control(open_fmu, u):
    plant = open_fmu("plant", QUIET)
    names = list(model.INPUT_NAMES + model.FORCE_NAMES)
    h, n = 0.01, 200
    got = run(plant, lambda t: dict(zip(names, u)), h, n, STATES)
    expected = continuous_plant_response([(n * h, u)], h)
    np.testing.assert_allclose(got, expected, atol=1e-6, rtol=1e-6)


def test_plant_force_pulse_matches_python_control(open_fmu):
    plant = open_fmu("plant", QUIET)
    h = 0.005
    pulse = lambda t: {"Fx": 3.0, "Fy": 1.0, "Fz": 0.0} if 0.5 - 1e-9 <= t < 1.5 - 1e-9 else \
        {"Fx": 0.0, "Fy": 0.0, "Fz": 0.0}
    got = run(plant, pulse, h, 600, STATES)
    zero, push = [0] * 7, [0, 0, 0, 0, 3.0, 1.0, 0]
    expected = continuous_plant_response([(0.5, zero), (1.0, push), (1.5, zero)], h)
    np.testing.assert_allclose(got, expected, atol=1e-6, rtol=1e-6)


def test_plant_initial_state_parameters(open_fmu):
    plant = open_fmu("plant", {**QUIET, "x0": 1.5, "theta0": 0.01})
    assert plant.get(["x", "theta", "meas_x"]) == [1.5, 0.01, 1.5]


def test_plant_noise_is_reproducible_and_has_its_variance(open_fmu):
    meas = list(model.MEASUREMENT_NAMES)
    runs = [run(open_fmu("plant", {"seed": seed}, name=f"p{i}"), lambda t: None, 0.001, 2000, meas)
            for i, seed in enumerate([7, 7, 8])]
    np.testing.assert_array_equal(runs[0], runs[1])
    assert not np.allclose(runs[0], runs[2])
    # the state stays at rest, so the measurements are the noise itself
    assert abs(runs[0].var() / 0.001 - 1) < 0.05


def test_plant_noise_is_held_over_its_sample_period(open_fmu):
    plant = open_fmu("plant", {"noise_sample_time": 0.01})
    values = run(plant, lambda t: None, 0.001, 30, ["meas_x"])[:, 0]
    assert len(set(values[:10])) == 1 and values[10] != values[9]


# -- estimator -------------------------------------------------------------------

def identified_gain(estimator):
    """L from the response to a unit measurement over a tiny step: x+ = h L y + O(h^2)."""
    h = 1e-9
    outputs = STATES + list(model.FORCE_NAMES)
    start = estimator.get_state()
    columns = []
    for name in model.MEASUREMENT_NAMES:
        estimator.set_state(start)
        estimator.set({n: 0.0 for n in model.MEASUREMENT_NAMES} | {name: 1.0})
        estimator.step(0.0, h)
        columns.append(np.array(estimator.get(outputs)) / h)
    estimator.set_state(start)
    return np.array(columns).T


def test_estimator_gain_and_poles_match_control_lqe(open_fmu):
    estimator = open_fmu("estimator", {"W_force": 500.0, "V_attitude": 5.0})
    aug = model.augmented_model(**PLANT)
    W = np.diag([1000.0] * 15 + [500.0] * 3)
    V = np.diag([10.0] * 3 + [5.0] * 3)
    L_lqe, _, poles_lqe = control.lqe(aug.A, np.eye(18), aug.C, W, V)
    L = identified_gain(estimator)
    np.testing.assert_allclose(L, L_lqe, rtol=1e-4, atol=1e-4)
    poles = np.linalg.eigvals(aug.A - L @ aug.C)
    assert np.all(poles.real < 0)
    np.testing.assert_allclose(np.sort_complex(poles), np.sort_complex(poles_lqe), rtol=1e-3, atol=1e-3)


def test_estimator_force_estimate_converges_to_a_constant_force(open_fmu):
    force = {"Fx": 3.0, "Fy": -1.0, "Fz": 0.5}
    plant = open_fmu("plant", QUIET)
    estimator = open_fmu("estimator")
    # The held measurement of a ramping position biases the estimate by O(h).
    h = 0.001
    plant.set(force)
    for k in range(25000):
        estimator.set(dict(zip(model.MEASUREMENT_NAMES, plant.get(model.MEASUREMENT_NAMES))))
        plant.step(k * h, h)
        estimator.step(k * h, h)
    np.testing.assert_allclose(estimator.get(model.FORCE_NAMES), list(force.values()), atol=1e-3)


# -- admittance --------------------------------------------------------------------

def mass_spring_damper_step(t, M, D, K, F):
    """Analytic response of M e'' + D e' + K e = F from rest."""
    if K == 0:
        return F / D * (t - M / D * (1 - np.exp(-D * t / M)))
    wn, zeta = math.sqrt(K / M), D / (2 * math.sqrt(K * M))
    wd = wn * math.sqrt(1 - zeta**2)
    return F / K * (1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta * wn / wd * np.sin(wd * t)))


@pytest.mark.parametrize("track", [False, True])
@pytest.mark.parametrize("K", [0.0, 0.9])
def test_admittance_force_step_is_a_mass_spring_damper(open_fmu, K, track):
    # the reference starts at rest on X_d: at (xr0, yr0, zr0) by default, on X_d itself when tracking it
    start = {"xr0": 1.0, "yr0": -2.0, "zr0": 0.5} if not track else {}
    ad = open_fmu("admittance", {"Kx": K, "Ky": K, "Kz": K, "track_desired_motion": track, **start},
                  inputs={"xd": 1.0, "yd": -2.0, "zd": 0.5})
    F = {"Fx": 3.0, "Fy": 1.0, "Fz": 0.5}
    h, n = 0.01, 1000
    got = run(ad, lambda t: F, h, n, ["xr", "yr", "zr"])
    t = h * np.arange(n + 1)
    for axis, (desired, force) in enumerate(zip([1.0, -2.0, 0.5], F.values())):
        expected = desired + mass_spring_damper_step(t, 2.0, 0.9, K, force)
        np.testing.assert_allclose(got[:, axis], expected, atol=1e-9)


def test_admittance_acceleration_is_fed_through(open_fmu):
    ad = open_fmu("admittance", {"Kx": 0.9})
    ad.set({"xd": 1.0, "vxd": 0.5, "axd": 0.2, "Fx": 2.0})
    # eq. (16): a_r = (F - D v_r + K (x_d - x_r)) / M with x_r = v_r = 0; X_d's derivatives do not enter
    assert ad.get(["axr"])[0] == pytest.approx((0.9 * 1.0 + 2.0) / 2.0, rel=1e-12)
    tracking = open_fmu("admittance", {"Kx": 0.9, "track_desired_motion": True}, name="tracking")
    tracking.set({"xd": 1.0, "vxd": 0.5, "axd": 0.2, "Fx": 2.0})
    # eq. (15): a_r = a_d + (D (v_d - v_r) + K (x_d - x_r) + F) / M; x_r = v_r = 0, the X_d at initialisation
    assert tracking.get(["axr"])[0] == pytest.approx(0.2 + (0.9 * 0.5 + 0.9 * 1.0 + 2.0) / 2.0, rel=1e-12)


def test_admittance_tracking_desired_motion_follows_it_without_force(open_fmu):
    desired = lambda t: {"xd": math.cos(t), "yd": math.sin(t), "vxd": -math.sin(t),
                         "vyd": math.cos(t), "axd": -math.cos(t), "ayd": -math.sin(t)}
    ad = open_fmu("admittance", {"track_desired_motion": True}, inputs=desired(0.0))
    h, n = 0.001, 2000
    got = run(ad, desired, h, n, ["xr", "yr"])
    t = h * np.arange(n + 1)
    # Exact for the held desired trajectory, so the error is that of a zero-order hold, O(h).
    assert np.max(np.abs(got[:, 0] - np.cos(t))) < 2e-3
    assert np.max(np.abs(got[:, 1] - np.sin(t))) < 2e-3


@pytest.mark.parametrize("mode, expected", [
    (model.SWITCH_POSITIVE, [0.0, 0.5, 0.0]),
    (model.SWITCH_ABSOLUTE, [-1.0, 0.5, 0.0]),
])
def test_admittance_per_axis_switches(open_fmu, mode, expected):
    ad = open_fmu("admittance", {"switch_mode": mode})
    ad.set({"Fx": -1.0, "Fy": 0.5, "Fz": 0.2})
    assert ad.get(["Fx_applied", "Fy_applied", "Fz_applied"]) == expected
    assert ad.get(["axr", "ayr", "azr"]) == pytest.approx(np.array(expected) / 2.0)


def test_admittance_dwell_switch_is_the_ecc_2013_rule(open_fmu):
    h = 0.01
    ad = open_fmu("admittance", {"switch_mode": model.SWITCH_DWELL, "dwell": 0.3, "threshold": 0.3})
    push = lambda t: {"Fx": 0.25, "Fy": 0.25} if t < 1.0 - 1e-9 else {"Fx": 0.0, "Fy": 0.0}
    applied = run(ad, push, h, 200, ["Fx_applied"])[:, 0]
    t = h * np.arange(201)
    on = applied != 0
    # |F| = 0.354 > 0.3 from t = 0: on once more than 0.3 s have passed
    assert not on[t < 0.3 - 1e-9].any() and on[(t > 0.31 + 1e-9) & (t < 1.0)].all()
    # below the threshold from t = 1 s: off once more than 0.3 s have passed
    assert not on[t > 1.31 + 1e-9].any()
    # short pulses never switch it on
    ad2 = open_fmu("admittance", {"switch_mode": model.SWITCH_DWELL}, name="a2")
    blip = lambda t: {"Fx": 1.0} if (t % 0.5) < 0.2 else {"Fx": 0.0}
    assert not run(ad2, blip, h, 200, ["Fx_applied"]).any()


def test_admittance_bypass_passes_the_desired_trajectory(open_fmu):
    ad = open_fmu("admittance", {"bypass": True})
    values = dict(zip(model.DESIRED_NAMES, np.arange(1.0, 10.0))) | {"Fx": 5.0}
    ad.set(values)
    ad.step(0.0, 0.01)
    assert ad.get(model.REFERENCE_NAMES) == list(np.arange(1.0, 10.0))
    assert ad.get(["Fx_applied"]) == [0.0]


# -- controller ---------------------------------------------------------------------

def controller_by_equations(s, r, k, m, g, ff, rate):
    """Eqs. (9), (10), (13), (14) and the roll channel of docs/model.md, written out.

    Without the reference's rate (eq. 24 with y_ad = X_r), the velocity errors are 0 − ẋ: the
    reference's rate, and its derivative in θ̇_r and φ̇_r, are zero.
    """
    x, y, z, vx, vy, vz, phi, theta, psi = s[:9]
    xr, yr, zr, vxr, vyr, vzr, axr, ayr, azr, psir = r
    if not rate:
        vxr = vyr = vzr = 0.0
    f = 1.0 if ff else 0.0
    T = -m * (k["kzp"] * (zr - z) + k["kzd"] * (vzr - vz) + f * azr)
    r_cmd = k["kpsi"] * (psir - psi)
    theta_r = -(k["kxp"] * (xr - x) + k["kxd"] * (vxr - vx) + f * axr) / g
    # d/dt of vxr - vx along the model: axr + gθ with the rate fed, gθ without
    theta_r_dot = -(k["kxp"] * (vxr - vx) + k["kxd"] * ((axr if rate else 0.0) - (-g * theta))) / g
    q_cmd = k["ktheta"] * (theta_r - theta) + f * theta_r_dot
    phi_r = (k["kyp"] * (yr - y) + k["kyd"] * (vyr - vy) + f * ayr) / g
    phi_r_dot = (k["kyp"] * (vyr - vy) + k["kyd"] * ((ayr if rate else 0.0) - g * phi)) / g
    p_cmd = k["kphi"] * (phi_r - phi) + f * phi_r_dot
    return [T, p_cmd, q_cmd, r_cmd]


@pytest.mark.parametrize("feedforward", [False, True])
@pytest.mark.parametrize("rate", [False, True])
def test_controller_outputs_are_the_report_equations(open_fmu, feedforward, rate):
    rng = np.random.default_rng(3)
    gains = dict(zip(["kxp", "kyp", "kzp", "kxd", "kyd", "kzd", "kphi", "ktheta", "kpsi"],
                     rng.uniform(0.5, 30, size=9)))
    ctrl = open_fmu("controller", gains | {"m": 1.7, "g": 9.7, "acc_feedforward": feedforward,
                                           "reference_rate": rate})
    for _ in range(5):
        s, r = rng.normal(size=15), rng.normal(size=10)
        ctrl.set(dict(zip(model.STATE_NAMES + model.CONTROLLER_REFERENCE_NAMES, np.concatenate([s, r]))))
        expected = controller_by_equations(s, r, gains, 1.7, 9.7, feedforward, rate)
        np.testing.assert_allclose(ctrl.get(model.INPUT_NAMES), expected, rtol=1e-12, atol=1e-12)


def test_controller_is_fed_the_reference_position_alone_by_default(open_fmu):
    """Eq. (24) with y_ad = X_r: by default no output moves with the reference's rate."""
    ctrl = open_fmu("controller")
    before = ctrl.get(model.INPUT_NAMES)
    ctrl.set({"vxr": 1.0, "vyr": -2.0, "vzr": 0.5})
    assert ctrl.get(model.INPUT_NAMES) == before


def test_controller_gains_are_tunable_between_steps(open_fmu):
    ctrl = open_fmu("controller")
    ctrl.set({"z": 1.0})
    before = ctrl.get(["T"])[0]
    ctrl.step(0.0, 0.01)
    ctrl.set({"kzp": 40.0})
    assert ctrl.get(["T"])[0] == pytest.approx(2 * before)


# -- sources -------------------------------------------------------------------------

def test_trajectory_point_and_spiral(open_fmu):
    point = open_fmu("trajectory", {"px": -3.0, "py": 3.0, "pz": 10.0, "yaw": 0.2})
    assert point.get(list(model.DESIRED_NAMES) + ["psid"]) == [-3, 3, 10, 0, 0, 0, 0, 0, 0, 0.2]
    spiral = open_fmu("trajectory", {"mode": 1, "climb": 2.0, "radius": 1.5, "omega": 0.5, "cx": 1.0},
                      name="s")
    got = run(spiral, lambda t: None, 0.1, 100, model.DESIRED_NAMES)
    t = 0.1 * np.arange(101)
    R, w = 1.5, 0.5
    expected = np.column_stack([1 + R * np.cos(w * t), R * np.sin(w * t), 2 * t,
                                -R * w * np.sin(w * t), R * w * np.cos(w * t), 2 + 0 * t,
                                -R * w**2 * np.cos(w * t), -R * w**2 * np.sin(w * t), 0 * t])
    np.testing.assert_allclose(got, expected, atol=1e-12)


def test_human_push_edges(open_fmu):
    human = open_fmu("human", {"amplitude_x": 3.0, "amplitude_y": 1.0, "t_start": 1.0, "t_end": 6.0})
    h = 0.001
    got = run(human, lambda t: None, h, 7000, model.FORCE_NAMES)
    t = h * np.arange(7001)
    on = (t >= 1.0 - 1e-9) & (t < 6.0 - 1e-9)
    np.testing.assert_array_equal(got[:, 0], np.where(on, 3.0, 0.0))
    np.testing.assert_array_equal(got[:, 1], np.where(on, 1.0, 0.0))
    assert got[1000, 0] == 3.0 and got[999, 0] == 0.0 and got[6000, 0] == 0.0 and got[5999, 0] == 3.0
    assert open_fmu("human", name="h2").get(model.FORCE_NAMES) == [0.0, 0.0, 0.0]  # the default: no push


# -- instances and state -----------------------------------------------------------------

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
            with pytest.raises(FMICallException):
                setters[kind][0](refs, [value])
            setters[kind][1](refs, [value])
            truth.log_queue.clear()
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


# -- refusals ------------------------------------------------------------------------------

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


def test_the_calling_sequence_is_enforced_and_reset_starts_again(open_fmu):
    """FMI 2.0's state machine: fmi2SetupExperiment belongs before initialisation, nothing steps after
    fmi2Terminate, and fmi2Reset returns the instance to its start."""
    c = open_fmu("human", {"amplitude_x": 2.0, "t_end": 1.0})
    dll, instance = c.fmu.dll, c.fmu.component
    assert dll.fmi2SetupExperiment(instance, 0, 0.0, 0.0, 0, 0.0) == fmi2Error
    assert c.messages[-1] == (fmi2Error, "fmi2SetupExperiment is refused: initialisation has already ended")
    c.step(0.0, 0.01)
    assert dll.fmi2Terminate(instance) == fmi2OK
    assert dll.fmi2DoStep(instance, 0.01, 0.01, 1) == fmi2Error
    assert "fmi2DoStep is refused: the FMU was terminated" in c.messages[-1][1]
    assert dll.fmi2Reset(instance) == fmi2OK
    c.setup(0.0, parameters={"amplitude_x": 3.0, "t_end": 1.0})
    c.exit_initialization()
    c.step(0.0, 0.01)
    assert c.get(["Fx"]) == [3.0]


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
    "step before initialisation": ("human", {}, False, {}, "step", "initiali"),
    "NaN communication point": ("human", {}, True, {}, "NaN time", "communication point nan"),
    "second exitInitializationMode": ("human", {}, True, {}, "exit", "initialisation has already ended"),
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
    "a jump to t = 1e12": ("plant", {}, True, {}, "jump", "would draw 1000000000000010 noise samples"),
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


# -- model descriptions --------------------------------------------------------------------

@pytest.mark.parametrize("component", UNDER_TEST)
def test_fmpy_validate_finds_no_problem(fmu_paths, component):
    assert validate_fmu(str(fmu_paths[component])) == []


@pytest.mark.parametrize("component", UNDER_TEST)
def test_model_description_is_complete(open_fmu, component):
    c = open_fmu(component, initialize=False)
    md = c.description
    allowed = {"m", "m/s", "m/s2", "m2", "rad", "rad/s", "rad/s2", "rad2", "N", "N/s", "N.m", "N.m/s", "kg",
               "kg.m2", "s", "1", "N.s/m", "N/m", "1/s", "1/s2"}
    for v in md.modelVariables:
        assert v.description, v.name
        if v.type == "Real":
            assert v.unit in allowed, v.name
    assert md.defaultExperiment is not None and float(md.defaultExperiment.stepSize) == 1e-3
    assert md.coSimulation.canGetAndSetFMUstate
    outputs = {v.name for v in md.modelVariables if v.causality == "output"}
    assert {u.variable.name for u in md.outputs} == outputs
    # a native FMU's continuous states and their derivatives (Model Exchange) are initial unknowns too
    derivatives = {u.variable.name for u in md.derivatives}
    states = {u.variable.derivative.name for u in md.derivatives}
    assert {u.variable.name for u in md.initialUnknowns} == outputs | states | derivatives
    assert all(u.dependencies is not None for u in md.outputs + md.initialUnknowns
               if u.variable.name not in derivatives)  # a derivative depends on every known


def test_declared_feed_through_matches_behaviour(open_fmu):
    """An output changes with an input, before any step, exactly when it declares the dependency."""
    for component in ("admittance", "controller", "plant", "estimator", "first_order_lag"):
        c = open_fmu(component, name=f"{component}_ft")
        md = c.description
        inputs = [v for v in md.modelVariables if v.causality == "input"]
        for unknown in md.outputs:
            declared = {d.name for d in unknown.dependencies}
            before = c.get([unknown.variable.name])[0]
            for v in inputs:
                start = float(v.start)
                c.set({v.name: start + 1.0})
                changed = c.get([unknown.variable.name])[0] != before
                c.set({v.name: start})
                if changed:
                    assert v.name in declared, (component, unknown.variable.name, v.name)
        if component in ("plant", "estimator"):
            assert all(not u.dependencies for u in md.outputs)


def test_serialized_state_restores_a_step(open_fmu):
    plant = open_fmu("plant", {"seed": 5})
    plant.set({"Fx": 1.0})
    plant.step(0.0, 0.01)
    blob = plant.fmu.serializeFMUstate(plant.get_state())
    plant.step(0.01, 0.01)
    after = plant.get(["x", "meas_x"])
    plant.set_state(plant.fmu.deSerializeFMUstate(blob))
    plant.step(0.01, 0.01)
    assert plant.get(["x", "meas_x"]) == after


class _CreatesAFile:
    """Unpickling this runs Path.touch: a state loader that unpickles would create the file."""

    def __init__(self, path):
        self.path = path

    def __reduce__(self):
        return (type(self.path).touch, (self.path,))


def _deserialize_refused(c: Component, data: bytes) -> ComponentError:
    with pytest.raises(FMICallException) as error:
        c.fmu.deSerializeFMUstate(data)
    assert error.value.status == 3  # fmi2Error, not fmi2Fatal
    return error.value


def test_serialized_state_is_plain_data_that_cannot_run_code(open_fmu, tmp_path):
    plant = open_fmu("plant")
    target = tmp_path / "created-by-unpickling"
    _deserialize_refused(plant, pickle.dumps(_CreatesAFile(target)))
    assert not target.exists()
    plant.step(0.0, 0.01)  # the instance is still usable


@pytest.mark.parametrize("damage", ["other FMU", "truncated", "corrupt", "empty"])
def test_serialized_state_of_another_fmu_or_damaged_is_refused(open_fmu, damage):
    plant, human = open_fmu("plant"), open_fmu("human")
    mine = plant.fmu.serializeFMUstate(plant.get_state())
    data = {"other FMU": human.fmu.serializeFMUstate(human.get_state()), "truncated": mine[:len(mine) // 2],
            "corrupt": mine[:-40] + b"\xff" * 40, "empty": b""}[damage]
    messages = [m for _, m in plant.messages]
    _deserialize_refused(plant, data)
    assert len(plant.messages) > len(messages)  # with a message saying why
    plant.set_state(plant.fmu.deSerializeFMUstate(mine))  # its own is still taken


def test_in_memory_state_of_another_fmu_is_refused(open_fmu):
    plant, human = open_fmu("plant"), open_fmu("human")
    with pytest.raises(ComponentError, match="fmi2SetFMUstate") as error:
        plant.set_state(human.get_state())
    assert error.value.status == 3 and "state" in str(error.value)
    plant.set_state(plant.get_state())


def test_two_builds_of_one_fmu_in_one_process_each_run_their_own_code(fmu_paths, tmp_path):
    """pythonfmu imports an FMU's slave module by its name, and a process keeps the first module of a name: a
    build whose source differs (here by a parameter) must not run another build's class."""
    source = (Path(model.__file__).parent / "plant.py").read_text()
    changed = source + ("\nfrom .interface import real  # noqa: E402\n\n"
                        "Plant.interface = Plant.interface.extended('Plant', 'changed', [real('marker', 4.0, '1', "
                        "'A parameter of this build alone')])\n")
    (tmp_path / "plant.py").write_text(changed)
    other = build_fmu(tmp_path / "plant.py", tmp_path / "built" / "plant.fmu")
    with open_component(fmu_paths["plant"], "first") as first, open_component(other, "second") as second:
        for component in (first, second):
            component.setup(0.0)
            component.exit_initialization()
        assert "marker" not in first.variables and second.get(["marker"]) == [4.0]


def test_the_committed_shim_is_compiled_from_the_current_sources():
    """The committed binary carries the digest of the sources it was compiled from (``python -m
    quadcosim.fmus.shim`` recompiles it): an edit of the shim's C or of the protocol it shares with slave.py
    that was not recompiled fails here."""
    digest = hashlib.sha1(b"".join(path.read_bytes() for path in shim.SOURCES)).hexdigest()
    assert f"quadcosim shim source {digest}".encode() in shim.BINARY.read_bytes()


def test_a_shim_compiled_from_the_source_returns_fmi2error_for_refusals(tmp_path):
    """Recompile the shim and rebuild the FMUs with it: refusals still return fmi2Error."""
    if shutil.which("cc") is None:
        pytest.skip("no C compiler")
    fresh = shim.compile_shim(tmp_path / "status_shim.so")
    paths = build_fmus(tmp_path / "fmus", shim_binary=fresh)
    with open_component(paths["plant"], "plant") as plant:
        plant.setup(0.0, parameters={"m": -1.0})
        with pytest.raises(ComponentError) as error:
            plant.exit_initialization()
        assert error.value.status == 3 and "parameter m = -1.0" in str(error.value)


def test_a_python_host_exits_cleanly_after_using_the_fmus(fmu_paths, tmp_path):
    """pythonfmu's library frees a static twice at process exit; the shim must prevent it."""
    script = tmp_path / "host.py"
    script.write_text(
        "import sys\n"
        "from quadcosim.orchestrator.engine.loading import open_component\n"
        "c = open_component(sys.argv[1], 'plant')\n"
        "c.setup(0.0)\n"
        "c.exit_initialization()\n"
        "c.step(0.0, 0.001)\n"
        "if sys.argv[2] == 'close':\n"
        "    c.close()\n")
    for mode in ("close", "keep") * 4:
        process = subprocess.run([sys.executable, str(script), str(fmu_paths["plant"]), mode],
                                 capture_output=True, text=True, timeout=120)
        assert process.returncode == 0, (mode, process.returncode, process.stderr[-500:])


CYCLES_PROBE = """
import gc, re, sys
from quadcosim.orchestrator.engine.component import Component
from quadcosim.orchestrator.engine.loading import open_component

def cycle():
    with open_component(sys.argv[1], "vehicle") as vehicle:
        vehicle.setup(0.0)
        vehicle.exit_initialization()
        vehicle.step(0.0, 1e-3)

def census():
    gc.collect()
    classes = sum(isinstance(o, type) and o.__name__ == sys.argv[2] for o in gc.get_objects())
    with open("/proc/self/maps") as maps:
        libraries = len(set(re.findall(r"\\S*pythonfmu-export\\.so", maps.read())))
    return {"slave classes": classes, "sys.path entries": len(sys.path), "pythonfmu libraries loaded": libraries}

cycle()
before = census()
for _ in range(20):
    cycle()
print(before, census(), sep="\\n")
"""


@pytest.mark.parametrize("fmu, class_name", [("plant", "Plant"), ("plant_nonlinear", "PlantNonlinear")])
def test_instantiate_and_free_cycles_leave_no_class_path_entry_or_library_behind(fmu_paths, fmu, class_name):
    """Twenty instances, each unpacked, instantiated, stepped and freed, leave the process as one did.

    pythonfmu executes the FMU's entry script on every fmi2Instantiate (a class made anew each time would stay
    for good), puts the resources folder on sys.path each time, and its library, which the shim loads, would
    stay loaded after the shim is unloaded with the instance."""
    process = subprocess.run([sys.executable, "-c", CYCLES_PROBE, str(fmu_paths[fmu]), class_name],
                             capture_output=True, text=True, timeout=300)
    assert process.returncode == 0, process.stderr[-2000:]
    before, after = process.stdout.splitlines()
    assert after == before


def test_fmus_run_their_own_code_beside_another_fmus_package(fmu_paths, tmp_path):
    """The FMUs carry a private copy of the package; a host's unrelated ``fmus`` does not shadow it."""
    script = tmp_path / "host.py"
    script.write_text(
        "import sys, types\n"
        "sys.modules['fmus'] = types.ModuleType('fmus')  # an unrelated package of that name\n"
        "from quadcosim.orchestrator.engine.loading import open_component\n"
        "c = open_component(sys.argv[1], 'plant')\n"
        "c.setup(0.0, parameters={'noise_variance_position': 0.0})\n"
        "c.exit_initialization()\n"
        "c.set({'Fx': 2.0})\n"
        "c.step(0.0, 1.0)\n"
        "print(c.get(['x'])[0])\n"
        "c.close()\n")
    process = subprocess.run([sys.executable, str(script), str(fmu_paths["plant"])], capture_output=True,
                             text=True, timeout=120)
    assert process.returncode == 0, process.stderr[-800:]
    assert float(process.stdout) == pytest.approx(0.5 * (2.0 / 2.0) * 1.0**2, rel=1e-9)  # x = F t^2 / (2 m)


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
    """pythonfmu alone makes each of these fmi2Fatal, and the third crashes the host."""
    c = open_fmu("plant", QUIET)
    m, seed = _vr(c, "m"), _vr(c, "seed")
    for call in (lambda: c.fmu.setReal([10**6], [1.0]), lambda: c.fmu.getReal([10**6]),
                 lambda: c.fmu.setReal([2**32 - 1], [1.0]), lambda: c.fmu.setReal([seed], [1e300]),
                 lambda: c.fmu.setInteger([m], [3]), lambda: c.fmu.getInteger([m]),
                 lambda: c.fmu.getBoolean([seed]), lambda: c.fmu.setString([0], ["x"])):
        assert _raw_status(call) == fmi2Error
    assert "value reference 1000000 is not a Real variable of this FMU" in " ".join(t for _, t in c.messages)
    assert f"value reference {m} is not an Integer variable of this FMU" in " ".join(t for _, t in c.messages)
    c.step(0.0, 1e-3)  # still alive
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
    with pytest.raises(ComponentError, match="noise samples") as error:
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
