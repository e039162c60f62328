"""quadcosim: the report's admittance-controlled quadcopter as an FMI co-simulation."""

from __future__ import annotations

import argparse
import fnmatch
import json
import os
import signal
import sys
import threading
import warnings
from importlib import metadata
from pathlib import Path

from ..fmus import FMUS, PLANTS
from .choices import DEFAULT_BUILD, DEFAULT_NATIVE_BUILD, METRICS, PAPER_OUTPUT_INTERVAL, TABLE_FORMATS
from .engine.compiled import WITHOUT_THEM, library
from .engine.errors import ConfigurationError, SimulationError, UserError
from .engine.interrupts import handle_unless_ignored
from .engine.options import (
    ALGORITHMS,
    DEFAULT_ALGORITHM,
    DEFAULT_ATOL,
    DEFAULT_INTEGRATION_METHOD,
    DEFAULT_RTOL,
    DIVERGENCE_BOUND,
    FORMATS,
    INTEGRATION_METHODS,
    INTERFACES,
    RunOptions,
)

# The parser, --version and --help load only the modules above, none of which imports numpy; each command
# imports what it runs.


def _assignment(text: str) -> tuple[str, str]:
    name, sep, value = text.partition("=")
    if not sep or "." not in name:
        raise argparse.ArgumentTypeError(f"{text!r} is not of the form component.parameter=value")
    return name.strip(), value.strip()


