"""The model module against the report's equations, written out independently here."""

import math

import numpy as np
import pytest

from quadcosim.fmus import model
from quadcosim.fmus.interface import ParameterError, require

PLANT = model.VEHICLE


def plant_derivative_by_equations(xi, u, F, m, Ix, Iy, Iz, T1, T2, g):
    """Eqs. (1)-(6), (7) and (11) of the report, component by component."""
    x, y, z, vx, vy, vz, phi, theta, psi, p, q, r, tp, tt, ts = xi
    T, pc, qc, rc = u
    inertia = np.array([Ix, Iy, Iz])
    omega = np.array([p, q, r])
    tau = np.array([tp, tt, ts])
    acc = np.array([-g * theta, g * phi, -T / m]) + np.asarray(F) / m  # eqs. (1), (7), (11)
    tau_dot = inertia / (T1 * T2) * (np.array([pc, qc, rc]) - omega) - tau / T1  # eq. (6)
    return np.concatenate([[vx, vy, vz], acc, omega, tau / inertia, tau_dot])  # eqs. (2), (3)


def test_plant_matrices_are_eqs_1_to_6():
    rng = np.random.default_rng(1)
    plant = model.plant_matrices(**PLANT)
    for _ in range(5):
        xi, u, F = rng.normal(size=15), rng.normal(size=4), rng.normal(size=3)
        expected = plant_derivative_by_equations(xi, u, F, **PLANT)
        np.testing.assert_allclose(plant.A @ xi + plant.B @ np.concatenate([u, F]), expected, rtol=1e-12)
        np.testing.assert_array_equal(plant.C @ xi, xi[[0, 1, 2, 6, 7, 8]])


def test_augmented_model_is_eqs_19_to_22():
    plant = model.plant_matrices(**PLANT)
    aug = model.augmented_model(**PLANT)
    np.testing.assert_array_equal(aug.A[:15, :15], plant.A)
    np.testing.assert_array_equal(aug.A[15:], 0)  # eq. (17): F' = w
    np.testing.assert_array_equal(aug.A[3:6, 15:], np.eye(3) / PLANT["m"])  # force in newtons
    np.testing.assert_array_equal(aug.B[:15], plant.B[:, :4])
    np.testing.assert_array_equal(aug.B[15:], 0)
    np.testing.assert_array_equal(aug.C[:, 15:], 0)


def test_kalman_gain_equals_control_lqe_and_published_poles():
    control = pytest.importorskip("control")
    aug = model.augmented_model(**PLANT)
    W, V = 1000 * np.eye(18), 10 * np.eye(6)
    L = model.kalman_gain(aug.A, aug.C, W, V)
    L_ref, _, poles_ref = control.lqe(aug.A, np.eye(18), aug.C, W, V)
    np.testing.assert_allclose(L, L_ref, rtol=1e-7, atol=1e-9)
    poles = np.linalg.eigvals(aug.A - L @ aug.C)
    assert np.all(poles.real < 0)
    slow = np.sort(poles.real)[::-1][:5]
    # the published slowest poles (docs/model.md): near -0.37 (double), -0.68, -0.74 and -1.37 1/s.
    np.testing.assert_allclose(slow, [-0.37, -0.37, -0.68, -0.74, -1.37], atol=0.01)


def test_zoh_equals_python_control_sampling():
    control = pytest.importorskip("control")
    plant = model.plant_matrices(**PLANT)
    Phi, Gamma = model.zoh(plant.A, plant.B, 0.01)
    sampled = control.sample_system(control.ss(plant.A, plant.B, plant.C, plant.D), 0.01, method="zoh")
    np.testing.assert_allclose(Phi, sampled.A, atol=1e-10)
    np.testing.assert_allclose(Gamma, sampled.B, atol=1e-10)


def test_admittance_is_eq_16_by_default_and_eq_15_when_tracking_desired_motion():
    M, D, K = np.array([2.0, 1.0, 3.0]), np.array([0.9, 0.5, 0.2]), np.array([0.9, 0.0, 1.5])
    rng = np.random.default_rng(2)
    Xr, vr, Xd, vd, ad, F = (rng.normal(size=3) for _ in range(6))
    u_ad = np.concatenate([Xd, vd, ad, F])
    for track, v_dot in [
        # eq. (16) with +M^-1 F (docs/model.md): X_d's derivatives do not enter
        (False, (-K * Xr - D * vr + K * Xd + F) / M),
        # eq. (15): M (a_r - a_d) + D (v_r - v_d) + K (X_r - X_d) = F
        (True, ad + (D * (vd - vr) + K * (Xd - Xr) + F) / M),
    ]:
        system = model.admittance_system(M, D, K, track)
        derivative = system.A @ np.concatenate([Xr, vr]) + system.B @ u_ad
        np.testing.assert_allclose(derivative, np.concatenate([vr, v_dot]), rtol=1e-12)
        # the output a_r is that acceleration, fed through
        outputs = system.C @ np.concatenate([Xr, vr]) + system.D @ u_ad
        np.testing.assert_allclose(outputs, np.concatenate([Xr, vr, v_dot]), rtol=1e-12)


