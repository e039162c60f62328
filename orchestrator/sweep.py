"""Parameter sweeps and Monte Carlo: many runs of one experiment, on local cores or a Dask cluster.

`sweep` runs an experiment for every point of a grid of parameter values
(`parse_vary` reads ``--vary``), each repeated with noise seeds derived from
one master seed, and returns one row per run: the values, the seed, the
status, the wall time and the metrics of `quadcosim.orchestrator.metrics`.

The runs go to a process pool (``workers``) or to a dask.distributed cluster
(``scheduler``).  Each worker process keeps one loaded system and resets its
FMUs (fmi2Reset) between runs, so a run costs its loop, not an unpacking and a
load.  A run that fails is a row with its error; it never stops the sweep.
"""

from __future__ import annotations

import hashlib
import itertools
import logging
import math
import multiprocessing.util
import os
import shutil
import sys
import threading
import time
from collections.abc import Iterable, Iterator, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..atomic import replacing, scratch_folder
from .choices import TABLE_FORMATS
from .engine import names
from .engine.errors import ConfigurationError, Diverged, SimulationError, suggest
from .engine.loading import load, model_description_of
from .engine.options import RunOptions
from .engine.progress import ProgressLines, on_a_terminal
from .engine.result import Result
from .engine.simulation import LoadedSystem
from .experiments import PUBLISHED, Setting
from .metrics import METRIC_UNITS, METRICS, Metric


class SweepInterrupted(KeyboardInterrupt):
    """A sweep stopped by Ctrl-C (or SIGTERM): ``frame`` holds the rows done, which the sweep has written."""

    def __init__(self, message: str, frame: object) -> None:
        super().__init__(message)
        self.frame = frame


#: The column of a run's noise seed, and of the parameter it sets.
SEED_COLUMN, SEED_PARAMETER = "seed", "plant.seed"
#: The parameter the seeds go to must stay in FMI's Integer range.
_SEED_LIMIT = 2**31 - 1
#: How many runs are in flight per worker, so that a Ctrl-C leaves little to wait for.
_IN_FLIGHT_PER_WORKER = 2
#: How many batches of runs each Dask worker thread gets.
_BATCHES_PER_THREAD = 4


@dataclass(frozen=True)
class Run:
    """One run of a sweep: its index, its parameter values (``component.parameter``) and its seed."""

    index: int
    values: dict[str, object]
    seed: int | None = None
    varied: dict[str, object] = field(default_factory=dict)  # by --vary name, for the table


def parse_vary(text: str) -> tuple[str, list[float]]:
    """``component.parameter=v1,v2,...`` or ``component.parameter=start:stop:count`` (evenly spaced, both ends
    included) as (name, values).  Parameters joined by ``+`` (``admittance.Dx+admittance.Dy=...``) take
    the same values together."""
    name, sep, spec = text.partition("=")
    name = name.strip()
    if not sep or "." not in name or not spec.strip():
        raise ConfigurationError(f"--vary {text!r} is not of the form component.parameter=v1,v2,... or "
                                 "component.parameter=start:stop:count")
    try:
        if ":" not in spec:
            values = [float(v) for v in spec.split(",")]
        else:
            start, stop, count = spec.split(":")
            first, last, n = float(start), float(stop), int(count)
            if n < 1:
                raise ValueError
    except ValueError:
        raise ConfigurationError(f"--vary {text!r}: the values must be numbers, or start:stop:count with a "
                                 "count of at least 1") from None
    if ":" not in spec:
        return name, _finite(text, values)
    _finite(text, [first, last])
    if n > MAX_RUNS:  # before the values are made
        raise ConfigurationError(f"--vary {text!r}: {n:,} values are refused: a sweep takes at most {MAX_RUNS:,} "
                                 "runs")
    with np.errstate(over="ignore", invalid="ignore"):  # a span beyond the doubles' range: refused just below
        values = np.linspace(first, last, n).tolist()
    return name, _finite(text, values, f"the span from {first!r} to {last!r} overflows")


def _finite(text: str, values: list[float], why: str = "") -> list[float]:
    """``values``, refused (naming ``--vary text`` and the first one) unless every one is finite."""
    bad = next((v for v in values if not math.isfinite(v)), None)
    if bad is not None:
        reason = f" ({why})" if why else ""
        raise ConfigurationError(f"--vary {text!r}: value {bad!r} is refused{reason}: the values must be finite")
    return values


