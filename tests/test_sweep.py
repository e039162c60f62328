"""Sweeps and Monte Carlo: the grid, the metrics, and the runs locally and on Dask clusters."""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from handmade import cli

from quadcosim.orchestrator.engine.errors import ConfigurationError, SimulationError
from quadcosim.orchestrator.engine.options import RunOptions
from quadcosim.orchestrator.engine.result import Result
from quadcosim.orchestrator.experiments import Setting, simulate
from quadcosim.orchestrator.metrics import METRICS, SETTLING_BAND, push_window
from quadcosim.orchestrator.sweep import grid, parse_vary, seeds_from, sweep

pd = pytest.importorskip("pandas")

EXPERIMENT = "fig7-force-k09"
#: A 2 x 2 grid whose kxp = -20 diverges (at t = 9.7 s); 12 s runs.
VARY = {"admittance.Dx": [0.9, 2.0], "controller.kxp": [20.0, -20.0]}
STOP = 12.0
METRIC_COLUMNS = list(METRICS)


# -- the grid ---------------------------------------------------------------------------


def _setting(archive: Path, stop_time: float) -> Setting:
    """Every run of a sweep of ``archive`` to ``stop_time``, without a progress bar."""
    return Setting(RunOptions(stop_time=stop_time, progress=False), system=archive)

def test_vary_takes_lists_and_ranges_and_refuses_the_rest():
    assert parse_vary("admittance.Dx=0.5,1,3") == ("admittance.Dx", [0.5, 1.0, 3.0])
    assert parse_vary("admittance.Dx=0.5:3:6") == ("admittance.Dx", [0.5, 1.0, 1.5, 2.0, 2.5, 3.0])
    for bad in ("Dx=1,2", "admittance.Dx", "admittance.Dx=1:2", "admittance.Dx=a,b", "admittance.Dx=1:2:0"):
        with pytest.raises(ConfigurationError, match="--vary"):
            parse_vary(bad)


def test_grid_is_full_and_its_seeds_reproducible():
    runs = grid({"a.p": [1, 2, 3], "b.q": [10, 20]}, seeds_from(7, 4))
    assert len(runs) == 24 and [r.index for r in runs] == list(range(24))
    assert {(r.values["a.p"], r.values["b.q"]) for r in runs} == {(a, b) for a in (1, 2, 3) for b in (10, 20)}
    assert [r.seed for r in runs[:4]] == seeds_from(7, 4) == [r.seed for r in runs[4:8]]
    assert seeds_from(7, 4) != seeds_from(8, 4)
    assert all(0 <= s < 2**31 for s in seeds_from(7, 1000))
    assert [r.seed for r in grid({"a.p": [1]})] == [None]  # no seeds: the experiment's own noise
    [tied] = grid({"a.p+a.q": [5]})
    assert tied.values == {"a.p": 5, "a.q": 5} and tied.varied == {"a.p+a.q": 5}


# -- the metrics, against analytic results ---------------------------------------------

def synthetic() -> Result:
    """A run with a known push (1 <= t < 2 s), displacement, reference error and force estimate."""
    t = np.round(np.arange(0.0, 10.0 + 1e-9, 0.01), 10)
    push = ((t >= 1.0) & (t < 2.0)) * 3.0
    displacement = np.where(t < 1.0, 0.0, np.exp(-(t - 1.0)))  # rises to 1 at the push, then decays
    columns = {
        "plant.x": 1.0 + displacement, "plant.y": np.zeros_like(t), "plant.z": np.zeros_like(t),
        "trajectory.xd": np.ones_like(t), "trajectory.yd": np.zeros_like(t), "trajectory.zd": np.zeros_like(t),
        "admittance.xr": 1.0 + displacement, "admittance.yr": np.full_like(t, 0.2), "admittance.zr": np.zeros_like(t),
        "human.Fx": push, "human.Fy": np.zeros_like(t), "human.Fz": np.zeros_like(t),
        "estimator.Fx": push * 0.5, "estimator.Fy": np.zeros_like(t), "estimator.Fz": np.zeros_like(t),
        "admittance.Fx_applied": np.where(t >= 1.25, push * 0.5, 0.0), "admittance.Fy_applied": np.zeros_like(t),
        "admittance.Fz_applied": np.zeros_like(t),
    }
    return Result(list(columns), t, np.column_stack(list(columns.values())))