def _version() -> str:
    """The version, and which master loop and CSV writer this installation runs."""
    try:
        number = metadata.version("quadcosim")
    except metadata.PackageNotFoundError:  # a source tree that is not installed
        number = "(not installed)"
    loop = "compiled" if library("_stepping") is not None else "python"  # as stepping.DEFAULT_LOOP is chosen
    csv = "compiled" if library("_csv_writer") is not None else "python"  # and result.COMPILED_CSV
    text = f"quadcosim {number} (master loop: {loop}, CSV writer: {csv})"
    return text if loop == "compiled" else f"{text}; no C compiler was found at install: " + WITHOUT_THEM


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="quadcosim", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=_version())
    quiet_help = "no progress bars (they show only on a terminal)"
    parser.add_argument("--quiet", action="store_true", help=quiet_help)
    # --quiet after the command too; SUPPRESS keeps a command from resetting the one given before it
    after = argparse.ArgumentParser(add_help=False)
    after.add_argument("--quiet", action="store_true", default=argparse.SUPPRESS, help=quiet_help)
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    build = commands.add_parser("build", parents=[after], help="build the FMUs and an archive per vehicle "
                                "(quadcopter.ssp, quadcopter-nonlinear.ssp)")
    build.add_argument("--out", type=Path, help=f"output folder (default {DEFAULT_BUILD}, "
                       f"or {DEFAULT_NATIVE_BUILD} with --native)")
    build.add_argument("--native", action="store_true",
                       help="build C FMUs that need no Python, and quadcopter-native.ssp")
    build.add_argument("--set", type=_assignment, action="append", default=[], metavar="COMPONENT.PARAM=VALUE",
                       help="with --native: make this value the parameter's default (it stays settable); "
                       "may be repeated")
    build.add_argument("--fmi", type=int, choices=(2, 3), default=2,
                       help="with --native: the FMI version, 2 (default) or 3: FMI 3.0's FMUs go into OUT/fmi3/ "
                       "and its archives are quadcopter-native-fmi3.ssp, ...")
    build.add_argument("--container", nargs="*", metavar="EXPERIMENT",
                       help="also pack the loop as one FMU per experiment (default: every experiment), for tools "
                       "that import FMUs but not SSP, into OUT/containers/ (with --fmi 3, FMI 3.0 containers into "
                       "OUT/fmi3/containers/; needs pip install "
                       "fmu-manipulation-toolbox)")

    commands.add_parser("list", parents=[after], help="list the experiments")

    describe = commands.add_parser("describe", parents=[after], help="list the components' parameters, inputs and "
                                   "outputs, with units, defaults, ranges, variability and descriptions")
    describe.add_argument("component", nargs="?", help="only this component")
    describe.add_argument("--system", type=Path, help="an .ssp or SSD to describe instead of the built one")
    describe.add_argument("--plant", choices=list(PLANTS), default="linear", help="the vehicle (default linear)")
    describe.add_argument("--format", choices=["text", "json"], default="text", help="text (default) or json")

    run = commands.add_parser("run", parents=[after], help="run one experiment, write its CSV and figure")
    run.add_argument("experiment", help="an experiment name (see 'list') or an SSV file")
    run.add_argument("--start-time", type=float, help="start time [s] (default: the SSD's, 0)")
    run.add_argument("--stop-time", type=float, help="stop time [s] (default: the experiment's)")
    run.add_argument("--step", type=float, help="communication step [s] (default: the SSD's, 0.001)")
    run.add_argument("--set", type=_assignment, action="append", default=[], metavar="COMPONENT.PARAM=VALUE",
                     help="change a parameter; may be repeated")
    run.add_argument("--system", type=Path, help="an .ssp or SSD to run instead of the built quadcopter.ssp")
    run.add_argument("--native", action="store_true",
                     help="run the native FMUs (C, no Python), built once for every experiment")
    run.add_argument("--plant", choices=list(PLANTS), default="linear",
                     help="the vehicle: the linear near-hover model or the nonlinear rigid body (default linear)")
    run.add_argument("--algorithm", choices=ALGORITHMS, default=DEFAULT_ALGORITHM,
                     help="ordered (default): each output of a point is of that point's inputs; jacobi: as ecos "
                     "and libcosim step, every input from the outputs read after the previous step")
    run.add_argument("--interface", choices=INTERFACES, default="cs",
                     help="cs (default): co-simulation at the step; me: the native FMUs' Model Exchange, integrated "
                     "as one ODE with its events (CVODE, rtol 1e-8), recorded at every step")
    run.add_argument("--method", choices=INTEGRATION_METHODS, default=None,
                     help=f"with --interface me: the integrator, {DEFAULT_INTEGRATION_METHOD} (SUNDIALS, compiled; the "
                     "default) or one of scipy's solve_ivp methods")
    run.add_argument("--rtol", type=float,
                     help=f"with --interface me: the relative tolerance (default {DEFAULT_RTOL:g})")
    run.add_argument("--atol", type=float,
                     help=f"with --interface me: the absolute tolerance (default {DEFAULT_ATOL:g})")
    run.add_argument("--bound", type=float, default=DIVERGENCE_BOUND,
                     help="stop when a signal leaves [-bound, bound] or is not finite (default 1e6)")
    run.add_argument("--out", type=Path, default=Path("results"), help="output folder (default results)")
    run.add_argument("--output-interval", type=float, metavar="DT",
                     help="write every point DT seconds apart, a multiple of the step (default: every step)")
    run.add_argument("--outputs", type=lambda text: [p.strip() for p in text.split(",") if p.strip()],
                     metavar="NAME,...", help="write only these outputs; glob patterns allowed (plant.*,estimator.F?)")
    run.add_argument("--format", choices=FORMATS, default="csv", dest="file_format",
                     help="the file format (default csv; parquet needs pyarrow; mat: the MAT file of Dymola and "
                     "OpenModelica results)")
    run.add_argument("--no-figure", action="store_false", dest="draw",
                     help="write the data file alone, without drawing the figure (for scripts: matplotlib is not "
                     "even loaded)")
    run.add_argument("--allow-external-fmus", action="store_true",
                     help="load the FMUs of an archive's components whose source lies outside the archive")

    paper = commands.add_parser("paper", parents=[after], help="run all experiments: Figs. 3-8 and a summary table")
    paper.add_argument("--out", type=Path, default=Path("results"), help="output folder (default results)")
    paper.add_argument("--output-interval", type=float, default=PAPER_OUTPUT_INTERVAL, metavar="DT",
                       help="the CSVs hold every point DT seconds apart (default 0.01; the figures use every step)")
    paper.add_argument("--native", action="store_true", help="run the native FMUs (C, no Python)")
    paper.add_argument("--plant", choices=list(PLANTS), default="linear",
                       help="the vehicle the figures show; the summary compares it with the other (default linear)")
    plot = commands.add_parser("plot", parents=[after], help="plot chosen signals of a result file against time")
    plot.add_argument("result", type=Path, metavar="RESULT", help="a result: .csv, .csv.gz, .parquet or .mat")
    plot.add_argument("signals", nargs="+", metavar="SIGNAL",
                      help="the signals to plot (plant.x admittance.xr); glob patterns allowed ('estimator.F?')")
    plot.add_argument("--out", type=Path, default=None,
                      help="the figure (default: RESULT's name with -plot.png, beside it)")

    sweep = commands.add_parser("sweep", parents=[after], help="run an experiment over a grid of parameters and "
                                "noise seeds, on local cores or a Dask cluster; one row of metrics per run")
    sweep.add_argument("experiment", help="an experiment name (see 'list')")
    sweep.add_argument("--vary", action="append", default=[], metavar="COMPONENT.PARAM=VALUES",
                       help="v1,v2,... or start:stop:count (both ends included); repeat for a full grid; "
                       "join parameters with + to vary them together")
    sweep.add_argument("--seeds", type=int, default=0, metavar="N",
                       help="repeat every grid point with N noise seeds derived from --seed (default 0: the "
                       "experiment's own noise, once)")
    sweep.add_argument("--seed", type=int, default=0, help="the master seed the noise seeds come from (default 0)")
    which = sweep.add_mutually_exclusive_group()
    which.add_argument("--native", action="store_true", help="the native FMUs (the default)")
    which.add_argument("--pythonfmu", action="store_true", help="the pythonfmu FMUs instead")
    which.add_argument("--system", type=Path, help="an .ssp or SSD to sweep instead of the built one")
    where = sweep.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, help="local worker processes (default: the cores)")
    where.add_argument("--scheduler", metavar="ADDRESS", help="run on the dask.distributed scheduler at ADDRESS "
                       "(tcp://host:8786)")
    sweep.add_argument("--metrics", type=lambda text: [p.strip() for p in text.split(",") if p.strip()],
                       metavar="NAME,...", help=f"the metrics (default all: {', '.join(METRICS)})")
    sweep.add_argument("--set", type=_assignment, action="append", default=[], metavar="COMPONENT.PARAM=VALUE",
                       help="change a parameter in every run; may be repeated")
    sweep.add_argument("--stop-time", type=float, help="stop time [s] (default: the experiment's)")
    sweep.add_argument("--step", type=float, help="communication step [s] (default: the SSD's, 0.001)")
    sweep.add_argument("--out", type=Path, default=Path("sweep"), help="output folder (default sweep)")
    sweep.add_argument("--format", choices=TABLE_FORMATS, default="csv", dest="file_format",
                       help="the table's format (default csv; parquet needs pyarrow)")
    sweep.add_argument("--keep-series", action="store_true", help="also write every run's full time series")

    app = commands.add_parser("app", parents=[after], help="serve the study as a web page on 127.0.0.1: change a "
                              "parameter, see the loop run again (pip install 'quadcosim[app]')")
    app.add_argument("systems", nargs="*", type=Path, metavar="SSV_OR_ARCHIVE",
                     help="a user's SSV (run in the shipped system) or .ssp/SSD (its experiments) to offer too")
    app.add_argument("--port", type=int, default=8050, help="the port on 127.0.0.1 (default 8050; 0: a free one)")
    fmus = app.add_mutually_exclusive_group()
    fmus.add_argument("--native", action="store_true", help="the native FMUs (the default where a C compiler "
                      "builds them)")
    fmus.add_argument("--pythonfmu", action="store_true", help="the pythonfmu FMUs (the default without one)")
    return parser


