"""Each FMU of Fig. 2 and of the experiments' sources, in both builds, against independent truths."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from conftest import QUIET

from quadcosim.fmus import model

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
