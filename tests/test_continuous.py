"""The continuous-time master (``interface="me"``): the native FMUs' Model Exchange integrated as one ODE.

Its truth is python-control's exact response of the same loop assembled in
continuous time (`test_system.continuous_loop`); against it, the
co-simulation's deviation is O(h).  Where the comparison is the
co-simulation, the test is named differential.
"""

from __future__ import annotations

import contextlib
import os
import re
import signal
import subprocess
import sys
import threading
from collections.abc import Iterator
from pathlib import Path

import control
import numpy as np
import pytest
from conftest import QUIET_PLANT
from test_system import continuous_loop

from quadcosim.fmus import model
from quadcosim.orchestrator.builds import archive_name
from quadcosim.orchestrator.engine.continuous import ContinuousSystem
from quadcosim.orchestrator.engine.errors import SimulationError, UserError
from quadcosim.orchestrator.engine.loading import load
from quadcosim.orchestrator.engine.options import RunOptions
from quadcosim.orchestrator.engine.system import group_parameters
from quadcosim.orchestrator.experiments import simulate
from quadcosim.orchestrator.reference import parameters_with

#: The switch passes F^ as soon as it leaves 0 (absolute rule, threshold 0): the loop is linear, as
#: python-control assembles it; a push of (3, 1, 0) N from 1 s to 6 s.
LINEAR = {**QUIET_PLANT, "admittance.switch_mode": model.SWITCH_ABSOLUTE, "admittance.threshold": 0.0,
          "admittance.Kx": 0.9, "admittance.Ky": 0.9, "admittance.Kz": 0.9,
          "human.amplitude_x": 3.0, "human.amplitude_y": 1.0, "human.t_start": 1.0, "human.t_end": 6.0}
STOP, GRID = 8.0, 0.01


@contextlib.contextmanager
def initialised(archive: Path, experiment: str | None, overrides: dict, stop: float) -> Iterator[ContinuousSystem]:
    """The archive's system of Model Exchange FMUs, initialised with ``overrides`` for a run to ``stop``."""
    with load(archive, experiment) as loaded:
        system = ContinuousSystem(loaded.structure, lambda *message: None)
        try:
            system.initialize(0.0, stop, group_parameters(system, {**loaded.parameter_set.values, **overrides}))
            yield system
        finally:
            system.close()


@pytest.fixture(scope="module")
def truth() -> np.ndarray:
    """python-control's exact response of the continuous loop to the piecewise-constant push, on the grid."""
    loop = continuous_loop(parameters_with(LINEAR))
    outputs, x0 = [], np.zeros(loop.nstates)
    for t0, t1, F in [(0.0, 1.0, [0, 0, 0]), (1.0, 6.0, [3, 1, 0]), (6.0, STOP, [0, 0, 0])]:
        T = np.linspace(t0, t1, int(round((t1 - t0) / GRID)) + 1)
        response = control.forced_response(loop, T - t0, np.tile(np.array(F, float)[:, None], len(T)), X0=x0)
        x0 = response.states[:, -1]
        outputs.append(response.outputs[:, :-1])
    return np.hstack(outputs)


def test_continuous_master_gives_python_controls_continuous_loop(native_archive, truth):
    """The whole loop of Model Exchange FMUs under the default integrator (CVODE, rtol 1e-8) against the exact
    response."""
    r = simulate(native_archive, None, stop_time=STOP, step_size=GRID, overrides=LINEAR, interface="me",
                 progress=False)
    got = np.vstack([r["plant.x"][:-1], r["plant.y"][:-1]])
    assert np.abs(got - truth).max() < 1e-6