def _overrides(assignments: list[tuple[str, str]]) -> dict[str, str]:
    """The ``--set`` assignments by name; a name set twice is refused."""
    overrides = dict(assignments)
    if len(overrides) != len(assignments):
        raise ConfigurationError("a parameter is set twice with --set")
    return overrides


def _build(args: argparse.Namespace) -> None:
    """``quadcosim build``: the FMUs, an archive per vehicle and experiment, and the containers asked for."""
    from . import builds, catalogue

    containers = [catalogue.check(name) for name in args.container or catalogue.names()] \
        if args.container is not None else []  # checked before a build that takes a minute
    if containers:
        from .container import build_container, toolbox

        toolbox()
    if not args.native and (args.set or args.fmi != 2):
        raise ConfigurationError("--set applies to native builds only: add --native (the pythonfmu FMUs take "
                                 "their values when a run sets them)" if args.set else
                                 "--fmi 3 applies to native builds only: add --native (the pythonfmu FMUs are "
                                 "FMI 2.0's)")
    out = args.out or (DEFAULT_NATIVE_BUILD if args.native else DEFAULT_BUILD)
    overrides = _overrides(args.set)
    fresh = builds.up_to_date(out, args.native, overrides, args.fmi)
    if args.native:
        archives = builds.build_native_system(out, overrides, progress=False if args.quiet else None,
                                              fmi_version=args.fmi)
        from ..fmus.native.build import platform_line  # the build imported it

        print(platform_line(args.fmi), file=sys.stderr)
    else:
        archives = builds.build_system(out, progress=False if args.quiet else None)
    if fresh:
        print(f"quadcosim: {out} was built from these sources already: nothing rebuilt", file=sys.stderr)
    folder = next(iter(archives.values())).parent
    for name in FMUS:
        print(builds.fmu_folder(folder, args.fmi) / f"{name}.fmu")
    for archive in archives.values():
        print(archive)
        for interface in ("cs", "me") if args.native else ("cs",):
            for one in builds.experiment_archives(archive, interface).values():
                print(one)
    for name in containers:
        print(build_container(archives["linear"], name,
                              builds.fmu_folder(folder, args.fmi) / "containers" / f"{name}.fmu"))


