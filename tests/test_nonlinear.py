"""The nonlinear vehicle: its linearisation, its integration, and the experiments run with it."""

from __future__ import annotations

import re

import numpy as np
import pytest
from conftest import QUIET_PLANT as QUIET
from conftest import QUIET_SET
from scipy.integrate import solve_ivp

from quadcosim.fmus import model
from quadcosim.orchestrator import builds, catalogue
from quadcosim.orchestrator.experiments import simulate
from quadcosim.orchestrator.reference import default_parameters

EXPERIMENTS = catalogue.names()
VEHICLE = default_parameters("plant_nonlinear")


def derivative(xi, u, variant=model.NONLINEAR_RIGID_BODY, **changes):
    p = {**VEHICLE, **changes}
    names = model.VEHICLE_PARAMETERS + model.NONLINEAR_PARAMETERS
    return np.array(model.nonlinear_derivative(list(xi), list(u), *(p[n] for n in names), variant))


def test_jacobian_at_hover_is_the_linear_plant():
    """Central differences of f at ξ = 0, u = 0 against (A, B) of eqs. (1)-(6)."""
    linear = model.plant_matrices(*(VEHICLE[n] for n in model.VEHICLE_PARAMETERS))
    assert np.all(derivative(np.zeros(15), np.zeros(7)) == 0)  # hover is an equilibrium
    eps = 1e-6
    A = np.column_stack([(derivative(eps * e, np.zeros(7)) - derivative(-eps * e, np.zeros(7))) / (2 * eps)
                         for e in np.eye(15)])
    B = np.column_stack([(derivative(np.zeros(15), eps * e) - derivative(np.zeros(15), -eps * e)) / (2 * eps)
                         for e in np.eye(7)])
    np.testing.assert_allclose(A, linear.A, rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(B, linear.B, rtol=1e-8, atol=1e-8)


def test_rigid_body_keeps_energy_and_momentum_without_torque():
    """Torque-free, the body's kinetic energy ½ωᵀIω and |Iω| are constant (Euler's equations)."""
    inertia = np.array([VEHICLE["Ix"], VEHICLE["Iy"], VEHICLE["Iz"]])
    # no torque lag: T2 so large that the commands do not reach τ, and τ = 0 stays
    xi = np.zeros(15)
    xi[9:12] = [0.3, -0.2, 0.5]
    f = lambda t, s: derivative(s, np.zeros(7), T1=1e12, T2=1e12)
    sol = solve_ivp(f, (0, 5), xi, rtol=1e-11, atol=1e-12)
    w = sol.y[9:12]
    energy, momentum = 0.5 * (inertia[:, None] * w**2).sum(axis=0), np.linalg.norm(inertia[:, None] * w, axis=0)
    np.testing.assert_allclose(energy, energy[0], rtol=1e-8)
    np.testing.assert_allclose(momentum, momentum[0], rtol=1e-8)
    assert np.ptp(w[0]) > 0.01  # the rates do exchange: the test sees the cross-coupling


@pytest.fixture(scope="module")
def archives(build_dir):
    return {plant: build_dir / builds.archive_name(plant) for plant in ("linear", "nonlinear")}


@pytest.mark.slow
def test_rk4_inside_dostep_agrees_with_solve_ivp_over_fig7(archives):
    """The FMU's Runge-Kutta against scipy's solve_ivp (rtol 1e-10) on the same ODE, inputs held per step, over
    the push (1 s to 6 s) and two seconds after it."""
    r = simulate(archives["nonlinear"], "fig7-force-k09", stop_time=8.0, overrides=QUIET, progress=False)
    inputs = np.column_stack([r[f"controller.{n}"] for n in model.INPUT_NAMES]
                             + [r[f"human.{n}"] for n in model.FORCE_NAMES])
    x, worst = np.zeros(15), 0.0
    for k in range(len(r.time) - 1):
        u = inputs[k]
        x = solve_ivp(lambda t, s, u=u: derivative(s, u), (0.0, 1e-3), x, method="DOP853",
                      rtol=1e-10, atol=1e-13).y[:, -1]
        worst = max(worst, max(abs(x[i] - r[f"plant.{n}"][k + 1]) for i, n in enumerate("xyz")))
    assert worst <= 1e-8


def test_small_push_nonlinear_agrees_with_linear_and_differs_at_second_order(archives):
    """With the push scaled by 0.01 the two vehicles agree in x and y to 1e-6 m.

    In z they differ by the thrust a tilt loses, g (1 − cos φ cos θ) ≈ g (φ² + θ²)/2: second order,
    so doubling the push multiplies that difference by 4.
    """
    runs = {}
    for scale in (0.01, 0.02):
        push = {**QUIET, "human.amplitude_x": 3.0 * scale, "human.amplitude_y": 1.0 * scale}
        runs[scale] = {plant: simulate(archive, "fig7-force-k09", overrides=push, progress=False)
                       for plant, archive in archives.items()}
    gap = {scale: {a: np.abs(r["linear"][f"plant.{a}"] - r["nonlinear"][f"plant.{a}"]).max() for a in "xyz"}
           for scale, r in runs.items()}
    assert gap[0.01]["x"] < 1e-6 and gap[0.01]["y"] < 1e-6
    assert 3.8 < gap[0.02]["z"] / gap[0.01]["z"] < 4.2


@pytest.mark.parametrize("name", EXPERIMENTS)
def test_authors_variant_runs_every_experiment_and_stays_bounded(archives, name):
    """It completes within the master's divergence bound and ends where the linear vehicle ends.

    (In Fig. 3 its attitude passes 90° on the way: the 3 m step commands a tilt far outside hover.)
    """
    authors = {**QUIET, "plant.variant": model.NONLINEAR_AUTHORS, "plant.Omega_r": 70.0}
    r = simulate(archives["nonlinear"], name, overrides=authors, progress=False)  # raises if it diverges
    linear = simulate(archives["linear"], name, overrides=QUIET, progress=False)
    final = lambda run: np.array([run[f"plant.{a}"][-1] for a in "xyz"])
    assert np.linalg.norm(final(r) - final(linear)) < 0.5


@pytest.mark.slow
@pytest.mark.parametrize("name", ["fig7-force-k09", "fig8-circle-force"])
def test_native_nonlinear_loop_equals_the_pythonfmu_loop(archives, native_archive, name):
    """Differential test of the two builds of the nonlinear vehicle, noise off (the session's native build
    holds both vehicles' archives)."""
    native = native_archive.parent / builds.archive_name("nonlinear", native=True)
    for variant in model.NONLINEAR_VARIANTS:
        overrides = {**QUIET, "plant.variant": variant}
        got = simulate(native, name, overrides=overrides, progress=False)
        expected = simulate(archives["nonlinear"], name, overrides=overrides, progress=False)
        for signal in expected.names:
            np.testing.assert_allclose(got[signal], expected[signal], atol=1e-9, rtol=0, err_msg=signal)


def test_run_with_the_nonlinear_plant_and_refuse_it_beside_a_system(cache, archives, tmp_path, monkeypatch,
                                                                     capsys):
    from quadcosim.orchestrator.cli import main

    monkeypatch.chdir(tmp_path)
    assert main(["run", "fig7-force-k09", "--plant", "nonlinear", "--stop-time", "2", *QUIET_SET,
                 "--out", "out"]) == 0
    [csv] = (tmp_path / "out").glob("fig7-force-k09--*.csv")  # the changes' digest: they are long
    got = np.genfromtxt(csv, delimiter=",", names=True, deletechars="")
    expected = simulate(archives["nonlinear"], "fig7-force-k09", stop_time=2.0, overrides=QUIET, progress=False)
    np.testing.assert_array_equal(got["plant.x"], expected["plant.x"])
    assert main(["run", "fig7-force-k09", "--plant", "nonlinear", "--system", str(archives["linear"])]) == 1
    assert "--plant" in capsys.readouterr().err


@pytest.mark.slow
def test_paper_draws_both_forms_of_fig8_and_compares_the_vehicles(cache, tmp_path, monkeypatch, capsys):
    from quadcosim.orchestrator.cli import main

    monkeypatch.chdir(tmp_path)
    assert main(["paper", "--out", "res"]) == 0
    # off a terminal, a line per run says what it is doing
    stages = [line for line in capsys.readouterr().err.splitlines() if line.startswith("quadcosim: paper: ")]
    assert len(stages) == 11 and stages[-1].endswith("(11 of 11)")
    summary = (tmp_path / "res" / "summary.txt").read_text()
    # the tables fit a terminal; only a note of why a run stopped ("fig3-regulation, nonlinear vehicle: ...") is longer
    assert all(len(line) <= 110 for line in summary.splitlines() if not re.match(r"fig\S+, ", line))
    published = next(line for line in summary.splitlines() if line.startswith("eq. (16)")).split()
    tracking = next(line for line in summary.splitlines() if line.startswith("eq. (15)")).split()
    assert 0.55 <= float(published[4]) <= 0.75 and float(published[5]) > 90  # shrunk, and lagging
    assert abs(float(tracking[3]) - 1.0) < 0.01 and abs(float(tracking[4])) < 1.0
    compared = [line for line in summary.splitlines()
                if line.startswith("fig") and re.fullmatch(r"\d\.\d\de[+-]\d\d", line.split()[1])]
    assert [line.split()[0] for line in compared] == EXPERIMENTS
    for name in ("fig8-circle-force-forms", "fig7-force-k09-linear-nonlinear", "fig8-circle-force-linear-nonlinear",
                 "fig8-circle-force-tracking"):
        assert (tmp_path / "res" / f"{name}.png").stat().st_size > 10_000