def test_the_loops_jacobian_from_the_fmus_directional_derivatives_is_python_controls_loop_matrix(native_archive):
    """The Jacobian that the implicit methods are given, assembled from each FMU's directional derivatives at a
    random state: the A of python-control's interconnection of the same loop, states reordered to its (plant,
    estimator, admittance), to 1e-15 of its largest entry."""
    loop = continuous_loop(parameters_with(LINEAR))
    with initialised(native_archive, None, LINEAR, STOP) as system:
        system._prepare()
        values = np.zeros(len(system.columns))
        for c, _ in system._members:
            c.event_update(at_initialisation=True)
        X = np.random.default_rng(2).normal(size=system._n_states)
        J = system._jacobian(1.0, X, values)
        slices = {c.name: states for c, states in system._members}
    order = np.concatenate([np.arange(loop.nstates)[slices[name]] for name in ("plant", "estimator", "admittance")])
    np.testing.assert_allclose(J[np.ix_(order, order)], loop.A, rtol=0, atol=1e-15 * np.abs(loop.A).max())


def test_the_compiled_loops_jacobian_from_the_fmus_directional_derivatives_is_python_controls_loop_matrix(
        native_archive):
    """The Jacobian CVODE is given, assembled in C in feed-through order, at a random state: python-control's A
    of the same loop, to 1e-15 of its largest entry."""
    needs_cvode()
    loop = continuous_loop(parameters_with(LINEAR))
    with initialised(native_archive, None, LINEAR, STOP) as system:
        system._prepare()
        order, compiled = system._cvode_loop(np.arange(3) * GRID, {"method": "CVODE", "rtol": 1e-8, "atol": 1e-10},
                                             1e6)
        X = np.random.default_rng(2).normal(size=system._n_states)
        J = compiled.jacobian(1.0, X)
        compiled.close()
        sizes = [system.components[name].n_states for name in order]
    offsets = dict(zip(order, np.cumsum([0, *sizes])))
    sizes = dict(zip(order, sizes))
    # python-control's states: the plant's, the estimator's, the admittance's
    index = np.concatenate([offsets[name] + np.arange(sizes[name]) for name in ("plant", "estimator", "admittance")])
    np.testing.assert_allclose(J[np.ix_(index, index)], loop.A, rtol=0, atol=1e-15 * np.abs(loop.A).max())


@pytest.mark.parametrize("method", ["CVODE", "Radau"])
def test_the_fmi3_archive_as_model_exchange_gives_python_controls_loop_and_the_fmi2_run(native_archive,
                                                                                       native3_build_dir, truth,
                                                                                       method):
    """FMI 3.0's Model Exchange FMUs (fmi3UpdateDiscreteStates, fmi3GetContinuousStateDerivatives, ...) in the same
    loop: python-control's exact response to 1e-6, and (differential) the FMI 2.0 archive's run to the bit."""
    if method == "CVODE":
        needs_cvode()
    archive = native3_build_dir / archive_name(native=True, fmi_version=3)
    r3, r2 = (simulate(a, None, stop_time=STOP, step_size=GRID, overrides=LINEAR, interface="me", progress=False,
                       integration={"method": method}) for a in (archive, native_archive))
    got = np.vstack([r3["plant.x"][:-1], r3["plant.y"][:-1]])
    assert np.abs(got - truth).max() < 1e-6
    np.testing.assert_array_equal(r3.data, r2.data)


def needs_cvode() -> None:
    from quadcosim.orchestrator.engine import cvode

    if cvode.UNAVAILABLE is not None:
        pytest.skip(cvode.UNAVAILABLE)


@pytest.mark.parametrize("method", ["CVODE", "CVODE-BDF", "CVODE-Adams", "Radau", "BDF"])
def test_the_implicit_methods_take_the_fmus_jacobian_and_give_python_controls_loop(native_archive, truth, method):
    r = simulate(native_archive, None, stop_time=STOP, step_size=GRID, overrides=LINEAR, interface="me",
                 progress=False, integration={"method": method})
    got = np.vstack([r["plant.x"][:-1], r["plant.y"][:-1]])
    assert np.abs(got - truth).max() < 1e-6


