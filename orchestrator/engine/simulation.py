"""Running an SSP system once: its time grid, its parameters, and the master that runs it.

`simulate` loads a system (an ``.ssp`` archive or an SSD) once, instantiates
its FMUs for the interface `RunOptions` names, sets the parameter set and the
overrides, initialises and runs it, and closes it.  It knows systems and FMUs
only: what an experiment's name means is the study's business.
"""

from __future__ import annotations

import math
import sys
import warnings
from collections.abc import Mapping
from pathlib import Path

from fmpy.fmi2 import fmi2Error

from .component import LogSink
from .errors import ConfigurationError
from .loading import load
from .options import DEFAULT_OPTIONS, RunOptions, check_step_size
from .result import Result
from .structure import ParameterSet, SystemStructure
from .system import group_parameters

#: The most steps a run may take (its record would need petabytes long before).
MAX_STEPS = 1e15


class TimeGridWarning(UserWarning):
    """A stop time that is not on the grid t0 + k·h: the run ends at the last point before it."""


def steps_between(start_time: float, stop_time: float, step_size: float) -> int:
    """The number n of steps h from t0 to the stop time: the run's points are t0 + k·h, k = 0 … n.

    The run ends at the last point not after the stop time (within 1e-9 of a
    step): a stop time off that grid gives a `TimeGridWarning`, and one less
    than one step after the start is refused, as are h ≤ 0 and a stop time
    that is not finite.
    """
    check_step_size(step_size)
    if not (math.isfinite(stop_time) and math.isfinite(start_time) and stop_time > start_time):
        raise ConfigurationError(f"stop time {stop_time!r} is refused: it must be after the start "
                                 f"time {start_time!r}")
    steps = (stop_time - start_time) / step_size
    if not steps < MAX_STEPS:  # an inf too: a subnormal step
        raise ConfigurationError(f"step size {step_size!r} is refused: from {start_time!r} to {stop_time!r} s it "
                                 f"makes {steps:.3g} steps, more than {MAX_STEPS:.0e}")
    n = int(math.floor(steps + 1e-9))
    if n < 1:
        raise ConfigurationError(f"stop time {stop_time!r} is refused: it is less than one step "
                                 f"({step_size!r} s) after the start time {start_time!r}")
    if abs(steps - round(steps)) > 1e-9:
        warnings.warn(f"stop time {stop_time!r} is not a whole number of steps of {step_size!r} s after the start: "
                      f"the run ends at t = {start_time + n * step_size!r}", TimeGridWarning, stacklevel=2)
    return n


def steps_per_output(interval: float, step: float) -> int:
    """The output interval in steps; refused unless it is a whole number of steps of the run."""
    k = round(interval / step) if math.isfinite(interval) and interval > 0 else 0
    if k < 1 or abs(k * step - interval) > 1e-9 * interval:
        raise ConfigurationError(f"output interval {interval!r} is refused: it must be a whole number of steps "
                                 f"of {step!r} s")
    return k


def run_grid(structure: SystemStructure, pset: ParameterSet | None,
             options: RunOptions) -> tuple[float, float, int]:
    """A run's start time, step and number of steps: those of ``options``, else the parameter set's and the SSD's.

    An output interval of ``options`` is checked against the step here, before the run.
    """
    start = structure.start_time if options.start_time is None else options.start_time
    stop = options.stop_time if options.stop_time is not None else (
        pset.stop_time if pset and pset.stop_time is not None else structure.stop_time)
    if stop is None:
        raise ConfigurationError("no stop time: give one, or use an SSD with a DefaultExperiment")
    h = structure.step_size if options.step_size is None else options.step_size
    n_steps = steps_between(start, stop, h)
    if options.output_interval is not None:
        steps_per_output(options.output_interval, h)
    return start, h, n_steps


def simulate(system: Path | str, parameter_set: Path | str | None = None, options: RunOptions = DEFAULT_OPTIONS,
             overrides: Mapping[str, object] | None = None, log: LogSink | None = None,
             fmu_dir: Path | str | None = None, allow_external_fmus: bool = False) -> Result:
    """Run the SSP ``system`` once, as ``options`` say, and return every output at every recorded point.

    Parameters
    ----------
    system : path
        An ``.ssp`` archive or an SSD file.
    parameter_set : path or str, optional
        An SSV, or the name of a parameter set the SSD binds or of an SSV in the archive: the
        experiment run instead of what the SSD binds. By default, what the SSD binds, every
        binding in document order (an archive's default experiment).
    options : RunOptions
        The time grid, the interface and its master's settings, the bound and the progress.
    overrides : mapping, optional
        ``{"component.parameter": value}``, applied after the parameter set.
    log : callable, optional
        Receives every FMU log message as (component, status, message); by default they are
        printed to stderr, prefixed with the component.
    fmu_dir : path, optional
        For an SSD outside an archive, the folder holding the FMUs.
    allow_external_fmus : bool
        Load an archive's components whose FMUs lie outside it.

    Raises
    ------
    SimulationError
        When the run stops early; its ``result`` holds the points computed.
    """
    with load(system, parameter_set, fmu_dir, allow_external_fmus) as loaded:
        start, h, n_steps = run_grid(loaded.structure, loaded.parameter_set, options)
        if options.interface == "me":
            from .continuous import ContinuousSystem as master  # scipy's integrators: loaded when asked for
        else:
            from .cosimulation import CoSimulation as master
        running = master(loaded.structure, log if log is not None else _print_log)
        try:
            values = dict(loaded.parameter_set.values) if loaded.parameter_set else {}
            values.update(overrides or {})
            running.initialize(start, start + n_steps * h, group_parameters(running, values))
            return running.run(start, h, n_steps, options)
        finally:
            running.close()


def _print_log(component: str, status: int, message: str) -> None:
    if status < fmi2Error:  # an error's message is in the exception it becomes
        print(f"{component}: {message}", file=sys.stderr)
