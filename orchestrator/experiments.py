"""The report's experiments: running them, naming their results, and what they show."""

from __future__ import annotations

import hashlib
import math
import sys
import warnings
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from ..atomic import replacing
from ..fmus import PLANTS
from . import catalogue, metrics
from .builds import ensure_built
from .errors import ConfigurationError, SimulationError
from .loading import load
from .master import (
    DIVERGENCE_BOUND,
    simulate,
)
from .options import (
    DEFAULT_ALGORITHM,
    FORMATS,
    PAPER_OUTPUT_INTERVAL,
)
from .result import Result


def result_name(experiment: str | Path, overrides: Mapping[str, object] | None = None,
                step_size: float | None = None, plant: str = "linear", algorithm: str = DEFAULT_ALGORITHM,
                stop_time: float | None = None, native: bool = False, system: Path | str | None = None,
                interface: str = "cs", method: str | None = None) -> str:
    """The name of a run's CSV and figure: the experiment's, plus what the run changed (`changes`).

    ``fig8-circle-force`` for the experiment as published;
    ``fig8-circle-force--admittance.Kx=2,step=0.002`` with ``--set`` and ``--step``,
    so that a changed run never replaces the published one.
    """
    return Path(experiment).stem + changes(overrides, step_size, plant, algorithm, stop_time, native, system,
                                           interface, method)


def changes(overrides: Mapping[str, object] | None = None, step_size: float | None = None, plant: str = "linear",
            algorithm: str = DEFAULT_ALGORITHM, stop_time: float | None = None, native: bool = False,
            system: Path | str | None = None, interface: str = "cs", method: str | None = None) -> str:
    """``""`` for the published run; else ``--`` and what differs from it (`differences`).
    A long summary becomes its digest."""
    listed = differences(overrides, step_size, plant, algorithm, stop_time, native, system, interface, method)
    if not listed:
        return ""
    summary = ",".join(listed).replace("/", "_")
    if len(summary) > 60:
        summary = hashlib.sha1(summary.encode()).hexdigest()[:10]
    return f"--{summary}"


def differences(overrides: Mapping[str, object] | None = None, step_size: float | None = None,
                plant: str = "linear", algorithm: str = DEFAULT_ALGORITHM, stop_time: float | None = None,
                native: bool = False, system: Path | str | None = None, interface: str = "cs",
                method: str | None = None) -> list[str]:
    """What a run changes from the published one: the values set, the step, the stop time, the vehicle,
    the native FMUs, the algorithm, the system run, the interface and its integration method, each as
    ``name=value``."""
    if system is not None:  # an unpacked archive's SSD is known by its folder
        system = Path(system).parent.name if Path(system).stem == "SystemStructure" else Path(system).stem
    listed = [f"{key}={value}" for key, value in (overrides or {}).items()]
    listed += [f"step={step_size!r}"] if step_size is not None else []
    listed += [f"stop={stop_time!r}"] if stop_time is not None else []
    listed += [f"plant={plant}"] if plant != "linear" else []
    listed += ["native"] if native else []
    listed += [f"algorithm={algorithm}"] if algorithm != DEFAULT_ALGORITHM else []
    listed += [f"system={system}"] if system is not None else []
    listed += [f"interface={interface}"] if interface != "cs" else []
    listed += [f"method={method}"] if method is not None else []
    return listed