def test_cosimulation_deviates_from_the_continuous_master_like_h(native_archive):
    """Differential: the co-simulation at h against the continuous-time master, on the grid of the largest h;
    the deviation of the position halves with h."""
    r = simulate(native_archive, None, stop_time=STOP, step_size=GRID, overrides=LINEAR, interface="me",
                 progress=False)
    deviations = {}
    for h in (0.01, 0.005, 0.0025):
        cs = simulate(native_archive, None, stop_time=STOP, step_size=h, overrides=LINEAR, progress=False)
        every = int(round(GRID / h))
        deviations[h] = max(np.abs(cs[n][::every] - r[n]).max() for n in ("plant.x", "plant.y"))
    ratios = [deviations[h] / h for h in deviations]
    assert max(ratios) / min(ratios) < 1.3, deviations


def test_dwell_and_threshold_events_of_an_experiment_match_the_cosimulation_switch_times(native_archive):
    """Differential: fig6's switch (rule 0, threshold crossings as state events) turns on where the
    co-simulation at h = 0.25 ms turns it, within that step, on both axes."""
    me = simulate(native_archive, "fig6-force-k0", stop_time=4.0, overrides=QUIET_PLANT, interface="me",
                  progress=False)
    cs = simulate(native_archive, "fig6-force-k0", stop_time=4.0, step_size=2.5e-4, overrides=QUIET_PLANT,
                  progress=False)
    for axis in "xy":
        name = f"admittance.F{axis}_applied"
        on_me, on_cs = (r.time[np.argmax(r[name] != 0)] for r in (me, cs))
        assert on_me > 1.0 and abs(on_me - on_cs) <= 1e-3 + 2.5e-4, (axis, on_me, on_cs)


@pytest.mark.parametrize("case", ["pythonfmu", "method", "rtol", "setting", "loop"])
def test_continuous_master_refuses_what_it_cannot_run(archive, native_archive, case):
    calls = {
        "pythonfmu": lambda: simulate(archive, None, stop_time=0.1, interface="me", progress=False),
        "method": lambda: simulate(native_archive, None, stop_time=0.1, interface="me",
                                   integration={"method": "Euler"}),
        "rtol": lambda: simulate(native_archive, None, stop_time=0.1, interface="me", integration={"rtol": 0.0}),
        "setting": lambda: simulate(native_archive, None, stop_time=0.1, interface="me", integration={"tol": 1}),
        "loop": lambda: simulate(native_archive, None, stop_time=0.1, interface="me", loop="python"),
    }
    expected = {"pythonfmu": "is not a Model Exchange FMU", "method": "unknown integration method 'Euler'",
                "rtol": "rtol 0.0 is refused: it must be > 0", "setting": "unknown integration setting 'tol'",
                "loop": "loop and algorithm choose how a co-simulation steps"}
    with pytest.raises(UserError) as error:
        calls[case]()
    assert expected[case] in str(error.value)
    if case == "pythonfmu":  # and where FMUs that offer it are
        assert "'quadcosim build --native' writes quadcosim-build/native/quadcopter-native.ssp" in str(error.value)


def test_a_run_leaving_the_bound_stops_there_and_keeps_the_points_before(native_archive):
    """The push of 50 N at t = 1 s leaves the bound 10 at once: the run stops there and keeps every point up to it,
    that one included, as the co-simulation does."""
    with pytest.raises(SimulationError) as error:
        simulate(native_archive, None, stop_time=3.0, step_size=0.01, interface="me", bound=10.0, progress=False,
                 overrides={**LINEAR, "human.amplitude_x": 50.0})
    assert "divergence: human.Fx = 50.0 at t = 1 s" in str(error.value)
    partial = error.value.result
    assert len(partial) == 101 and partial.time[-1] == pytest.approx(1.0) and partial["human.Fx"][-1] == 50.0