def _describe(args: argparse.Namespace) -> None:
    """``quadcosim describe``: the components' variables, as text or JSON."""
    from . import builds, describe
    from .engine.names import unknown_component

    progress = False if args.quiet else None
    components = describe.describe(args.system or builds.ensure_built(plant=args.plant, progress=progress))
    if args.component is not None:
        if args.component not in components:
            raise unknown_component(args.component, components)
        components = {args.component: components[args.component]}
    print(json.dumps(components, indent=2) if args.format == "json" else describe.as_text(components))


def _list(args: argparse.Namespace) -> None:
    """``quadcosim list``: the experiments and what each shows."""
    from . import catalogue

    for name, description in catalogue.experiments().items():
        print(f"{name:20s} {description}")


def _run(args: argparse.Namespace) -> None:
    """``quadcosim run``: one experiment's data file and figure."""
    from . import experiments

    overrides = _overrides(args.set)
    for option, value in (("--method", args.method), ("--rtol", args.rtol), ("--atol", args.atol)):
        if value is not None and args.interface != "me":
            raise ConfigurationError(f"{option} sets the continuous-time master's integration: add --interface me")
    if args.system and (args.native or args.plant != "linear"):
        raise ConfigurationError("--native and --plant choose a built system: give them or --system, not both")
    options = RunOptions(start_time=args.start_time, stop_time=args.stop_time, step_size=args.step,
                         output_interval=args.output_interval, outputs=args.outputs, file_format=args.file_format,
                         interface=args.interface, algorithm=args.algorithm, method=args.method, rtol=args.rtol,
                         atol=args.atol, bound=args.bound,
                         progress=False if args.quiet else None)
    setting = experiments.Setting(options, overrides, args.plant, args.native, args.system)
    _, written = experiments.run_experiment(args.experiment, setting, args.out,
                                            allow_external_fmus=args.allow_external_fmus, draw=args.draw)
    for path in written:
        print(path)


def _paper(args: argparse.Namespace) -> None:
    """``quadcosim paper``: every experiment, Figs. 3-8 and the summary."""
    from . import experiments

    print(experiments.paper(args.out, progress=False if args.quiet else None, native=args.native,
                            plant=args.plant, output_interval=args.output_interval))
    print(f"figures, CSVs and summary.txt in {args.out}")


def _sweep(args: argparse.Namespace) -> None:
    """``quadcosim sweep``: the table and the figure, and how the runs ended."""
    from .experiments import Setting
    from .sweep import parse_vary, seeds_from
    from .sweep import sweep as sweep_runs

    vary = dict(parse_vary(v) for v in args.vary)
    if len(vary) != len(args.vary):
        raise ConfigurationError("a parameter is varied twice with --vary")
    options = RunOptions(stop_time=args.stop_time, step_size=args.step, file_format=args.file_format,
                         progress=False if args.quiet else None)
    setting = Setting(options, _overrides(args.set), native=not args.pythonfmu, system=args.system)
    frame = sweep_runs(args.experiment, vary, seeds_from(args.seed, args.seeds), setting,
                       args.scheduler or args.workers, args.metrics, args.out, args.keep_series)
    counts = frame["status"].value_counts()
    print(f"{len(frame)} runs: " + ", ".join(f"{counts.get(s, 0)} {s}" for s in ("ok", "diverged", "error")))
    for name in (f"sweep.{args.file_format}", "sweep.png"):
        if (args.out / name).is_file():
            print(args.out / name)
    if frame.attrs.get("incomplete"):
        raise UserError(f"the sweep is incomplete: {frame.attrs['incomplete']} (the rows are written, marked so)")


