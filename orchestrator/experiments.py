"""The report's experiments: building the system, running them, and what they show."""

from __future__ import annotations

import hashlib
import math
import shutil
import sys
import tempfile
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from fmpy import read_model_description

from .. import ssp
from ..atomic import locked, replacing
from ..fmus import COMPONENTS, FMUS, PLANTS, shim
from ..fmus.build import HERE as FMU_SOURCES
from ..fmus.build import build_fmus
from . import catalogue, metrics, names
from .errors import ConfigurationError, SimulationError
from .loading import cache_folder
from .master import (
    DIVERGENCE_BOUND,
    on_a_terminal,
    simulate,
)
from .options import (
    DEFAULT_ALGORITHM,
    DEFAULT_BUILD,
    DEFAULT_NATIVE_BUILD,
    FORMATS,
    PAPER_OUTPUT_INTERVAL,
)
from .result import Result
from .structure import write_archive, write_ssd, write_ssv

#: The SSD of Fig. 2 and the experiments' parameter sets.
SSD = ssp.DIR / "SystemStructure.ssd"


def archive_name(plant: str = "linear", native: bool = False) -> str:
    """The archive of one vehicle of `PLANTS`: ``quadcopter[-nonlinear][-native].ssp``."""
    return "quadcopter" + ("" if plant == "linear" else f"-{plant}") + ("-native" if native else "") + ".ssp"


def variant_name(experiment: str) -> str:
    """The name of an experiment's SSD in an archive (``fig3_regulation``): distinct from the root SSD's
    ``quadcopter``, as OMSimulator keys the SSDs of an archive by name, and a name it takes (letters, digits
    and ``_``)."""
    return experiment.replace("-", "_")


def experiment_archives(archive: Path) -> dict[str, Path]:
    """The archives of one experiment each beside ``archive``: ``quadcopter-native/fig3-regulation.ssp``."""
    return {name: archive.parent / archive.stem / f"{name}.ssp" for name in catalogue.names()}


def _write_archives(out: Path, fmus: Mapping[str, Path], native: bool) -> dict[str, Path]:
    """One archive per vehicle of `PLANTS` in ``out``, the vehicle's FMU as the instance ``plant``, and
    beside it the archives of one experiment each (`experiment_archives`).

    An archive's ``SystemStructure.ssd`` binds one experiment, `ssp.DEFAULT_EXPERIMENT`, so that
    every tool reads it alike; ``EXPERIMENT.ssd`` binds that experiment instead (named
    `variant_name`) and ``resources/EXPERIMENT.ssv`` holds it as a parameter set.  An experiment's
    own archive binds it in its ``SystemStructure.ssd``: for the tools that read that SSD alone
    (OMSimulator's command line, ecos).
    """
    from ..fmus.declarations import INTERFACES  # numpy and scipy, which only builds need

    archives = {}
    parameter_sets = catalogue.parameter_sets()
    descriptions = {name: read_model_description(str(path)) for name, path in fmus.items()}
    with tempfile.TemporaryDirectory(prefix="quadcosim_ssd_") as staging:
        folder = Path(staging)
        ssvs = {f"{name}.ssv": write_ssv(pset, folder / f"{name}.ssv") for name, pset in parameter_sets.items()}
        for plant, fmu in PLANTS.items():
            sources = {"plant": (f"resources/{fmu}.fmu", INTERFACES[fmu].description)}
            by_component = {name: descriptions[fmu if name == "plant" else name] for name in COMPONENTS}
            members = {**{f"{name}.fmu": fmus[name] for name in COMPONENTS if name != "plant"},
                       f"{fmu}.fmu": fmus[fmu]}
            ssds = {file: write_ssd(SSD, folder / file, sources, by_component, parameter_sets[experiment], ssd_name)
                    for file, experiment, ssd_name in [
                        ("SystemStructure.ssd", ssp.DEFAULT_EXPERIMENT, None),
                        *((f"{name}.ssd", name, variant_name(name)) for name in parameter_sets)]}
            archives[plant] = write_archive(ssds, {**members, **ssvs}, out / archive_name(plant, native))
            for name, path in experiment_archives(archives[plant]).items():
                path.parent.mkdir(exist_ok=True)
                write_archive({"SystemStructure.ssd": ssds[f"{name}.ssd"]},
                              {**members, f"{name}.ssv": ssvs[f"{name}.ssv"]}, path)
    return archives