def seeds_from(master: int, n: int) -> list[int]:
    """``n`` noise seeds derived from ``master``, the same for the same master seed (numpy's SeedSequence).
    Both are refused unless >= 0."""
    for name, value in (("seeds", n), ("seed", master)):
        if value < 0:
            raise ConfigurationError(f"{name} = {value} is refused: it must be >= 0")
    _check_runs(n)  # before the seeds are made
    states = np.random.SeedSequence(master).generate_state(n, dtype=np.uint64)
    return [int(s % _SEED_LIMIT) for s in states]


def grid(vary: Mapping[str, Sequence[object]], seeds: Sequence[int] = ()) -> list[Run]:
    """Every combination of ``vary``'s values (a full grid, the first name varying slowest), each with every
    noise seed of ``seeds``, or once with the experiment's own noise if there are none."""
    names = list(vary)
    noise = list(seeds) or [None]
    runs = []
    for values in itertools.product(*(vary[n] for n in names)):
        for s in noise:
            point = {parameter: value for name, value in zip(names, values) for parameter in name.split("+")}
            if s is not None:
                point[SEED_PARAMETER] = s
            runs.append(Run(len(runs), point, s, dict(zip(names, values))))
    return runs


# -- one run, on a worker ---------------------------------------------------------------

@dataclass(frozen=True)
class Job:
    """What every run of a sweep shares: the system, the experiment and what to measure."""

    system: str
    experiment: str
    overrides: dict[str, object] = field(default_factory=dict)
    options: RunOptions = RunOptions(progress=False)
    metrics: dict[str, Metric] = field(default_factory=dict)
    series: str | None = None  # a folder for each run's full time series


class _WorkerSystem:
    """A worker's system: the archive unpacked and its FMUs instantiated once, reset between runs."""

    def __init__(self, job: Job) -> None:
        # the sweep warned, once, before the runs, of an archive's Python
        self.loaded = LoadedSystem(job.system, job.experiment, log=lambda *message: None, running=False)
        # Closed by `close`, or else when the worker process exits (multiprocessing runs these finalizers, not
        # atexit, in a forked worker): the unpacked archive and the FMUs' folders are removed either way.
        self.close = multiprocessing.util.Finalize(self, self.loaded.close, exitpriority=0)

    def run(self, job: Job, run: Run) -> Result:
        return self.loaded.run(job.options, {**job.overrides, **run.values})


_WORKER = threading.local()


def _worker_system(job: Job) -> _WorkerSystem:
    """This thread's loaded system for ``job`` (one per worker thread: FMU instances are not shared)."""
    key = (job.system, job.experiment)
    cache = getattr(_WORKER, "systems", None)
    if cache is None:
        cache = _WORKER.systems = {}
    if key not in cache:
        cache[key] = _WorkerSystem(job)
    return cache[key]


def _identity(run: Run) -> dict[str, object]:
    """The columns that say which run a row is: its index, its varied values and its seed."""
    return {"run": run.index, **run.varied, SEED_COLUMN: run.seed}


def _forget(job: Job) -> None:
    """Close this thread's loaded system for ``job``: after a failure its FMUs are loaded anew."""
    loaded = getattr(_WORKER, "systems", {}).pop((job.system, job.experiment), None)
    if loaded is not None:
        loaded.close()


def run_one(job: Job, run: Run) -> dict[str, object]:
    """One run as a row: its values, seed, status (ok, diverged or error), message, wall time and metrics."""
    row = _identity(run)
    started = time.perf_counter()
    result, status, message = None, "ok", ""
    try:
        result = _worker_system(job).run(job, run)
    except SimulationError as error:
        status, message = ("diverged" if isinstance(error, Diverged) else "error"), str(error)
        _forget(job)  # an FMU that failed may not reset
    except Exception as error:  # any failure is a row, never the end of the sweep
        status, message = "error", f"{type(error).__name__}: {error}"
        _forget(job)
    for name, metric in job.metrics.items():
        try:
            row[name] = float(metric(result)) if result is not None else math.nan
        except Exception as error:
            row[name] = math.nan
            status, message = "error", message or f"metric {name}: {type(error).__name__}: {error}"
    if result is not None and job.series is not None:
        result.write(Path(job.series) / f"run-{run.index:05d}.csv.gz")
    row.update(status=status, message=message, wall_time=time.perf_counter() - started)
    return row