def test_metrics_equal_their_definitions_on_a_run_with_known_signals():
    r = synthetic()
    assert push_window(r) == (1.0, 1.99)
    assert METRICS["peak_displacement"](r) == pytest.approx(1.0)
    assert METRICS["final_displacement"](r) == pytest.approx(math.exp(-9.0))
    assert METRICS["rms_tracking_error"](r) == pytest.approx(0.2)  # the reference is 0.2 m off in y
    assert METRICS["switch_delay"](r) == pytest.approx(0.25)
    assert METRICS["peak_force_estimate"](r) == pytest.approx(1.5)
    assert METRICS["force_estimation_rms"](r) == pytest.approx(math.sqrt(0.1 * 1.5**2), rel=1e-3)  # 1 s of 10
    # exp(-(t - 1)) falls below the band at t = 1 - ln(band); counted from the push's last instant, 1.99 s
    expected = 1.0 - math.log(SETTLING_BAND) - 1.99
    assert METRICS["settling_time"](r) == pytest.approx(expected, abs=0.011)


def test_metrics_without_a_push_are_nan():
    r = synthetic()
    r.data[:, r.names.index("human.Fx")] = 0.0
    assert math.isnan(METRICS["switch_delay"](r)) and math.isnan(METRICS["settling_time"](r))


# -- the runs ---------------------------------------------------------------------------

def identical_tables(a: pd.DataFrame, b: pd.DataFrame) -> None:
    """Every column but the wall time, value for value (NaN equal to NaN)."""
    columns = [c for c in a.columns if c != "wall_time"]
    pd.testing.assert_frame_equal(a[columns].reset_index(drop=True), b[columns].reset_index(drop=True))