def _building(progress: bool | None) -> Iterable[str]:
    """The FMUs to build, as a progress bar where `progress` (by default: on a terminal) asks for one."""
    if not (on_a_terminal() if progress is None else progress):
        return FMUS
    from tqdm import tqdm

    return tqdm(FMUS, desc="building FMUs", unit="FMU", leave=False, file=sys.stderr)


def build_system(out: Path | str = DEFAULT_BUILD, progress: bool | None = False) -> dict[str, Path]:
    """Build the FMUs of `FMUS` into ``out`` and an archive per vehicle; return the archives by vehicle."""
    out = Path(out)
    return _write_archives(out, build_fmus(out, names=_building(progress)), native=False)


def build_native_system(out: Path | str = DEFAULT_NATIVE_BUILD, overrides: Mapping[str, object] | None = None,
                        progress: bool | None = False) -> dict[str, Path]:
    """Build the native FMUs and an archive per vehicle; return the archives by vehicle.

    ``overrides`` (``{"component.parameter": value}``, strings allowed) become
    the FMUs' start values, in whichever vehicle is the plant; every parameter
    stays settable, as in the pythonfmu FMUs.
    """
    from ..fmus import native  # imports sympy, which costs start-up time that only native builds need
    from ..fmus.interface import ParameterError

    out = Path(out)
    by_component = names.resolve(overrides or {}, names.declared_kinds(COMPONENTS))
    if shutil.which(native.COMPILER) is None:  # after the values are checked: those errors come first
        raise ConfigurationError(f"native FMUs are compiled with a C compiler, and {native.COMPILER!r} is not on "
                                 "PATH: install one (Debian or Ubuntu: apt install gcc; Fedora: dnf install gcc)")
    by_fmu = {**by_component, **{fmu: by_component.get("plant", {}) for fmu in PLANTS.values()}}
    try:
        fmus = native.build_native_fmus(out, by_fmu, names=_building(progress))
    except ParameterError as error:
        raise ConfigurationError(str(error)) from None
    return _write_archives(out, fmus, native=True)


def _digest(paths: list[Path], *also: str) -> str:
    """What a build is made from: the contents of ``paths``, and ``also``."""
    digest = hashlib.sha1()
    for path in sorted(paths):
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    for text in also:
        digest.update(text.encode() + b"\0")
    return digest.hexdigest()


def _build_once(out: Path, wanted: str, products: list[Path], build: Callable[[], object]) -> None:
    """Run ``build`` into ``out`` unless it was built there from ``wanted`` (its stamp says so).

    One process builds at a time (`locked`), so runs started together share one build.
    """
    stamp = out / "built-with.txt"
    with locked(out):
        if stamp.is_file() and stamp.read_text() == wanted and all(p.is_file() for p in products):
            return
        stamp.unlink(missing_ok=True)
        build()
        with replacing(stamp) as temporary:
            temporary.write_text(wanted)


def ensure_built(out: Path | str | None = None, plant: str = "linear", native: bool = False) -> Path:
    """The archive of vehicle ``plant`` (with ``native``, of the native FMUs) in ``out``, by default in
    `cache_folder`, built if it is not there or was built from other sources."""
    if native:
        out = Path(out) if out is not None else cache_folder() / "native"
        sources = [*FMU_SOURCES.glob("*.py"), *(FMU_SOURCES / "native").glob("*.[chp]*"), *ssp.DIR.glob("*.ss[dv]")]
        wanted, build = _digest(sources), lambda: build_native_system(out)
    else:
        out = Path(out) if out is not None else cache_folder() / "fmus"
        sources = [*FMU_SOURCES.glob("*.py"), shim.BINARY, *ssp.DIR.glob("*.ss[dv]")]
        wanted, build = _digest(sources, sys.version, shim.python_runtime()), lambda: build_system(out)
    archives = [out / archive_name(vehicle, native) for vehicle in PLANTS]
    _build_once(out, wanted, [*archives, *(p for a in archives for p in experiment_archives(a).values())], build)
    return out / archive_name(plant, native)