# -- shipping the system to a Dask cluster ------------------------------------------------

def _materialised(archive: bytes, digest: str, suffix: str) -> str:
    """The archive as a file on this worker, written once per worker process, in a `scratch_folder` (removed
    when the process exits, or by a later one if it is killed)."""
    if digest not in _SHIPPED:
        folder = scratch_folder("quadcosim-sweep")
        multiprocessing.util.Finalize(None, shutil.rmtree, args=(folder,), kwargs={"ignore_errors": True},
                                      exitpriority=0)
        with replacing(folder / f"{digest}{suffix}") as temporary:
            temporary.write_bytes(archive)
        _SHIPPED[digest] = str(folder / f"{digest}{suffix}")
    return _SHIPPED[digest]


#: The archives this worker process was shipped, by digest.
_SHIPPED: dict[str, str] = {}


def _run_shipped(job: Job, runs: list[Run], archive: bytes, digest: str) -> list[dict[str, object]]:
    """`run_one` on a Dask worker for a batch of runs, with the archive it was shipped (once per worker,
    by ``Client.scatter``)."""
    local = Job(**{**job.__dict__, "system": _materialised(archive, digest, Path(job.system).suffix)})
    return [run_one(local, run) for run in runs]


# -- the sweep --------------------------------------------------------------------------

@dataclass
class Outcome:
    """The rows computed, in run order, and, if the sweep was stopped, the interruption."""

    rows: list[dict[str, object]]
    total: int
    interrupted: KeyboardInterrupt | None = None


#: How the message of a run lost with its worker (or the scheduler) begins.
LOST = "the worker failed: "


def _lost(run: Run, error: BaseException) -> dict[str, object]:
    """The row of a run whose worker failed (a crashed process, a lost Dask worker or scheduler)."""
    return {**_identity(run), "status": "error", "message": f"{LOST}{type(error).__name__}: {error}",
            "wall_time": math.nan}


def _local(job: Job, runs: list[Run], workers: int) -> Iterator[dict[str, object]]:
    """Rows as the runs finish, from a pool of ``workers`` processes.

    A worker process that dies takes its pool with it: the runs in flight then are rows with the
    error, and the others go on in a new pool.
    """
    pool = ProcessPoolExecutor(max_workers=workers)
    pending: dict[Future, Run] = {}
    queue = iter(runs)
    try:
        while True:
            for run in itertools.islice(queue, max(0, workers * _IN_FLIGHT_PER_WORKER - len(pending))):
                pending[pool.submit(run_one, job, run)] = run
            if not pending:
                return
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            broken = False
            for future in done:
                run = pending.pop(future)
                try:
                    yield future.result()
                except Exception as error:
                    broken = broken or isinstance(error, BrokenProcessPool)
                    yield _lost(run, error)
            if broken:
                for run in pending.values():
                    yield _lost(run, BrokenProcessPool("a worker process of the pool died"))
                pending.clear()
                pool.shutdown(wait=False, cancel_futures=True)
                pool = ProcessPoolExecutor(max_workers=workers)
    finally:
        for future in pending:
            future.cancel()
        # at the end, wait for the workers to exit (and remove what they unpacked); if stopped, do not
        pool.shutdown(wait=not pending, cancel_futures=True)