def run_experiment(experiment: str | Path, out: Path | str = Path("results"), system: Path | str | None = None,
                   stop_time: float | None = None, step_size: float | None = None,
                   overrides: Mapping[str, object] | None = None, progress: bool | None = None,
                   bound: float = DIVERGENCE_BOUND, native: bool = False, plant: str = "linear",
                   name: str | None = None, allow_external_fmus: bool = False,
                   output_interval: float | None = None, outputs: Sequence[str] | None = None,
                   file_format: str = "csv", algorithm: str = DEFAULT_ALGORITHM,
                   draw: bool = True, interface: str = "cs", method: str | None = None) -> tuple[Result, list[Path]]:
    """Run one experiment and write ``out/<name>.<file_format>`` and, with ``draw``, ``out/<name>.png``
    (``name``: `result_name`).

    ``experiment`` is an experiment name or an SSV file; ``system`` an ``.ssp`` or SSD
    (by default the archive of vehicle ``plant``, of the native FMUs with ``native``
    or ``interface="me"``, that `ensure_built` keeps, built if needed).  ``interface="me"``
    runs it under the continuous-time master (`simulate`'s ``interface``), with its default
    integration method or ``method``.
    The file holds every point, or every ``output_interval`` seconds (a
    multiple of the step), and every output or those matching the glob
    patterns ``outputs``; the figure and the returned result hold everything.
    If the run stops early, the points computed are still written before the
    error is raised.
    """
    if file_format not in FORMATS:
        raise ConfigurationError(f"unknown format {file_format!r}; the formats are {', '.join(FORMATS)}")
    changed = differences(overrides, step_size, plant, algorithm, stop_time, native, system, interface, method)
    name = name or result_name(experiment, overrides, step_size, plant, algorithm, stop_time, native, system,
                               interface, method)
    out = Path(out)
    data = out / f"{name}.{file_format}"
    if system is None:
        system = ensure_built(plant=plant, native=native or interface == "me", progress=progress)
    every = 1
    if output_interval is not None:  # refused before the run; after it, no computed point is thrown away
        step = step_size
        if step is None:  # the system's own
            with load(system, None, allow_external_fmus=allow_external_fmus, running=False) as loaded:
                step = loaded.structure.step_size
        every = _steps_per_output(output_interval, step)

    def written(result: Result) -> Result:
        return (result.select(outputs) if outputs else result).every(every)

    try:
        result = simulate(system, experiment, stop_time=stop_time, step_size=step_size, overrides=overrides,
                          progress=progress, bound=bound, allow_external_fmus=allow_external_fmus, label=f"{name} ",
                          algorithm=algorithm, interface=interface,
                          integration=None if method is None else {"method": method})
    except SimulationError as error:
        written(error.result).write(data)
        # the figure of what was computed replaces an earlier run's, which would not match the file
        drawn = draw and len(error.result) > 1 and figure(error.result, f"{title_of(experiment, changed)} "
                                                                        "(incomplete)", out / f"{name}.png")
        if draw and not drawn:
            (out / f"{name}.png").unlink(missing_ok=True)
        raise
    if not draw:
        return result, [written(result).write(data)]
    # The CSV is formatted in C without the GIL, so the figure is drawn meanwhile.
    with ThreadPoolExecutor(max_workers=1) as pool:
        file = pool.submit(written(result).write, data)
        png = figure(result, title_of(experiment, changed), out / f"{name}.png")
        return result, [file.result(), *([png] if png else [])]


def _steps_per_output(interval: float, step: float) -> int:
    """The output interval in steps; refused unless it is a whole number of steps of the run."""
    k = round(interval / step) if math.isfinite(interval) and interval > 0 else 0
    if k < 1 or abs(k * step - interval) > 1e-9 * interval:
        raise ConfigurationError(f"output interval {interval!r} is refused: it must be a whole number of steps "
                                 f"of {step!r} s")
    return k


def push_start(result: Result) -> float | None:
    """The first time the human pushes, if ever (`metrics.push_window`)."""
    window = metrics.push_window(result)
    return window[0] if window is not None else None


#: The signals each figure draws: of the components of Fig. 2, by their names.
PATH_SIGNALS = tuple(f"{c}.{v}" for c, names in (("plant", "xyz"), ("admittance", ("xr", "yr", "zr"))) for v in names)
INTERACTION_SIGNALS = (*(f"plant.{v}" for v in "xy"), "admittance.xr", "admittance.yr", "trajectory.xd",
                       "trajectory.yd", *(f"{c}.F{v}" for c in ("human", "estimator") for v in "xyz"))


class FigureWarning(UserWarning):
    """A run's figure is not drawn: the system lacks a signal it draws."""


def figure(result: Result, title: str, out: Path) -> Path | None:
    """The report-style figure for a run: interaction plots if the human pushes, else the 3-D path; None, with a
    `FigureWarning`, for a system that lacks a signal the figure draws (its data file is written all the same)."""
    from . import figures  # matplotlib, loaded only to draw

    present = set(result.names)
    pushed = {f"human.F{v}" for v in "xyz"} <= present and push_start(result) is not None
    missing = [name for name in (INTERACTION_SIGNALS if pushed else PATH_SIGNALS) if name not in present]
    if missing:
        warnings.warn(f"no figure: it draws the components of Fig. 2 by their names (plant, admittance, trajectory, "
                      f"human, estimator), and this system has no {', '.join(missing)}", FigureWarning, stacklevel=2)
        return None
    if not pushed:
        return figures.path_figure(result, title, out)
    return figures.interaction_figure(result, title, out)


def title_of(experiment: str | Path, changed: Sequence[str] = ()) -> str:
    """An experiment's description and, on a line of its own, what the run ``changed`` (`differences`)
    from it, so that the description is read as the published run's."""
    stem = Path(experiment).stem
    title = catalogue.experiments().get(stem, stem)
    if changed:
        title += "\nchanged from it: " + ", ".join(changed)
    return title