def result_name(experiment: str | Path, overrides: Mapping[str, object] | None = None,
                step_size: float | None = None, plant: str = "linear", algorithm: str = DEFAULT_ALGORITHM) -> str:
    """The name of a run's CSV and figure: the experiment's, plus what the run changed.

    ``fig8-circle-force`` for the experiment as published; with ``--set``,
    ``--step`` or another vehicle, e.g. ``fig8-circle-force--admittance.Kx=2,step=0.002``,
    so that a changed run never replaces the published one.  A long summary
    becomes a digest of it.
    """
    changes = [f"{key}={value}" for key, value in (overrides or {}).items()]
    changes += [f"step={step_size!r}"] if step_size is not None else []
    changes += [f"plant={plant}"] if plant != "linear" else []
    changes += [f"algorithm={algorithm}"] if algorithm != DEFAULT_ALGORITHM else []
    stem = Path(experiment).stem
    if not changes:
        return stem
    summary = ",".join(changes).replace("/", "_")
    if len(summary) > 60:
        summary = hashlib.sha1(summary.encode()).hexdigest()[:10]
    return f"{stem}--{summary}"


def run_experiment(experiment: str | Path, out: Path | str = Path("results"), system: Path | str | None = None,
                   stop_time: float | None = None, step_size: float | None = None,
                   overrides: Mapping[str, object] | None = None, progress: bool | None = None,
                   bound: float = DIVERGENCE_BOUND, native: bool = False, plant: str = "linear",
                   name: str | None = None, allow_external_fmus: bool = False,
                   output_interval: float | None = None, outputs: Sequence[str] | None = None,
                   file_format: str = "csv", algorithm: str = DEFAULT_ALGORITHM,
                   draw: bool = True) -> tuple[Result, list[Path]]:
    """Run one experiment and write ``out/<name>.<file_format>`` and, with ``draw``, ``out/<name>.png``
    (``name``: `result_name`).

    ``experiment`` is an experiment name or an SSV file; ``system`` an ``.ssp`` or SSD
    (by default the archive of vehicle ``plant``, of the native FMUs with ``native``,
    that `ensure_built` keeps, built if needed).
    The file holds every point, or every ``output_interval`` seconds (a
    multiple of the step), and every output or those matching the glob
    patterns ``outputs``; the figure and the returned result hold everything.
    If the run stops early, the points computed are still written before the
    error is raised.
    """
    if file_format not in FORMATS:
        raise ConfigurationError(f"unknown format {file_format!r}; the formats are {', '.join(FORMATS)}")
    name = name or result_name(experiment, overrides, step_size, plant, algorithm)
    out = Path(out)
    data = out / f"{name}.{file_format}"
    if system is None:
        system = ensure_built(plant=plant, native=native)

    def written(result: Result) -> Result:
        step = float(result.time[1] - result.time[0]) if len(result) > 1 else step_size or output_interval
        every = 1 if output_interval is None else _steps_per_output(output_interval, step)
        return (result.select(outputs) if outputs else result).every(every)

    if output_interval is not None and step_size is not None:  # refused before the run, where it can be
        _steps_per_output(output_interval, step_size)

    try:
        result = simulate(system, experiment, stop_time=stop_time, step_size=step_size, overrides=overrides,
                          progress=progress, bound=bound, allow_external_fmus=allow_external_fmus, label=f"{name} ",
                          algorithm=algorithm)
    except SimulationError as error:
        written(error.result).write(data)
        # the figure of what was computed replaces an earlier run's, which would not match the file
        if draw and len(error.result) > 1:
            figure(error.result, f"{title_of(experiment, overrides)} (incomplete)", out / f"{name}.png")
        elif draw:
            (out / f"{name}.png").unlink(missing_ok=True)
        raise
    if not draw:
        return result, [written(result).write(data)]
    # The CSV is formatted in C without the GIL, so the figure is drawn meanwhile.
    with ThreadPoolExecutor(max_workers=1) as pool:
        file = pool.submit(written(result).write, data)
        png = figure(result, title_of(experiment, overrides), out / f"{name}.png")
        return result, [file.result(), png]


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


