"""The report's experiments: building the system, running them, and what they show."""

from __future__ import annotations

from collections.abc import Mapping
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

import ssp
from fmus import COMPONENTS, shim
from fmus.build import HERE as FMU_SOURCES
from fmus.build import build_fmus
from fmus.model import ParameterError
from orchestrator import figures
from orchestrator.errors import ConfigurationError
from orchestrator.master import DIVERGENCE_BOUND, SimulationError, check_step_size, simulate, split_parameter
from orchestrator.reference import default_parameters
from orchestrator.result import Result
from orchestrator.structure import read_ssv, write_archive

#: The SSD of Fig. 2 and the experiments' parameter sets.
SSD = ssp.DIR / "SystemStructure.ssd"
DEFAULT_BUILD = Path("build/fmus")
ARCHIVE_NAME = "quadcopter.ssp"
DEFAULT_NATIVE_BUILD = Path("build/native")
NATIVE_ARCHIVE_NAME = "quadcopter-native.ssp"


def experiments() -> dict[str, str]:
    """Each experiment's name and one-line description, in the report's order."""
    return {p.stem: read_ssv(p).description for p in sorted(ssp.DIR.glob("*.ssv"))}


def build_system(out: Path | str = DEFAULT_BUILD) -> Path:
    """Build the six FMUs into ``out`` and the archive ``out/quadcopter.ssp``."""
    out = Path(out)
    fmus = build_fmus(out)
    return write_archive(SSD, fmus, sorted(ssp.DIR.glob("*.ssv")), out / ARCHIVE_NAME)


def build_native_system(out: Path | str = DEFAULT_NATIVE_BUILD, step: float = 1e-3,
                        overrides: Mapping[str, object] | None = None) -> Path:
    """Build the six native FMUs for communication step ``step`` and ``out/quadcopter-native.ssp``.

    ``overrides`` (``{"component.parameter": value}``, strings allowed) set the
    parameters at build time; those compiled into matrices are then fixed.
    The archive's SSD states ``step`` as its communication step.
    """
    from fmus import native  # imports sympy, which costs start-up time that only native builds need

    out = Path(out)
    check_step_size(step)
    by_component: dict[str, dict[str, object]] = {}
    for key, value in (overrides or {}).items():
        component, name = split_parameter(key, COMPONENTS)
        by_component.setdefault(component, {})[name] = _number(key, value)
    try:
        fmus = native.build_native_fmus(out, step, by_component)
    except (ParameterError, KeyError) as error:
        raise ConfigurationError(error.args[0] if isinstance(error, KeyError) else str(error)) from None
    ssd = out / "SystemStructure.ssd"
    ssd.write_text(SSD.read_text().replace('stepSize="0.001"', f'stepSize="{step!r}"')
                   .replace('baseStepSize="0.001"', f'baseStepSize="{step!r}"'))
    archive = write_archive(ssd, fmus, sorted(ssp.DIR.glob("*.ssv")), out / NATIVE_ARCHIVE_NAME)
    ssd.unlink()
    return archive


def _number(key: str, value: object) -> float:
    if isinstance(value, str) and value.lower() in ("true", "false"):
        return float(value.lower() == "true")
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ConfigurationError(f"parameter {key} = {value!r} is not a number") from None


def _up_to_date(archive: Path, sources: list[Path]) -> bool:
    return archive.is_file() and archive.stat().st_mtime >= max(p.stat().st_mtime for p in sources)


def ensure_built(out: Path | str = DEFAULT_BUILD) -> Path:
    """The archive in ``out``, built first if it is missing or older than its sources."""
    archive = Path(out) / ARCHIVE_NAME
    if not _up_to_date(archive, [*FMU_SOURCES.glob("*.py"), shim.BINARY, *ssp.DIR.glob("*.ss[dv]")]):
        build_system(out)
    return archive