def _dask(job: Job, runs: list[Run], scheduler: str) -> Iterator[dict[str, object]]:
    """Rows as the runs finish on the dask.distributed cluster at ``scheduler``."""
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise ConfigurationError("--scheduler needs dask.distributed: pip install 'dask[distributed]' (the extra "
                                 "[sweep] of quadcosim)") from None
    archive = Path(job.system).read_bytes()
    digest = hashlib.sha1(archive).hexdigest()[:16]
    with _quiet_distributed():
        try:
            client = Client(scheduler, timeout=30)
        except (OSError, ValueError, TypeError) as error:
            raise ConfigurationError(f"cannot reach the Dask scheduler at {scheduler}: {error}") from None
        try:
            shipped = client.scatter(archive, broadcast=True)
            # batches of runs, a few per worker thread: one task per run would cost the scheduler more than a run
            size = max(1, len(runs) // (_BATCHES_PER_THREAD * max(1, sum(client.nthreads().values()))))
            batches = [runs[i:i + size] for i in range(0, len(runs), size)]
            futures = {client.submit(_run_shipped, job, batch, shipped, digest, pure=False): batch
                       for batch in batches}
            try:
                for future in as_completed(futures):
                    try:
                        rows = future.result()
                    except Exception as error:  # a worker or the scheduler lost: its runs are rows with the error
                        rows = [_lost(run, error) for run in futures[future]]
                    yield from rows
            except BaseException:
                client.cancel(list(futures))
                raise
        finally:
            client.close()


@contextmanager
def _quiet_distributed() -> Iterator[None]:
    """distributed's loggers above CRITICAL while the sweep runs, as they were after: a lost scheduler or worker
    is a row per run and a line at the end, not pages of its tracebacks."""
    loggers = [logging.getLogger(name) for name in list(logging.root.manager.loggerDict)
               if name == "distributed" or name.startswith("distributed.")]
    levels = [logger.level for logger in loggers]
    for logger in loggers:
        logger.setLevel(logging.CRITICAL + 1)
    try:
        yield
    finally:
        for logger, level in zip(loggers, levels):
            logger.setLevel(level)


def execute(job: Job, runs: list[Run], workers: int | None = None, scheduler: str | None = None,
            progress: bool | None = None) -> Outcome:
    """Run ``runs`` and collect their rows; a Ctrl-C (or SIGTERM, through the CLI) keeps the rows done."""
    if scheduler is not None:
        rows = _dask(job, runs, scheduler)
    else:
        rows = _local(job, runs, workers or os.cpu_count() or 1)
    bar = _bar(len(runs), progress)
    outcome = Outcome([], len(runs))
    try:
        for row in rows:
            outcome.rows.append(row)
            if bar is not None:
                bar.update(1)
    except KeyboardInterrupt as interrupt:
        outcome.interrupted = interrupt
    finally:
        if bar is not None:
            bar.close()
    outcome.rows.sort(key=lambda r: r["run"])
    return outcome


def _bar(total: int, progress: bool | None) -> object | None:
    """A progress bar of runs, with runs/s and the time left (tqdm), where asked or on a terminal; by default
    off a terminal, a line now and then (`ProgressLines`)."""
    if progress is None and not on_a_terminal():
        return ProgressLines(total, "sweep", "runs")
    if progress is False:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="run", desc="sweep", file=sys.stderr)


def chosen_metrics(metrics: Iterable[str | Metric] | None) -> dict[str, Metric]:
    """Metrics by name: the built-in ones of `METRICS` by their names, and functions of your own by theirs."""
    if metrics is None:
        return dict(METRICS)
    chosen = {}
    for metric in metrics:
        if callable(metric):
            chosen[getattr(metric, "__name__", repr(metric))] = metric
        elif metric in METRICS:
            chosen[metric] = METRICS[metric]
        else:
            raise ConfigurationError(f"unknown metric {metric!r}{suggest(metric, METRICS)}; the metrics are "
                                     f"{', '.join(METRICS)}")
    return chosen