def test_run_interface_me_from_the_command_line(tmp_path, native_build_dir, cache):
    """``quadcosim run EXPERIMENT --interface me`` runs the native archive (the cache holds the session's) and
    writes every point."""
    process = subprocess.run([sys.executable, "-m", "quadcosim", "--quiet", "run", "fig3-regulation", "--interface",
                              "me", "--stop-time", "0.5", "--no-figure", "--out", str(tmp_path),
                              *(arg for name in QUIET_PLANT for arg in ("--set", f"{name}=0"))],
                             capture_output=True, text=True, timeout=600)
    assert process.returncode == 0, process.stderr[-800:]
    written = process.stdout.split()
    assert len(written) == 1 and len(Path(written[0]).read_text().splitlines()) == 2 + 501  # the header and the units


def test_the_command_line_takes_the_integration_method_and_names_the_run_after_it(tmp_path, native_build_dir, cache):
    """``--method DOP853`` runs the explicit method: the same trajectory as the default Radau to the tolerance's
    order, in a file of another name (the method is among what the name sums up); without ``--interface me`` the
    option is refused, naming it."""
    def run(*arguments: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", "quadcosim", "--quiet", "run", "fig3-regulation",
                               "--stop-time", "0.5", "--no-figure", "--out", str(tmp_path), *arguments,
                               *(arg for name in QUIET_PLANT for arg in ("--set", f"{name}=0"))],
                              capture_output=True, text=True, timeout=600)
    explicit, default = run("--interface", "me", "--method", "DOP853"), run("--interface", "me")
    assert explicit.returncode == default.returncode == 0, explicit.stderr[-800:] + default.stderr[-800:]
    [written], [reference] = explicit.stdout.split(), default.stdout.split()
    assert Path(written).name != Path(reference).name
    a, b = (np.loadtxt(path, delimiter=",", skiprows=1) for path in (written, reference))
    assert a.shape == b.shape  # each signal to 1e-6 of its largest value: rtol 1e-8's order, fig. 3's torques 3e4
    assert np.all(np.abs(a - b).max(axis=0) <= 1e-6 * np.abs(b).max(axis=0) + 1e-9)
    refused = run("--method", "BDF")
    assert refused.returncode == 1 and "--method sets the continuous-time master's integration" in refused.stderr
    assert "Traceback" not in refused.stderr


@pytest.mark.slow
def test_differential_the_command_lines_tolerances_and_start_time_are_the_apis(tmp_path, native_build_dir, cache):
    """``--rtol``, ``--atol`` and ``--start-time`` on the command line, as FMPy's and OMSimulator's users give
    them: the file holds what `simulate` gives for the same settings, value for value; without ``--interface me``
    a tolerance is refused, naming it."""
    def run(*arguments: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", "quadcosim", "--quiet", "run", "fig3-regulation",
                               "--stop-time", "0.5", "--no-figure", "--out", str(tmp_path), *arguments,
                               *(arg for name in QUIET_PLANT for arg in ("--set", f"{name}=0"))],
                              capture_output=True, text=True, timeout=600)
    ran = run("--interface", "me", "--rtol", "1e-5", "--atol", "1e-7", "--start-time", "0.25")
    assert ran.returncode == 0, ran.stderr[-800:]
    [written] = ran.stdout.split()
    # simulate() in a process of its own, as the command line's run is: both start from a fresh process
    script = ("import sys, numpy as np; from quadcosim.orchestrator.experiments import simulate; "
              "r = simulate('fig3-regulation', start_time=0.25, stop_time=0.5, "
              f"overrides={dict.fromkeys(QUIET_PLANT, 0)!r}, interface='me', "
              "integration={'rtol': 1e-5, 'atol': 1e-7}, progress=False); "
              "np.save(sys.argv[1], r.data)")
    subprocess.run([sys.executable, "-c", script, str(tmp_path / "api.npy")], check=True, timeout=600)
    table = np.loadtxt(written, delimiter=",", skiprows=1)
    assert table[0, 0] == 0.25 and table[-1, 0] == 0.5
    np.testing.assert_array_equal(table[:, 1:], np.load(tmp_path / "api.npy"))
    for option in ("--rtol", "--atol"):
        refused = run(option, "1e-5")
        assert refused.returncode == 1 and f"{option} sets the continuous-time master's integration" in refused.stderr