def figure(result: Result, title: str, out: Path) -> Path:
    """The report-style figure for a run: interaction plots if the human pushes, else the 3-D path."""
    from . import figures  # matplotlib, loaded only to draw

    if push_start(result) is None:
        return figures.path_figure(result, title, out)
    return figures.interaction_figure(result, title, out)


def title_of(experiment: str | Path, overrides: Mapping[str, object] | None = None) -> str:
    """An experiment's description, with the values that ``overrides`` changed."""
    stem = Path(experiment).stem
    title = catalogue.experiments().get(stem, stem)
    if overrides:
        title += " [" + ", ".join(f"{key} = {value}" for key, value in overrides.items()) + "]"
    return title


#: The experiment whose moving X_d shows the two forms of the admittance.
CIRCLE = "fig8-circle-force"
#: What `paper` overlays of the two vehicles.
OVERLAID = ("fig7-force-k09", CIRCLE)


def paper(out: Path | str = Path("results"), progress: bool | None = None, native: bool = False,
          plant: str = "linear", output_interval: float | None = PAPER_OUTPUT_INTERVAL) -> str:
    """Run all five experiments, write their figures, Fig. 5 and the summary; return the summary.

    With ``native``, the experiments run with the native FMUs; ``plant`` is the
    vehicle of `PLANTS` the figures show.  Beyond the report's figures, Fig. 8
    runs again with ``admittance.track_desired_motion`` (eq. 15), and every
    experiment with the other vehicle, for the comparisons of the summary.
    The CSVs hold a point every ``output_interval`` seconds (None: every step);
    the figures and the summary are computed from every step.
    """
    from . import figures  # matplotlib, loaded only to draw
    from .reference import default_parameters  # scipy, for Fig. 5's filter

    out = Path(out)
    listed = catalogue.experiments()
    system = {vehicle: ensure_built(plant=vehicle, native=native) for vehicle in PLANTS}

    runs, rows, stopped = {}, [], []
    for name in listed:
        try:
            runs[name], _ = run_experiment(name, out, system[plant], progress=progress, plant=plant, name=name,
                                           output_interval=output_interval)
        except SimulationError as error:  # its CSV and figure are written, marked incomplete
            if error.signal is not None:  # interrupted: stop here
                raise
            runs[name] = error.result
            stopped.append(f"{name} stopped early: {error}")
        rows.append(figures.summarize(name, runs[name], push_start(runs[name])))
    figures.poles_figure(default_parameters("estimator"), out / "fig5-estimator-poles.png")

    tracking_set = {"admittance.track_desired_motion": True}
    tracking, _ = run_experiment(CIRCLE, out, system[plant], overrides=tracking_set, progress=progress,
                                 plant=plant, name=f"{CIRCLE}-tracking",
                                 output_interval=output_interval)
    forms = {"eq. (16), as published": runs[CIRCLE], "eq. (15), track_desired_motion": tracking}
    figures.forms_figure(forms, out / f"{CIRCLE}-forms.png")

    other = next(p for p in PLANTS if p != plant)
    compared = []
    for name in listed:
        try:
            result, ended = simulate(system[other], name, progress=progress, label=f"{name}, {other} vehicle "), None
        except SimulationError as error:  # a vehicle outside the linear regime may diverge: that is a finding
            if error.signal is not None:
                raise
            result, ended = error.result, str(error)
        compared.append(figures.compare_vehicles(name, {plant: runs[name], other: result}, ended))
        if name in OVERLAID:
            figures.vehicles_figure({plant: runs[name], other: result}, listed[name],
                                    out / f"{name}-{plant}-{other}.png")

    summary = "\n\n".join([
        "\n".join([figures.format_table(figures.SUMMARY_COLUMNS, rows), *stopped]),
        "Fig. 8 with the two forms of the admittance, before and after the push:\n"
        + figures.format_table(figures.CIRCLE_COLUMNS,
                               [figures.circle_summary(form, r, push_start(r)) for form, r in forms.items()]),
        f"The {plant} vehicle against the {other} one (|difference| over the run, peak tilt of each):\n"
        + figures.format_table(figures.vehicle_columns(plant, other), compared),
    ])
    with replacing(out / "summary.txt") as temporary:
        temporary.write_text(summary + "\n")
    return summary