def sweep(experiment: str, vary: Mapping[str, Sequence[object]] | None = None, seeds: int | Sequence[int] = 0,
          setting: Setting = PUBLISHED, workers: int | str | None = None,
          metrics: Iterable[str | Metric] | None = None, out: Path | str | None = None,
          keep_series: bool = False):  # noqa: ANN201 - a pandas DataFrame
    """Run ``experiment`` over a grid of parameter values and noise seeds; one row per run.

    Parameters
    ----------
    experiment : str
        An experiment of the system (e.g. ``"fig7-force-k09"``).
    vary : mapping, optional
        ``{"component.parameter": values}``, combined as a full grid; a key
        ``"a.p+b.q"`` sets both parameters to each value.
    seeds : int or sequence of int
        Repeat every grid point with these noise seeds (``plant.seed``), or with that many derived
        from the master seed 0 (`seeds_from` derives them from another); with 0 (or none), each point
        runs once with the experiment's own noise.
    setting : Setting
        What every run shares (`quadcosim.orchestrator.experiments.Setting`): its `RunOptions
        <quadcosim.orchestrator.engine.options.RunOptions>` (the time grid, the co-simulation's
        algorithm and loop, the bound; ``file_format`` is the table's, csv or parquet; ``progress``
        is the sweep's, of runs), the values set in every run, and the system: ``setting.system``,
        or the built archive of its vehicle, native with ``setting.native``.
    workers : int or str, optional
        Processes of the local pool (default: the cores); or the address of a dask.distributed
        scheduler (``tcp://host:8786``) to run on instead.
    metrics : iterable, optional
        Names of `quadcosim.orchestrator.metrics.METRICS` and functions ``f(result) -> float``
        (default: every built-in metric); a function of your own must be importable by the workers
        (defined in a module, not a lambda) for the local pool, which pickles it.
    out : path, optional
        A folder for ``sweep.csv`` (or ``.parquet``) and ``sweep.png``; nothing is written without it.
    keep_series : bool
        Also write every run's full time series, ``out/series/run-NNNNN.csv.gz``.

    Returns
    -------
    pandas.DataFrame
        One row per run, in grid order: ``run``, the varied parameters, ``seed``, the metrics,
        ``status`` (ok, diverged or error), ``message`` and ``wall_time`` [s].

    Raises
    ------
    SweepInterrupted
        On Ctrl-C: its ``frame`` holds the rows done, with ``frame.attrs["incomplete"]`` saying so,
        and they are written to ``out`` first.
    """
    import pandas as pd  # optional: the extra [sweep]

    vary, options, overrides = dict(vary or {}), setting.options, setting.overrides
    noise = seeds_from(0, seeds) if isinstance(seeds, int) else [int(s) for s in seeds]
    local, scheduler = _where(workers)
    if options.file_format not in TABLE_FORMATS:
        raise ConfigurationError(f"unknown format {options.file_format!r}; the formats are "
                                 f"{', '.join(TABLE_FORMATS)}")
    if options.interface != "cs":
        raise ConfigurationError("a sweep co-simulates: the continuous-time master (interface 'me') runs one "
                                 "experiment at a time")
    varied = _check_grid(vary, noise, overrides)
    if scheduler is not None and setting.system is not None and Path(setting.system).suffix != ".ssp":
        raise ConfigurationError(f"--system {setting.system}: a sweep on a Dask cluster ships an .ssp archive to "
                                 "its workers, whole; give an archive, not an SSD")
    if out is not None:
        _check_out(Path(out))
    system = Path(setting.built_system(experiment))
    runs = grid(vary, noise)
    chosen = chosen_metrics(metrics)
    units = _check_names(system, experiment, [*varied, *overrides, *([SEED_PARAMETER] if noise else [])])
    out = Path(out) if out is not None else None
    series = None
    if keep_series:
        if out is None:
            raise ConfigurationError("keep_series writes under out: give out too")
        series = out / "series"
        series.mkdir(parents=True, exist_ok=True)
    job = Job(str(system), experiment, dict(overrides), replace(options, progress=False), chosen,
              str(series) if series else None)
    outcome = execute(job, runs, local, scheduler, options.progress)
    columns = ["run", *vary, SEED_COLUMN, *chosen, "status", "message", "wall_time"]
    frame = pd.DataFrame(outcome.rows, columns=columns)
    lost = sum(str(row.get("message", "")).startswith(LOST) for row in outcome.rows)
    if outcome.interrupted is not None:
        frame.attrs["incomplete"] = f"interrupted after {len(outcome.rows)} of {outcome.total} runs"
    elif lost:  # rows of errors that are no run's: the sweep says it is incomplete, and the command fails
        frame.attrs["incomplete"] = f"{lost} of {outcome.total} runs were lost with their worker or the scheduler"
    if out is not None:
        write_table(frame, out / f"sweep.{options.file_format}")
        from . import figures  # matplotlib, loaded only to draw

        units.update({name: unit for name, unit in METRIC_UNITS.items() if name in chosen})
        units.update({name: units[name.split("+")[0]] for name in vary})  # joined names share a unit
        figures.sweep_figure(frame, list(vary), list(chosen), bool(noise), out / "sweep.png", units)
    if outcome.interrupted is not None:
        raise SweepInterrupted(frame.attrs["incomplete"], frame) from outcome.interrupted
    return frame


#: The most runs one sweep takes: its grid is made before the first run.
MAX_RUNS = 1_000_000