#: A push far beyond any double's square: the loop's states overflow to inf within a second of it.
OVERFLOWING = ["--set", "human.amplitude_x=1.7e308", *(a for name in QUIET_PLANT for a in ("--set", f"{name}=0"))]


def _failed_run(tmp_path: Path, capsys: pytest.CaptureFixture, *arguments: str) -> tuple[str, list[str]]:
    """``quadcosim run fig7-force-k09 --interface me`` (2 s) that fails: its one error line, and its CSV's lines."""
    from quadcosim.orchestrator.cli import main

    capsys.readouterr()
    assert main(["--quiet", "run", "fig7-force-k09", "--interface", "me", "--stop-time", "2", "--no-figure",
                 "--out", str(tmp_path), *arguments]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("quadcosim: error: "), err
    [written] = tmp_path.glob("*.csv")
    return err[0], written.read_text().splitlines()


@pytest.mark.parametrize("method, fragment", [
    ("CVODE", "the integration from t = 0.999999999 s failed (CVODE, CV_CONV_FAILURE): At t = 0.999999999"),
    ("Radau", "the integration from t = 0.999999999 s failed (Radau): array must not contain infs or NaNs"),
    ("BDF", "= nan must be finite"), ("RK45", "= nan must be finite"), ("DOP853", "= nan must be finite")])
def test_an_integration_that_overflows_ends_in_one_line_and_keeps_its_points(tmp_path, native_build_dir, cache, capsys,
                                                                               method, fragment):
    """Radau's own linear algebra meets the infs (scipy's lu_solve refuses them); CVODE's Newton iteration fails to
    converge on them; solve_ivp's other methods hand the FMUs a NaN state, which they refuse.  Either way: one
    line, no numpy warning, and the CSV of the second before the push, marked incomplete."""
    line, csv = _failed_run(tmp_path, capsys, "--method", method, *OVERFLOWING)
    assert fragment in line
    assert csv[0].startswith("# incomplete run: ") and fragment in csv[0]
    assert len(csv) - 3 == 1000  # t = 0 … 0.999 s, every millisecond before the push at 1 s


def test_an_integration_that_is_stuck_is_stopped_within_its_budget_of_evaluations(tmp_path, native_build_dir, cache,
                                                                                    capsys, monkeypatch):
    """LSODA on the overflowing loop shrinks its step without end: the budget of derivative evaluations per
    recorded point stops it (lowered here, so that the test is quick), in one line, with the points before."""
    from quadcosim.orchestrator.engine import continuous

    monkeypatch.setattr(continuous, "MAX_EVALUATIONS_PER_POINT", 2_000)
    line, csv = _failed_run(tmp_path, capsys, "--method", "LSODA", *OVERFLOWING)
    assert "the integration is stuck at t = 1 s: more than 2000 evaluations of the derivative" in line
    assert len(csv) - 3 == 1000


@pytest.mark.parametrize("method", ["CVODE", "Radau"])
def test_the_event_budget_is_per_recorded_point(tmp_path, native_build_dir, cache, capsys, method):
    """With a noise sample every 1e-12 s, the 1001st event comes before the first millisecond's point: the run
    stops there, about 1e-9 s in, not after the whole run's budget of events."""
    line, csv = _failed_run(tmp_path, capsys, "--method", method, "--set", "plant.noise_sample_time=1e-12")
    stopped = re.search(r"more than 1000 events at t = (\S+) s without reaching the next recorded point, "
                        r"t = 0.001 s", line)
    assert stopped and 0.99e-9 <= float(stopped.group(1)) <= 1.01e-9, line
    assert len(csv) - 3 == 1  # the initial point alone


# -- CVODE, the compiled loop ----------------------------------------------------------------------------------

#: The stretch of fig. 7 with its noise that CVODE is held to Radau on: 100 samples, so 100 restarts.
NOISY_STOP = 0.1


@pytest.fixture(scope="module")
def noisy_radau(native_archive: Path) -> np.ndarray:
    """solve_ivp's Radau (rtol 1e-8) on fig. 7 with its noise, a time event every millisecond."""
    return simulate(native_archive, "fig7-force-k09", stop_time=NOISY_STOP, interface="me", progress=False,
                    integration={"method": "Radau"}).data


def agrees_with_radau(data: np.ndarray, radau: np.ndarray) -> bool:
    """Every signal to 1e-6 of its largest value, the order of rtol 1e-8 over the loop's gains."""
    return bool(np.all(np.abs(data - radau).max(axis=0) <= 1e-6 * np.abs(radau).max(axis=0) + 1e-12))


@pytest.mark.parametrize("method", ["CVODE", "CVODE-BDF", "CVODE-Adams"])
def test_differential_cvode_gives_radaus_trajectory_with_the_noise_on(native_archive, noisy_radau, method):
    """Differential: CVODE (either integrator as it chooses, BDF, Adams) against Radau on fig. 7 with its noise."""
    needs_cvode()
    cvode = simulate(native_archive, "fig7-force-k09", stop_time=NOISY_STOP, interface="me", progress=False,
                     integration={"method": method})
    assert agrees_with_radau(cvode.data, noisy_radau)


def _statistics(archive: Path, experiment: str | None, overrides: dict, stop: float, method: str | None) -> dict:
    """The continuous-time master's counts of a run."""
    with initialised(archive, experiment, overrides, stop) as system:
        system.run(0.0, 1e-3, int(round(stop / 1e-3)), RunOptions(interface="me", progress=False, method=method))
    return system.statistics


def test_cvode_runs_adams_between_events_close_together_and_bdf_between_those_far_apart(native_archive):
    """The noise's samples, 1 ms apart, restart the integration each time: Adams runs every step.  Without the noise
    the pushes are seconds apart: BDF runs every step, with the loop's Jacobian."""
    needs_cvode()
    noisy = _statistics(native_archive, "fig7-force-k09", {}, 0.2, "CVODE")
    assert noisy["time events"] >= 199 and noisy["adams steps"] == noisy["steps"] > 0
    quiet = _statistics(native_archive, None, LINEAR, STOP, "CVODE")
    assert quiet["adams steps"] == 0 and quiet["steps"] > 0 and quiet["jacobians"] > 0


def test_cvode_finding_the_loop_stiff_under_adams_runs_bdf_from_then_on(native_archive, noisy_radau, monkeypatch):
    """An Adams stretch of more steps than its budget (lowered here to 5; the first millisecond takes some 30)
    takes the loop for stiff: BDF runs the rest of the run, which is (differential) Radau's trajectory still."""
    needs_cvode()
    from quadcosim.orchestrator.engine import cvode

    monkeypatch.setattr(cvode, "ADAMS_STEPS_PER_SEGMENT", 5)
    counts = _statistics(native_archive, "fig7-force-k09", {}, NOISY_STOP, "CVODE")
    assert 5 < counts["adams steps"] <= 6 and counts["steps"] > 100
    run = simulate(native_archive, "fig7-force-k09", stop_time=NOISY_STOP, interface="me", progress=False)
    assert agrees_with_radau(run.data, noisy_radau)


def test_cvode_refusing_its_tolerances_ends_in_one_line_naming_its_flag_and_keeps_the_points(native_archive):
    needs_cvode()
    with pytest.raises(SimulationError) as error:
        simulate(native_archive, "fig7-force-k09", stop_time=0.1, interface="me", progress=False,
                 integration={"rtol": 1e-30, "atol": 1e-30})
    message = str(error.value)
    assert "failed (CVODE, CV_TOO_MUCH_ACC): At t = " in message and "too much accuracy requested" in message
    assert "\n" not in message and len(error.value.result) == 1  # the initial point


def test_cvode_stuck_is_stopped_within_its_budget_of_evaluations(native_archive, monkeypatch):
    """With the noise on each millisecond takes CVODE some 70 evaluations of the derivative: a budget of 20 per
    recorded point stops it before the first, in one line."""
    needs_cvode()
    from quadcosim.orchestrator.engine import continuous

    monkeypatch.setattr(continuous, "MAX_EVALUATIONS_PER_POINT", 20)
    with pytest.raises(SimulationError) as error:
        simulate(native_archive, "fig7-force-k09", stop_time=0.1, interface="me", progress=False)
    assert "the integration is stuck at t = " in str(error.value)
    assert "more than 20 evaluations of the derivative without reaching the next recorded point, t = 0.001 s" in \
        str(error.value)
    assert len(error.value.result) == 1


@pytest.mark.parametrize("number", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_stops_cvode_between_two_calls_of_the_loop_and_keeps_the_points(native_archive, monkeypatch,
                                                                                 number):
    """The signal comes while the compiled loop runs (0.1 s after its first call): the run stops at the end of
    that call, well before its 20 s, with every point computed."""
    needs_cvode()
    from quadcosim.orchestrator.engine import cvode

    run = cvode.CvodeLoop.run
    timer: list[threading.Timer] = []

    def signalled(self: cvode.CvodeLoop, *arguments: object) -> int:
        if not timer:
            timer.append(threading.Timer(0.1, os.kill, (os.getpid(), number)))
            timer[0].start()
        return run(self, *arguments)
    monkeypatch.setattr(cvode.CvodeLoop, "run", signalled)
    # as a terminal's process takes it, even where this one ignores it (run in the background of a script)
    previous = signal.signal(number, signal.default_int_handler if number == signal.SIGINT else signal.SIG_DFL)
    try:
        with pytest.raises(SimulationError) as error:
            simulate(native_archive, "fig7-force-k09", stop_time=20.0, interface="me", progress=False)
    finally:
        signal.signal(number, previous)
    timer[0].join()
    assert str(error.value).startswith(f"interrupted by {number.name} at t = ")
    partial = error.value.result
    assert 1 < len(partial) < 20001
    np.testing.assert_allclose(partial.time, 1e-3 * np.arange(len(partial)), rtol=0, atol=1e-12)


def test_without_cvode_the_default_is_radau_and_asking_for_cvode_says_why(native_archive, monkeypatch):
    from quadcosim.orchestrator.engine import cvode

    monkeypatch.setattr(cvode, "UNAVAILABLE", "no SUNDIALS here (a test)")
    assert "integrations" in _statistics(native_archive, None, LINEAR, 0.05, None)  # solve_ivp's
    with pytest.raises(UserError, match=r"the integration method CVODE cannot run here: no SUNDIALS here \(a test\)"):
        simulate(native_archive, None, stop_time=0.05, interface="me", progress=False,
                 integration={"method": "CVODE"})


def test_off_a_terminal_a_long_continuous_run_prints_a_line_now_and_then(native_archive, capsys, monkeypatch):
    from quadcosim.orchestrator.engine import progress

    monkeypatch.setattr(progress, "PROGRESS_LINE_SECONDS", 0.0)  # a line at every call of the loop
    simulate(native_archive, "fig3-regulation", stop_time=3.0, interface="me", overrides=QUIET_PLANT, label="fig3 ")
    lines = capsys.readouterr().err.splitlines()
    assert lines[0].startswith("quadcosim: fig3: 1 of 3 s simulated, 33 % after ")
    assert lines[-1].startswith("quadcosim: fig3: 3 of 3 s simulated, 100 %")