#: The function of each subcommand.
def _plot(args: argparse.Namespace) -> None:
    """``quadcosim plot``: chosen signals of a result file, a panel per unit."""
    from .engine.result import read_result
    from .figures import signals_figure

    result = read_result(args.result).select(args.signals)  # a pattern that matches nothing is refused here
    names = list(dict.fromkeys(n for pattern in args.signals for n in fnmatch.filter(result.names, pattern)))
    stem = args.result.name.removesuffix(".gz").rsplit(".", 1)[0]
    out = args.out or args.result.with_name(f"{stem}-plot.png")
    print(signals_figure(result, names, f"{args.result.name}: {', '.join(args.signals)}", out))


def _app(args: argparse.Namespace) -> None:
    """``quadcosim app``: the page, until Ctrl-C."""
    from .app import serve

    serve(args.systems, args.port, native=True if args.native else False if args.pythonfmu else None)


COMMANDS = {"build": _build, "describe": _describe, "list": _list, "run": _run, "paper": _paper, "plot": _plot,
            "sweep": _sweep, "app": _app}


def _show_warning(message: Warning | str, category: type[Warning], *where: object) -> None:
    """A warning to the user (a UserWarning: a unit assumed, a stop time off the grid) as one line; a library's
    deprecation notice, for its programmers, as Python shows it wherever its filters let it through."""
    if issubclass(category, UserWarning):
        print(f"quadcosim: warning: {message}", file=sys.stderr)
    else:
        _PYTHONS_SHOWWARNING(message, category, *where)


_PYTHONS_SHOWWARNING = warnings.showwarning


class _Terminated(KeyboardInterrupt):
    """SIGTERM outside a run: unwound like Ctrl-C, so that no file is left half written."""


def _terminate(number: int, frame: object) -> None:
    raise _Terminated


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    warnings.showwarning = _show_warning
    if threading.current_thread() is threading.main_thread():
        handle_unless_ignored(signal.SIGTERM, _terminate)
    try:
        COMMANDS[args.command](args)
    except SimulationError as error:
        kept = "(the points computed so far are written, marked incomplete)"
        if error.signal is not None:
            print(f"quadcosim: {error} {kept}", file=sys.stderr)
            return 128 + error.signal
        print(f"quadcosim: error: {error} {kept}", file=sys.stderr)
        return 1
    except BrokenPipeError:  # the reader of stdout has gone (quadcosim describe | head): end as a pipe would
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # so that nothing more is written
        return 128 + signal.SIGPIPE
    except UserError as error:
        print(f"quadcosim: error: {error}", file=sys.stderr)
        return 1
    except OSError as error:  # a folder or file that cannot be written or read: its path, and why
        where = f"{error.filename}: {error.strerror}" if error.filename and error.strerror else str(error)
        exists = " (a file stands where a folder is wanted)" if isinstance(error, FileExistsError) else ""
        print(f"quadcosim: error: cannot write or read {where}{exists}", file=sys.stderr)
        return 1
    except MemoryError:  # what fits in this machine's memory may not fit in what is free of it
        print("quadcosim: error: out of memory: use a larger step, a shorter run or a machine with more memory",
              file=sys.stderr)
        return 1
    except KeyboardInterrupt as interrupt:
        terminated = isinstance(interrupt, _Terminated) or isinstance(interrupt.__cause__, _Terminated)
        number = signal.SIGTERM if terminated else signal.SIGINT
        # a sweep's interruption carries the rows it has written (`quadcosim.orchestrator.sweep.SweepInterrupted`)
        kept = (f" ({interrupt}; the rows done are written, marked incomplete)"
                if getattr(interrupt, "frame", None) is not None else "")
        print(f"quadcosim: interrupted by {number.name}{kept}", file=sys.stderr)
        return 128 + number
    return 0

if __name__ == "__main__":
    sys.exit(main())