def _check_grid(vary: Mapping[str, Sequence[object]], seeds: Sequence[int],
                overrides: Mapping[str, object]) -> list[str]:
    """Refuse, before anything is made, a grid that no run could honour or that is too large; return the
    parameters varied (a joined name's each)."""
    bad = [s for s in seeds if not 0 <= s <= _SEED_LIMIT]
    if bad:
        raise ConfigurationError(f"noise seed {bad[0]} is refused: it must be from 0 to {_SEED_LIMIT}")
    varied, by = [], {}
    for name in vary:
        for parameter in name.split("+"):
            if parameter in by:
                raise ConfigurationError(f"parameter {parameter} is varied twice, by --vary {by[parameter]} and "
                                         f"--vary {name}")
            by[parameter] = name
            varied.append(parameter)
    both = next((p for p in varied if p in overrides), None)
    if both is not None:
        raise ConfigurationError(f"parameter {both} is varied (--vary {by[both]}) and set (--set {both}="
                                 f"{overrides[both]}): give one of them")
    if seeds and (SEED_PARAMETER in by or SEED_PARAMETER in overrides):
        raise ConfigurationError(f"{SEED_PARAMETER} is given (by --vary or --set) and derived by --seeds "
                                 f"{len(seeds)}: give one of them")
    _check_runs(math.prod(len(values) for values in vary.values()) * max(len(seeds), 1))
    return varied


def _check_runs(runs: int) -> None:
    """Refuse a sweep of more than `MAX_RUNS` runs."""
    if runs > MAX_RUNS:
        raise ConfigurationError(f"a sweep of {runs:,} runs is refused: at most {MAX_RUNS:,}; use fewer values or "
                                 "seeds, or split it into sweeps with --set")


def _where(workers: int | str | None) -> tuple[int | None, str | None]:
    """``workers`` as (local processes, scheduler address): one of them, or neither (the cores)."""
    if isinstance(workers, str):
        return None, scheduler_address(workers)
    if workers is not None and workers < 1:
        raise ConfigurationError(f"workers = {workers} is refused: it must be >= 1")
    return workers, None


def scheduler_address(address: str) -> str:
    """A dask.distributed scheduler's address as ``tcp://host:port`` (``host:port`` alone means TCP); refuse
    any other."""
    scheme, sep, rest = address.partition("://")
    if not sep:
        scheme, rest = "tcp", address
    host, _, port = rest.rpartition(":")
    if scheme != "tcp" or not host or not port.isdigit():
        raise ConfigurationError(f"--scheduler {address!r} is refused: give tcp://HOST:PORT or HOST:PORT (tls:// "
                                 "and ucx:// need a configuration quadcosim does not make)")
    return f"tcp://{rest}"


def _check_out(out: Path) -> None:
    """Refuse an ``out`` that already holds a sweep: its series and table would mix with this one's."""
    held = [p.name for p in (out / f"sweep.{f}" for f in TABLE_FORMATS) if p.exists()]
    held += ["series/"] if (out / "series").exists() else []
    if held:
        raise ConfigurationError(f"--out {out} already holds a sweep ({', '.join(held)}): give another folder, or "
                                 "remove it first")


def _check_names(system: Path, experiment: str, keys: Sequence[str]) -> dict[str, str]:
    """Refuse, before any run, an unknown experiment, component or parameter; return the units of ``keys``
    (``""`` where the FMU declares none)."""
    with load(system, experiment) as loaded:
        variables = {component: model_description_of(component, spec).modelVariables
                     for component, spec in loaded.structure.components.items()}
    checked = names.check(keys, names.kinds_of(variables))
    units = {f"{c}.{v.name}": v.unit or "" for c, vs in variables.items() for v in vs}
    return {f"{c}.{p}": units[f"{c}.{p}"] for c, p in checked}


def write_table(frame: object, path: Path) -> Path:
    """Write a sweep's table whole or not at all; an incomplete one says so (a ``#`` line, or
    ``attrs["incomplete"]`` in the parquet file's pandas metadata)."""
    note = frame.attrs.get("incomplete")
    path.parent.mkdir(parents=True, exist_ok=True)
    suffix = path.suffix.lstrip(".")
    if suffix not in TABLE_FORMATS:
        raise ConfigurationError(f"unknown format {suffix!r}; the formats are {', '.join(TABLE_FORMATS)}")
    with replacing(path) as temporary:
        if suffix == "parquet":
            frame.to_parquet(temporary)
        else:
            with open(temporary, "w", newline="") as file:
                if note:
                    file.write(f"# incomplete sweep: {note}\n")
                frame.to_csv(file, index=False)
    return path