@pytest.fixture(scope="module")
def local_table(native_archive, tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep")
    return sweep(EXPERIMENT, VARY, seeds_from(3, 2), _setting(native_archive, STOP), workers=2, out=out), out


def test_local_sweep_has_a_row_per_run_and_a_diverged_status(local_table):
    table, out = local_table
    assert list(table.columns[:4]) == ["run", "admittance.Dx", "controller.kxp", "seed"]
    assert len(table) == 8 and list(table["run"]) == list(range(8))
    diverged = table["controller.kxp"] == -20.0
    assert set(table.loc[diverged, "status"]) == {"diverged"}
    assert set(table.loc[~diverged, "status"]) == {"ok"}
    assert table.loc[diverged, "message"].str.startswith("divergence: ").all()
    assert table.loc[diverged, METRIC_COLUMNS].isna().all().all()
    assert (out / "sweep.csv").is_file() and (out / "sweep.png").is_file()
    identical_tables(pd.read_csv(out / "sweep.csv").fillna({"message": ""}), table)


def test_each_row_equals_a_single_run_of_the_same_parameters_and_seed(local_table, native_archive):
    """The workers reset their FMUs between runs: each row is what a fresh `simulate` gives."""
    table, _ = local_table
    for _, row in table.iterrows():
        overrides = {"admittance.Dx": row["admittance.Dx"], "controller.kxp": row["controller.kxp"],
                     "plant.seed": int(row["seed"])}
        if row["status"] == "diverged":
            with pytest.raises(SimulationError, match="divergence"):
                simulate(native_archive, EXPERIMENT, stop_time=STOP, overrides=overrides, progress=False)
            continue
        result = simulate(native_archive, EXPERIMENT, stop_time=STOP, overrides=overrides, progress=False)
        for name, metric in METRICS.items():
            expected, got = metric(result), row[name]
            assert (math.isnan(expected) and math.isnan(got)) or abs(got - expected) <= 1e-12 * max(1, abs(expected))


@pytest.fixture
def dask_processes(tmp_path):
    """A real `dask scheduler` with two `dask worker` processes on localhost, stopped at the end."""
    with dask_cluster(tmp_path) as (address, _):
        yield address


@contextlib.contextmanager
def dask_cluster(tmp_path):
    """A `dask scheduler` and two `dask worker` processes: the scheduler's address and the processes (the
    scheduler first)."""
    pytest.importorskip("distributed")
    dask = shutil.which("dask", path=str(Path(sys.executable).parent)) or shutil.which("dask")
    if dask is None:
        pytest.skip("the dask command is not installed")
    address_file = tmp_path / "scheduler.json"
    common = ["--no-dashboard"]
    processes = [subprocess.Popen([dask, "scheduler", "--scheduler-file", str(address_file), "--port", "0", *common],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        deadline = time.monotonic() + 60
        while not address_file.is_file() and time.monotonic() < deadline:
            time.sleep(0.1)
        address = json.loads(address_file.read_text())["address"]
        processes += [subprocess.Popen([dask, "worker", address, "--nthreads", "1", "--nworkers", "1", *common],
                                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for _ in range(2)]
        from distributed import Client

        with Client(address, timeout=60) as client:
            client.wait_for_workers(2, timeout=60)
        yield address, processes
    finally:
        for process in reversed(processes):
            process.send_signal(signal.SIGTERM)
        for process in processes:
            try:
                process.wait(timeout=30)
            except subprocess.TimeoutExpired:
                process.kill()


def test_dask_sweep_through_a_scheduler_and_two_worker_processes_equals_the_local_one(local_table, native_archive,
                                                                                      dask_processes):
    table = sweep(EXPERIMENT, VARY, seeds_from(3, 2), _setting(native_archive, STOP), workers=dask_processes)
    identical_tables(table, local_table[0])


def test_dask_sweep_on_a_local_cluster_equals_the_local_one(local_table, native_archive):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        table = sweep(EXPERIMENT, VARY, seeds_from(3, 2), _setting(native_archive, STOP),
                      workers=cluster.scheduler_address)
    identical_tables(table, local_table[0])


def highest_altitude(result: Result) -> float:
    """A metric of the user's own: the highest altitude −z reached."""
    return float(-result["plant.z"].min())


def test_a_metric_of_ones_own_is_a_column(native_archive):
    table = sweep(EXPERIMENT, {"admittance.Dx": [1.0]}, setting=_setting(native_archive, 2.0), workers=1,
                  metrics=["peak_displacement", highest_altitude])
    result = simulate(native_archive, EXPERIMENT, stop_time=2.0, overrides={"admittance.Dx": 1.0}, progress=False)
    assert list(table.columns) == ["run", "admittance.Dx", "seed", "peak_displacement", "highest_altitude", "status",
                                   "message", "wall_time"]
    assert table["highest_altitude"][0] == highest_altitude(result)


def test_a_sweep_leaves_nothing_in_the_temporary_folder(native_archive, tmp_path, monkeypatch):
    """Each worker unpacks the archive and its FMUs once; they are removed when the worker exits."""
    temporary = tmp_path / "tmp"
    temporary.mkdir()
    monkeypatch.setenv("TMPDIR", str(temporary))
    monkeypatch.setattr(tempfile, "tempdir", str(temporary))  # forked workers inherit it
    table = sweep(EXPERIMENT, {"admittance.Dx": [0.5, 1.0, 1.5]}, setting=_setting(native_archive, 0.5), workers=2)
    assert (table["status"] == "ok").all()
    assert sorted(p.name for p in temporary.iterdir()) == []


def dies_once(result: Result) -> float:
    """A metric that kills its worker process the first time it runs (a marker file says it has)."""
    import os

    marker = Path(os.environ["QUADCOSIM_TEST_MARKER"])
    if not marker.exists():
        marker.write_text("died")
        os._exit(3)
    return 0.0


def test_a_worker_that_dies_costs_its_runs_not_the_sweep(native_archive, tmp_path, monkeypatch):
    monkeypatch.setenv("QUADCOSIM_TEST_MARKER", str(tmp_path / "marker"))
    table = sweep(EXPERIMENT, {"admittance.Dx": [0.5, 1.0, 1.5, 2.0, 2.5]}, setting=_setting(native_archive, 1.0),
                  workers=1, metrics=[dies_once])
    assert list(table["run"]) == list(range(5))
    lost = table["status"] == "error"
    assert lost.iloc[0] and 1 <= lost.sum() <= 2  # the run that died, and the one queued beside it
    assert table.loc[lost, "message"].str.startswith("the worker failed: BrokenProcessPool").all()
    assert (table.loc[~lost, "status"] == "ok").all() and (table.loc[~lost, "dies_once"] == 0.0).all()
    assert table.attrs["incomplete"] == f"{lost.sum()} of 5 runs were lost with their worker or the scheduler"


@pytest.mark.slow
def test_a_sweep_that_loses_its_scheduler_says_it_is_incomplete_and_fails(native_archive, tmp_path):
    """The rows done are kept, the table is marked incomplete, the command exits 1 in one line."""
    with dask_cluster(tmp_path) as (address, processes):
        sweeping = subprocess.Popen([sys.executable, "-m", "quadcosim", "sweep", EXPERIMENT, "--vary",
                                     "admittance.Dx=0.5:3:400", "--system", str(native_archive), "--scheduler",
                                     address, "--out", "out"], cwd=tmp_path, stdout=subprocess.PIPE,
                                    stderr=subprocess.PIPE, text=True)
        time.sleep(8)  # the archive shipped, and some runs done
        processes[0].kill()  # the scheduler
        out, err = sweeping.communicate(timeout=300)
    assert sweeping.returncode == 1, err
    assert err.strip().splitlines()[-1].startswith("quadcosim: error: the sweep is incomplete: ")
    assert "Traceback" not in err and len(err.strip().splitlines()) <= 3, err
    first = (tmp_path / "out" / "sweep.csv").read_text().splitlines()[0]
    assert first.startswith("# incomplete sweep: ") and "runs were lost with their worker or the scheduler" in first


# -- the command line -------------------------------------------------------------------



def test_sweep_command_writes_the_table_and_the_figure(native_archive, tmp_path):
    process = cli("sweep", EXPERIMENT, "--vary", "admittance.Dx=0.5:3:3", "--seeds", "2", "--system",
                  str(native_archive), "--stop-time", "8", "--workers", "2", "--out", "out", "--format", "parquet",
                  "--keep-series", "--metrics", "peak_displacement,settling_time", cwd=tmp_path)
    assert process.returncode == 0, process.stderr
    assert process.stdout.splitlines()[0] == "6 runs: 6 ok, 0 diverged, 0 error"
    table = pd.read_parquet(tmp_path / "out" / "sweep.parquet")
    assert list(table.columns) == ["run", "admittance.Dx", "seed", "peak_displacement", "settling_time", "status",
                                   "message", "wall_time"]
    assert len(list((tmp_path / "out" / "series").glob("run-*.csv.gz"))) == 6
    assert (tmp_path / "out" / "sweep.png").is_file()


@pytest.mark.parametrize("args, fragment", [
    (["--vary", "admittance.Dx"], "--vary 'admittance.Dx' is not of the form"),
    (["--vary", "admittance.Dmax=1,2"], "component admittance has no parameter 'Dmax'"),
    (["--vary", "drone.m=1,2"], "unknown component 'drone'"),
    (["--metrics", "peak_height"], "unknown metric 'peak_height'; did you mean peak_displacement"),
    (["--seeds", "-1"], "seeds = -1 is refused"),
    (["--vary", "admittance.Dx=1,2", "--vary", "admittance.Dx=3"], "a parameter is varied twice with --vary"),
    # a row must never show a value it did not run
    (["--vary", "admittance.Dx=1", "--vary", "admittance.Dx+admittance.Dy=2,3"],
     "parameter admittance.Dx is varied twice, by --vary admittance.Dx and --vary admittance.Dx+admittance.Dy"),
    (["--vary", "plant.seed=1,2", "--seeds", "2"], "plant.seed is given (by --vary or --set) and derived by --seeds"),
    (["--set", "plant.seed=4", "--seeds", "2"], "plant.seed is given (by --vary or --set) and derived by --seeds"),
    (["--set", "admittance.Dx=1", "--set", "admittance.Dx=3"], "a parameter is set twice with --set"),
    # a row must never show a value other than the one it ran
    (["--vary", "admittance.Kx=0,5", "--set", "admittance.Kx=100"],
     "parameter admittance.Kx is varied (--vary admittance.Kx) and set (--set admittance.Kx=100): give one"),
    (["--vary", "admittance.Kx+admittance.Ky=0,5", "--set", "admittance.Ky=1"],
     "parameter admittance.Ky is varied (--vary admittance.Kx+admittance.Ky) and set"),
    (["--vary", "admittance.Kx=1e308:inf:3"], "value inf is refused: the values must be finite"),
    (["--vary", "admittance.Kx=1,nan"], "value nan is refused: the values must be finite"),
    (["--vary", "admittance.Kx=1e308:-1.7e308:3"],
     "value nan is refused (the span from 1e+308 to -1.7e+308 overflows): the values must be finite"),
    # refused before anything is made
    (["--vary", "admittance.Dx=1:2:100000", "--vary", "admittance.Dy=1:2:100000"],
     "a sweep of 10,000,000,000 runs is refused: at most 1,000,000"),
    (["--seeds", "1000000000000"], "a sweep of 1,000,000,000,000 runs is refused"),
    (["--vary", "admittance.Dx=1:2:1000000000000"], "1,000,000,000,000 values are refused"),
    (["--seed", "-1", "--seeds", "2"], "seed = -1 is refused: it must be >= 0"),
    (["--scheduler", "127.0.0.1"], "--scheduler '127.0.0.1' is refused: give tcp://HOST:PORT"),
    (["--scheduler", "tls://127.0.0.1:8786"], "--scheduler 'tls://127.0.0.1:8786' is refused"),
    (["--scheduler", "ucx://127.0.0.1:8786"], "--scheduler 'ucx://127.0.0.1:8786' is refused"),
])
def test_sweep_command_refuses_bad_input_in_one_line(native_archive, tmp_path, args, fragment):
    process = cli("sweep", EXPERIMENT, "--system", str(native_archive), *args, cwd=tmp_path)
    assert process.returncode == 1 and "Traceback" not in process.stderr
    assert process.stderr.strip().splitlines()[-1].startswith("quadcosim: error: ") and fragment in process.stderr


def test_a_second_sweep_into_the_same_folder_is_refused_and_leaves_the_first_as_it_was(native_archive, tmp_path):
    first = cli("sweep", EXPERIMENT, "--system", str(native_archive), "--vary", "admittance.Dx=1,2", "--stop-time",
                "1", "--keep-series", "--out", "out", cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    table = (tmp_path / "out" / "sweep.csv").read_bytes()
    second = cli("sweep", EXPERIMENT, "--system", str(native_archive), "--vary", "admittance.Dx=3", "--stop-time",
                 "1", "--out", "out", cwd=tmp_path)
    assert second.returncode == 1 and "--out out already holds a sweep (sweep.csv, series/)" in second.stderr
    assert (tmp_path / "out" / "sweep.csv").read_bytes() == table
    assert len(list((tmp_path / "out" / "series").iterdir())) == 2


def test_an_ssd_is_refused_with_a_scheduler_before_anything_is_shipped(native_archive, tmp_path):
    """The workers would look for its FMUs beside a copy of the SSD in their temporary folder."""
    with zipfile.ZipFile(native_archive) as zf:
        zf.extractall(tmp_path / "unpacked")
    process = cli("sweep", EXPERIMENT, "--system", str(tmp_path / "unpacked" / "SystemStructure.ssd"),
                  "--scheduler", "tcp://127.0.0.1:1", cwd=tmp_path)
    assert process.returncode == 1 and "ships an .ssp archive to its workers, whole" in process.stderr


def _with_signal(number: int, handler: object) -> Callable[[], None]:
    """A preexec_fn: the child starts with ``handler`` for signal ``number`` whatever this process has."""
    return lambda: signal.signal(number, handler)


def test_ctrl_c_keeps_the_rows_done_marked_incomplete(native_archive, tmp_path):
    process = subprocess.Popen([sys.executable, "-m", "quadcosim", "sweep", EXPERIMENT, "--vary",
                                "admittance.Dx=0.5:3:400", "--system", str(native_archive), "--workers", "1",
                                "--out", "out"], cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True, preexec_fn=_with_signal(signal.SIGINT, signal.SIG_DFL))
    time.sleep(6)  # start-up, then some runs
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 128 + signal.SIGINT and "Traceback" not in stderr
    assert "interrupted by SIGINT (interrupted after" in stderr
    lines = (tmp_path / "out" / "sweep.csv").read_text().splitlines()
    assert lines[0].startswith("# incomplete sweep: interrupted after ")
    assert 0 < len(lines) - 2 < 400


@pytest.mark.slow  # 300 runs
@pytest.mark.parametrize("number", [signal.SIGINT, signal.SIGTERM])
def test_a_sweep_that_ignores_a_signal_runs_on_through_it_in_its_workers_too(native_archive, tmp_path, number):
    """As a background job of a script ignores SIGINT: the signal, sent to the whole process group, ends no run."""
    runs = 300
    process = subprocess.Popen([sys.executable, "-m", "quadcosim", "sweep", EXPERIMENT, "--vary",
                                f"admittance.Dx=0.5:3:{runs}", "--system", str(native_archive), "--workers", "2",
                                "--out", "out"], cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True, start_new_session=True, preexec_fn=_with_signal(number, signal.SIG_IGN))
    time.sleep(3)  # start-up, then some runs
    assert process.poll() is None, "the sweep ended before the signal: give it more runs"
    os.killpg(process.pid, number)
    stdout, stderr = process.communicate(timeout=300)
    assert process.returncode == 0, stderr
    assert stdout.splitlines()[0] == f"{runs} runs: {runs} ok, 0 diverged, 0 error"
    assert not (tmp_path / "out" / "sweep.csv").read_text().startswith("#")


def test_a_run_that_ignores_sigterm_runs_on_through_it_and_draws_its_figure(native_archive, tmp_path):
    process = subprocess.Popen([sys.executable, "-m", "quadcosim", "run", "fig7-force-k09", "--system",
                                str(native_archive), "--interface", "me", "--out", "out"], cwd=tmp_path,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               preexec_fn=_with_signal(signal.SIGTERM, signal.SIG_IGN))
    time.sleep(1.5)  # start-up, then the run (20 s of the noisy loop as one ODE: seconds)
    assert process.poll() is None, "the run ended before the signal: give it a longer one"
    process.send_signal(signal.SIGTERM)
    _, stderr = process.communicate(timeout=300)
    assert process.returncode == 0, stderr
    csv = next((tmp_path / "out").glob("*.csv"))
    assert not csv.read_text().startswith("#") and list((tmp_path / "out").glob("*.png"))