def test_parameter_rules():
    require("m", 1.0, "> 0")
    with pytest.raises(ParameterError, match=r"m = 0\.0"):
        require("m", 0.0, "> 0")
    with pytest.raises(ParameterError, match="D = -0.1"):
        require("D", -0.1, ">= 0")
    with pytest.raises(ParameterError, match="finite"):
        require("k", float("nan"), "finite")


def test_noise_samples_at_once_equal_samples_one_by_one():
    times = 1e-3 * np.arange(3001)
    one_by_one = model.MeasurementNoise(0.001, 0.003, 0.002, 9, 0.0)
    expected = np.array([one_by_one.at(t) for t in times])
    np.testing.assert_array_equal(model.MeasurementNoise(0.001, 0.003, 0.002, 9, 0.0).samples(times), expected)
    assert np.all(model.MeasurementNoise(0.0, 0.0, 0.001, 9, 0.0).samples(times) == 0)


def test_noise_sample_k_is_the_generators_kth_draw():
    """Sample k is the k-th row numpy's generator draws for the seed, times each channel's standard deviation
    (the position variance's root on x, y, z, the attitude's on phi, theta, psi), however many samples a step
    skips (the blocks of `NOISE_BLOCK` are invisible)."""
    position, attitude, seed = 0.004, 0.0009, 5
    std = [math.sqrt(position)] * 3 + [math.sqrt(attitude)] * 3
    rows = std * np.random.default_rng(seed).standard_normal((500, 6))
    noise = model.MeasurementNoise(position, attitude, 0.01, seed, 0.0)
    for k in (0, 1, 2, 31, 32, 33, 95, 96, 97, 98, 140, 141, 499):  # steps of 1 and 2, over block edges, and longer
        np.testing.assert_array_equal(noise.at(k * 0.01), rows[k])


def test_sources_give_the_same_values_for_one_time_or_many():
    times = np.linspace(0, 30, 301)
    for mode in (model.TRAJECTORY_POINT, model.TRAJECTORY_CIRCLE):
        args = (mode, np.array([1.0, -2, 3]), np.array([0.5, 0, 1]), 1.5, 0.7, 2.0)
        many = model.desired_trajectory(times, *args)
        np.testing.assert_array_equal(many, np.column_stack([model.desired_trajectory(t, *args) for t in times]))
    many = model.push(times, [3.0, -1.0, 0.0], 1.0, 6.0)
    np.testing.assert_array_equal(many, np.column_stack([model.push(t, [3.0, -1.0, 0.0], 1.0, 6.0) for t in times]))


def test_fig5_marks_each_pole_with_its_multiplicity():
    """The figure's grouping of coincident poles against python-control's poles of the same filter."""
    import control

    from quadcosim.orchestrator import figures
    from quadcosim.orchestrator.reference import default_parameters

    p = default_parameters("estimator")
    aug = model.augmented_model(*(p[n] for n in model.VEHICLE_PARAMETERS))
    W = np.diag([p["W_state"]] * 15 + [p["W_force"]] * 3)
    V = np.diag([p["V_position"]] * 3 + [p["V_attitude"]] * 3)
    _, _, poles = control.lqe(aug.A, np.eye(18), aug.C, W, V)
    distinct, counts = figures._multiplicities(figures.estimator_poles(p))
    assert sum(counts) == 18 and max(counts) > 1  # some coincide, and none is lost
    for pole, count in zip(distinct, counts):
        assert np.sum(np.abs(poles - pole) <= 1e-6 * max(1.0, abs(pole))) == count


def test_the_step_matrix_cache_keeps_a_bounded_number_of_steps_each_still_exact():
    """A host that varies its step at every call (20,000 distinct steps grew the cache by 80 MiB): the cache keeps
    `ZOH_CACHE_SIZE` of them, and every step's matrices are still exp([[A, B], [0, 0]] h)."""
    from scipy.linalg import expm

    system = model.plant_matrices(*(model.VEHICLE[n] for n in model.VEHICLE_PARAMETERS))
    cache = model.ZohCache(system.A, system.B)
    n, m = system.B.shape
    for k in range(3 * model.ZOH_CACHE_SIZE):
        h = 1e-3 * (1 + k / 7)
        block = np.zeros((n + m, n + m))
        block[:n, :n], block[:n, n:] = system.A, system.B
        np.testing.assert_allclose(cache(h), expm(block * h)[:n], rtol=0, atol=1e-12)
        assert len(cache._by_step) <= model.ZOH_CACHE_SIZE
