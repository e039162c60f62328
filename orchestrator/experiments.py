"""The report's experiments: running them by name, naming their results, and what they show.

The engine (`quadcosim.orchestrator.engine`) runs any SSP system; here an
experiment's name becomes the archive the study builds (`builds.ensure_built`)
and one of its parameter sets, and a run's `Setting` becomes its file's name.
"""

from __future__ import annotations

import hashlib
import sys
import warnings
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from pathlib import Path

from ..atomic import replacing
from ..fmus import PLANTS
from . import catalogue, metrics
from .builds import archive_name, ensure_built
from .choices import DEFAULT_NATIVE_BUILD, PAPER_OUTPUT_INTERVAL
from .engine import simulation
from .engine.component import LogSink
from .engine.errors import ConfigurationError, InterfaceError, SimulationError
from .engine.grid import steps_per_output
from .engine.options import DEFAULT_ALGORITHM, DIVERGENCE_BOUND, RunOptions
from .engine.result import Result
from .engine.structure import read_ssv


@dataclass(frozen=True)
class Setting:
    """A study run: the engine's `RunOptions`, the values set, and the system it runs in.

    ``system`` is an ``.ssp`` or SSD; without it, the archive of vehicle ``plant`` that
    `ensure_built` keeps, of the native FMUs with ``native`` or with ``options.interface == "me"``.
    """

    options: RunOptions = RunOptions()
    overrides: Mapping[str, object] = field(default_factory=dict)
    plant: str = "linear"
    native: bool = False
    system: Path | str | None = None

    def __post_init__(self) -> None:
        if self.plant not in PLANTS:
            raise ConfigurationError(f"unknown vehicle {self.plant!r}; the vehicles are {', '.join(PLANTS)}")
        object.__setattr__(self, "overrides", dict(self.overrides))

    def built_system(self, experiment: str | Path | None = None) -> Path | str:
        """The system run: ``system``, or the cached build it names.  Before that build, ``experiment`` is
        refused unless it is an SSV or one of the shipped experiments, which the build's archives hold (a
        ``system`` given has experiments of its own, checked when it is read)."""
        if self.system is not None:
            return self.system
        if experiment is not None and Path(experiment).suffix != ".ssv":
            catalogue.check(str(experiment))
        return ensure_built(plant=self.plant, native=self.native or self.options.interface == "me",
                            progress=self.options.progress)


#: The setting of a run that changes nothing: the published experiment.
PUBLISHED = Setting()


def simulate(system: Path | str, parameter_set: Path | str | None = None, stop_time: float | None = None,
             step_size: float | None = None, overrides: Mapping[str, object] | None = None,
             start_time: float | None = None, bound: float = DIVERGENCE_BOUND,
             progress: bool | None = None, log: LogSink | None = None,
             fmu_dir: Path | str | None = None, loop: str | None = None,
             allow_external_fmus: bool = False, label: str | None = None,
             algorithm: str = DEFAULT_ALGORITHM, native: bool = False, plant: str = "linear",
             interface: str = "cs", integration: Mapping[str, object] | None = None) -> Result:
    """Co-simulate an SSP system, or one of the shipped experiments; or integrate it as one ODE of Model Exchange
    FMUs.

    The keywords are those of `RunOptions <quadcosim.orchestrator.engine.options.RunOptions>`, which
    they make, and of the engine's `simulate <quadcosim.orchestrator.engine.simulation.simulate>`,
    which runs it.

    Parameters
    ----------
    system : path or str
        An ``.ssp`` archive or an SSD file; or the name of a shipped experiment
        (``"fig7-force-k09"``, see ``quadcosim list``), run in the archive that ``quadcosim run``
        builds once in the user's cache (``quadcosim.orchestrator.builds.ensure_built(plant=...,
        native=...)`` returns its path).
    parameter_set : path or str, optional
        An SSV, or the name of a parameter set the SSD binds or of an SSV in the archive
        (e.g. ``"fig6-force-k0"``): the experiment run instead of what the SSD binds. By default,
        what the SSD binds, every binding in document order (an archive's default experiment).
    stop_time, step_size, start_time : float, optional
        Override the SSV's and the SSD's values.
    overrides : mapping, optional
        ``{"component.parameter": value}``, applied after the parameter set.
    bound : float
        Every recorded signal must stay finite and within ±bound, or the run stops.
    progress : bool, optional
        Show a progress bar, in simulated seconds with the speed and the time left. By default, on
        a terminal (stdout and stderr) for runs of 2000 steps or more; off a terminal, a line on
        stderr every 10 s of such a run; False for neither.
    log : callable, optional
        Receives every FMU log message as (component, status, message); by default they are
        printed to stderr, prefixed with the component.
    fmu_dir : path, optional
        For an SSD outside an archive, the folder holding the FMUs (by default the SSD's component
        sources are read relative to it).
    loop : {"compiled", "python"}, optional
        The master's inner loop, by default the compiled one where quadcosim was installed with a
        C compiler; both give the same results.
    allow_external_fmus : bool
        Load an archive's components whose FMUs lie outside it.
    label : str, optional
        What the progress bar is labelled with.
    algorithm : {"ordered", "jacobi"}
        ``"ordered"``: every output of a point is of that point's inputs. ``"jacobi"``: as ecos and
        libcosim step, inputs from the outputs read after the previous step.
    native : bool
        With an experiment's name, the archive of the native FMUs.
    plant : {"linear", "nonlinear"}
        With an experiment's name, the vehicle.
    interface : {"cs", "me"}
        ``"cs"``: co-simulation at step ``step_size``. ``"me"``: the continuous-time master
        (`quadcosim.orchestrator.engine.continuous`), which integrates the FMUs' Model Exchange
        interface with scipy's ``solve_ivp`` and records at every ``step_size``; an experiment's
        name then runs the native FMUs.
    integration : mapping, optional
        With ``interface="me"``: ``method``, ``rtol`` and ``atol`` of `RunOptions
        <quadcosim.orchestrator.engine.options.RunOptions>`.

    Returns
    -------
    Result
        Every output of every FMU at every communication point.

    Raises
    ------
    SimulationError
        When the run stops early; its ``result`` holds the points computed.
    """
    integration = dict(integration or {})
    unknown = sorted(set(integration) - {"method", "rtol", "atol"})
    if unknown:
        raise ConfigurationError(f"unknown integration setting {unknown[0]!r}; the settings are method, rtol "
                                 "and atol")
    options = RunOptions(start_time=start_time, stop_time=stop_time, step_size=step_size, interface=interface,
                         algorithm=algorithm, loop=loop, bound=bound, progress=progress, label=label, **integration)
    system, parameter_set = _system_of(system, parameter_set, Setting(options, plant=plant, native=native))
    return _simulate(system, parameter_set, options, overrides, log, fmu_dir, allow_external_fmus)