def native_system_for(experiment: str | Path, step: float = 1e-3,
                      overrides: Mapping[str, object] | None = None) -> Path:
    """A native system whose compiled-in parameters are the experiment's (and ``overrides``').

    Built into ``build/native/<experiment>/`` unless the one there already has them.
    """
    from fmus import native  # as in build_native_system

    path = Path(experiment)
    ssv = path if path.suffix == ".ssv" else ssp.DIR / f"{path.name}.ssv"
    if not ssv.is_file():
        raise ConfigurationError(f"unknown experiment {str(experiment)!r}; the experiments are "
                                 f"{', '.join(experiments())}")
    baked = native.compiled_in({**read_ssv(ssv).values, **(overrides or {})})
    out = DEFAULT_NATIVE_BUILD / path.stem
    stamp, archive = out / "built-with.txt", out / NATIVE_ARCHIVE_NAME
    wanted = f"step {step!r}\n" + "".join(f"{k} {v!r}\n" for k, v in baked.items())
    sources = [*FMU_SOURCES.glob("*.py"), *(FMU_SOURCES / "native").glob("*"), SSD]
    if not (_up_to_date(archive, sources) and stamp.is_file() and stamp.read_text() == wanted):
        build_native_system(out, step, baked)
        stamp.write_text(wanted)
    return archive


def run_experiment(experiment: str | Path, out: Path | str = Path("results"), system: Path | str | None = None,
                   stop_time: float | None = None, step_size: float | None = None,
                   overrides: Mapping[str, object] | None = None, progress: bool | None = None,
                   bound: float = DIVERGENCE_BOUND, native: bool = False) -> tuple[Result, list[Path]]:
    """Run one experiment and write ``out/<name>.csv`` and ``out/<name>.png``.

    ``experiment`` is an experiment name or an SSV file; ``system`` an ``.ssp`` or SSD
    (by default the archive in `DEFAULT_BUILD`, built if needed, or with ``native``
    the `native_system_for` the experiment).  If the run stops early, the points
    computed are still written before the error is raised.
    """
    name = Path(experiment).stem
    out = Path(out)
    if system is None:
        system = native_system_for(experiment, step_size or 1e-3, overrides) if native else ensure_built()
    try:
        result = simulate(system, experiment, stop_time=stop_time, step_size=step_size, overrides=overrides,
                          progress=progress, bound=bound)
    except SimulationError as error:
        error.result.write_csv(out / f"{name}.csv")
        raise
    # The CSV is formatted in C without the GIL, so the figure is drawn meanwhile.
    with ThreadPoolExecutor(max_workers=1) as pool:
        csv = pool.submit(result.write_csv, out / f"{name}.csv")
        png = figure(result, name, out / f"{name}.png")
        return result, [csv.result(), png]


def push_start(result: Result) -> float | None:
    """The first time the human pushes, if ever."""
    force = np.column_stack([result[f"human.F{a}"] for a in "xyz"])
    pushing = np.flatnonzero(np.abs(force).max(axis=1) > 0)
    return float(result.time[pushing[0]]) if pushing.size else None


def figure(result: Result, name: str, out: Path) -> Path:
    """The report-style figure for a run: interaction plots if the human pushes, else the 3-D path."""
    title = experiments().get(name, name)
    if push_start(result) is None:
        return figures.path_figure(result, title, out)
    return figures.interaction_figure(result, title, out)


def paper(out: Path | str = Path("results"), progress: bool | None = None, native: bool = False) -> str:
    """Run all five experiments, write their figures, Fig. 5 and the summary; return the summary.

    With ``native``, each experiment runs with native FMUs built for it.
    """
    out = Path(out)
    system = None if native else ensure_built()
    rows = []
    for name in experiments():
        result, _ = run_experiment(name, out, system, progress=progress, native=native)
        rows.append(figures.summarize(name, result, push_start(result)))
    figures.poles_figure(default_parameters("estimator"), out / "fig5-estimator-poles.png")
    table = figures.format_table(rows)
    (out / "summary.txt").write_text(table + "\n")
    return table