#: The experiment whose moving X_d shows the two forms of the admittance.
CIRCLE = "fig8-circle-force"
#: What `paper` overlays of the two vehicles.
OVERLAID = ("fig7-force-k09", CIRCLE)


def paper(out: Path | str = Path("results"), progress: bool | None = None, native: bool = False,
          plant: str = "linear", output_interval: float | None = PAPER_OUTPUT_INTERVAL) -> str:
    """Run all five experiments, write their figures, Fig. 5 and the summary; return the summary.

    With ``native``, the experiments run with the native FMUs; ``plant`` is the
    vehicle of `PLANTS` the figures show.  The files of either are named with
    it (`changes`: ``fig7-force-k09--native.csv``, ``summary--plant=nonlinear.txt``),
    so that they never replace the published ones.  Beyond the report's figures, Fig. 8
    runs again with ``admittance.track_desired_motion`` (eq. 15), and every
    experiment with the other vehicle, for the comparisons of the summary.
    The CSVs hold a point every ``output_interval`` seconds (None: every step);
    the figures and the summary are computed from every step.
    """
    from . import figures  # matplotlib, loaded only to draw
    from .reference import default_parameters  # scipy, for Fig. 5's filter

    out = Path(out)
    listed = catalogue.experiments()
    system = {vehicle: ensure_built(plant=vehicle, native=native, progress=progress) for vehicle in PLANTS}

    suffix = changes(plant=plant, native=native)  # the published runs' names are the linear pythonfmu loop's
    other = next(p for p in PLANTS if p != plant)
    total = 2 * len(listed) + 1  # each experiment with both vehicles, and Fig. 8's second form
    stages = iter(range(1, total + 1))

    def stage(what: str) -> None:
        """A line per run, so that a paper off a terminal is seen to go on."""
        if progress is not False:
            print(f"quadcosim: paper: {what} ({next(stages)} of {total})", file=sys.stderr, flush=True)

    runs, rows, stopped = {}, [], []
    for name in listed:
        stage(name)
        try:
            runs[name], _ = run_experiment(name, out, system[plant], progress=progress, plant=plant, native=native,
                                           name=name + suffix, output_interval=output_interval)
        except SimulationError as error:  # its CSV and figure are written, marked incomplete
            if error.signal is not None:  # interrupted: stop here
                raise
            runs[name] = error.result
            stopped.append(f"{name} stopped early: {error}")
        rows.append(figures.summarize(name, runs[name], push_start(runs[name])))
    figures.poles_figure(default_parameters("estimator"), out / "fig5-estimator-poles.png")

    tracking_set = {"admittance.track_desired_motion": True}
    stage(f"{CIRCLE} with track_desired_motion")
    tracking, _ = run_experiment(CIRCLE, out, system[plant], overrides=tracking_set, progress=progress,
                                 plant=plant, native=native, name=f"{CIRCLE}-tracking{suffix}",
                                 output_interval=output_interval)
    forms = {"eq. (16), as published": runs[CIRCLE], "eq. (15), track_desired_motion": tracking}
    figures.forms_figure(forms, out / f"{CIRCLE}-forms{suffix}.png")

    compared, ended = [], []
    for name in listed:
        stage(f"{name}, {other} vehicle")
        try:
            result = simulate(system[other], name, progress=progress, label=f"{name}, {other} vehicle ")
        except SimulationError as error:  # a vehicle outside the linear regime may diverge: that is a finding
            if error.signal is not None:
                raise
            result = error.result
            ended.append(f"{name}, {other} vehicle: {error}")
        compared.append(figures.compare_vehicles(name, {plant: runs[name], other: result}))
        if name in OVERLAID:
            figures.vehicles_figure({plant: runs[name], other: result}, title_of(name, differences(native=native)),
                                    out / f"{name}-{plant}-{other}{suffix}.png")

    summary = "\n\n".join([
        "\n".join([figures.format_table(figures.SUMMARY_COLUMNS, rows), *stopped]),
        "Fig. 8 with the two forms of the admittance, before and after the push:\n"
        + figures.format_table(figures.CIRCLE_COLUMNS,
                               [figures.circle_summary(form, r, push_start(r)) for form, r in forms.items()])
        + "\n" + figures.CIRCLE_NOTE,
        f"The {plant} vehicle against the {other} one (the largest |difference| over the run, the peak tilt "
        "of each):\n"
        + "\n".join([figures.format_table(figures.vehicle_columns(plant, other), compared), *ended]),
    ])
    with replacing(out / f"summary{suffix}.txt") as temporary:
        temporary.write_text(summary + "\n")
    return summary