def _simulate(system: Path | str, parameter_set: Path | str | None, options: RunOptions,
              overrides: Mapping[str, object] | None = None, log: LogSink | None = None,
              fmu_dir: Path | str | None = None, allow_external_fmus: bool = False) -> Result:
    """The engine's `simulate <quadcosim.orchestrator.engine.simulation.simulate>`, and where a system's FMU
    lacks Model Exchange, what the study knows: its pythonfmu FMUs are co-simulation FMUs, its native ones offer
    both."""
    try:
        return simulation.simulate(system, parameter_set, options, overrides, log, fmu_dir, allow_external_fmus)
    except InterfaceError as error:
        if error.interface != "me":
            raise
        native = DEFAULT_NATIVE_BUILD / archive_name(native=True)
        raise InterfaceError(f"{error}: quadcosim's pythonfmu FMUs are co-simulation FMUs, and its native FMUs "
                             f"offer Model Exchange too: run the native archive ('quadcosim build --native' writes "
                             f"{native}), or an experiment's name alone, which runs the native build", "me") from None


def _system_of(system: Path | str, parameter_set: Path | str | None,
               setting: Setting) -> tuple[Path | str, Path | str | None]:
    """The archive and parameter set that `simulate` runs: an experiment's name runs in the cached build (the
    native one for Model Exchange)."""
    if isinstance(system, str) and system in catalogue.names() and not Path(system).exists():
        if parameter_set is not None:
            raise ConfigurationError(f"simulate({system!r}) runs that experiment: give a parameter_set with an "
                                     "archive or an SSD instead")
        return setting.built_system(), system
    if setting.native or setting.plant != "linear":
        raise ConfigurationError("native and plant choose the built archive of an experiment's name: with an "
                                 f"archive or an SSD ({str(system)!r}) they have no meaning")
    return system, parameter_set


def result_name(experiment: str | Path, setting: Setting = PUBLISHED) -> str:
    """The name of a run's CSV and figure: the experiment's, plus what the run changed (`changes`).

    ``fig8-circle-force`` for the experiment as published;
    ``fig8-circle-force--admittance.Kx=2,step=0.002`` with ``--set`` and ``--step``,
    so that a changed run never replaces the published one.
    """
    return Path(experiment).stem + changes(setting)


def changes(setting: Setting = PUBLISHED) -> str:
    """``""`` for the published run; else ``--`` and what differs from it (`differences`).
    A long summary becomes its digest."""
    listed = differences(setting)
    if not listed:
        return ""
    summary = ",".join(listed).replace("/", "_")
    if len(summary) > 60:
        summary = hashlib.sha1(summary.encode()).hexdigest()[:10]
    return f"--{summary}"


def differences(setting: Setting = PUBLISHED) -> list[str]:
    """What a run changes from the published one: the values set, the start time, the step, the stop time, the
    vehicle, the native FMUs, the algorithm, the system run, the interface and its integration method and
    tolerances, each as ``name=value``."""
    options, system = setting.options, setting.system
    if system is not None:  # an unpacked archive's SSD is known by its folder
        system = Path(system).parent.name if Path(system).stem == "SystemStructure" else Path(system).stem
    listed = [f"{key}={value}" for key, value in setting.overrides.items()]
    listed += [f"start={options.start_time!r}"] if options.start_time is not None else []
    listed += [f"step={options.step_size!r}"] if options.step_size is not None else []
    listed += [f"stop={options.stop_time!r}"] if options.stop_time is not None else []
    listed += [f"plant={setting.plant}"] if setting.plant != "linear" else []
    listed += ["native"] if setting.native else []
    listed += [f"algorithm={options.algorithm}"] if options.algorithm != DEFAULT_ALGORITHM else []
    listed += [f"system={system}"] if system is not None else []
    listed += [f"interface={options.interface}"] if options.interface != "cs" else []
    listed += [f"method={options.method}"] if options.method is not None else []
    listed += [f"rtol={options.rtol!r}"] if options.rtol is not None else []
    listed += [f"atol={options.atol!r}"] if options.atol is not None else []
    return listed


def run_experiment(experiment: str | Path, setting: Setting = PUBLISHED, out: Path | str = Path("results"),
                   name: str | None = None, allow_external_fmus: bool = False,
                   draw: bool = True) -> tuple[Result, list[Path]]:
    """Run one experiment and write ``out/<name>.<file_format>`` and, with ``draw``, ``out/<name>.png``
    (``name``: `result_name`).

    ``experiment`` is an experiment name or an SSV file, run as ``setting`` says, in its system
    (`Setting.built_system`).  The file holds every point, or every ``options.output_interval``
    seconds (a multiple of the step), and every output or those matching the glob patterns
    ``options.outputs``; the figure and the returned result hold everything.
    If the run stops early, the points computed are still written before the
    error is raised.
    """
    options = setting.options
    changed = differences(setting)
    name = name or result_name(experiment, setting)
    out = Path(out)
    data = out / f"{name}.{options.file_format}"
    system = setting.built_system(experiment)

    def written(result: Result) -> Result:
        every = 1 if options.output_interval is None else steps_per_output(options.output_interval,
                                                                            result.step_size)
        return (result.select(options.outputs) if options.outputs else result).every(every)

    try:
        result = _simulate(system, experiment, _labelled(options, name), setting.overrides,
                           allow_external_fmus=allow_external_fmus)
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


def _labelled(options: RunOptions, name: str) -> RunOptions:
    """``options`` with its progress labelled by the run's name."""
    return replace(options, label=f"{name} ")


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
    """An experiment's description (a shipped one's, or a user's SSV's ``description``, else its file's name)
    and, on a line of its own, what the run ``changed`` (`differences`) from it, so that the description is read
    as the published run's."""
    stem = Path(experiment).stem
    title = catalogue.experiments().get(stem) or (Path(experiment).suffix == ".ssv"
                                                  and read_ssv(experiment).description) or stem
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
    shown = Setting(RunOptions(output_interval=output_interval, progress=progress), plant=plant, native=native)
    other = next(p for p in PLANTS if p != plant)
    compared_system = ensure_built(plant=other, native=native, progress=progress)
    suffix = changes(Setting(plant=plant, native=native))  # the published runs' names are the linear pythonfmu loop's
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
            runs[name], _ = run_experiment(name, shown, out, name=name + suffix)
        except SimulationError as error:  # its CSV and figure are written, marked incomplete
            if error.signal is not None:  # interrupted: stop here
                raise
            runs[name] = error.result
            stopped.append(f"{name} stopped early: {error}")
        rows.append(figures.summarize(name, runs[name], push_start(runs[name])))
    figures.poles_figure(default_parameters("estimator"), out / "fig5-estimator-poles.png")

    tracking_set = {"admittance.track_desired_motion": True}
    stage(f"{CIRCLE} with track_desired_motion")
    tracking, _ = run_experiment(CIRCLE, replace(shown, overrides=tracking_set), out,
                                 name=f"{CIRCLE}-tracking{suffix}")
    forms = {"eq. (16), as published": runs[CIRCLE], "eq. (15), track_desired_motion": tracking}
    figures.forms_figure(forms, out / f"{CIRCLE}-forms{suffix}.png")

    compared, ended = [], []
    for name in listed:
        stage(f"{name}, {other} vehicle")
        try:
            result = simulation.simulate(compared_system, name, RunOptions(progress=progress,
                                                                           label=f"{name}, {other} vehicle "))
        except SimulationError as error:  # a vehicle outside the linear regime may diverge: that is a finding
            if error.signal is not None:
                raise
            result = error.result
            ended.append(f"{name}, {other} vehicle: stopped early, as a vehicle outside the linear regime that the "
                         f"controller is designed for may; an expected finding, not a failure ({error})")
        compared.append(figures.compare_vehicles(name, {plant: runs[name], other: result}))
        if name in OVERLAID:
            figures.vehicles_figure({plant: runs[name], other: result},
                                    title_of(name, differences(Setting(native=native))),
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
