"""Running an SSP system once: its time grid, its parameters, and the master that runs it.

`simulate` loads a system (an ``.ssp`` archive or an SSD) once, instantiates
its FMUs for the interface `RunOptions` names, sets the parameter set and the
overrides, initialises and runs it, and closes it.  `LoadedSystem` keeps a
co-simulated system loaded for many runs (a sweep's, an interactive page's).
It knows systems and FMUs only: what an experiment's name means is the study's
business.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping
from contextlib import ExitStack
from pathlib import Path

from fmpy.fmi2 import fmi2Error

from .component import LogSink
from .errors import ConfigurationError
from .grid import communication_point, steps_between, steps_per_output
from .loading import load
from .options import DEFAULT_OPTIONS, RunOptions
from .result import Result
from .structure import ParameterSet, SystemStructure
from .system import group_parameters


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
            running.initialize(start, communication_point(start, h, n_steps), group_parameters(running, values))
            return running.run(start, h, n_steps, options)
        finally:
            running.close()


class LoadedSystem:
    """A system co-simulated many times: loaded and its FMUs instantiated once, and reset (``fmiXReset``) between
    runs, so that a run costs its loop, not an unpacking and a load.

    Each `run` is `simulate`'s run of the same system, parameter set and overrides.  An FMU that failed may not
    reset: after a run raises, `close` it and load the system anew.  Not for two threads at once.
    """

    def __init__(self, system: Path | str, parameter_set: Path | str | None = None, log: LogSink | None = None,
                 running: bool = True) -> None:
        from .cosimulation import CoSimulation

        with ExitStack() as stack:
            loaded = stack.enter_context(load(system, parameter_set, running=running))
            self.structure, self.parameter_set = loaded.structure, loaded.parameter_set
            self.cosimulation = CoSimulation(self.structure, log if log is not None else _print_log)
            stack.callback(self.cosimulation.close)
            self._opened = stack.pop_all()
        self._used = False

    def run(self, options: RunOptions = DEFAULT_OPTIONS, overrides: Mapping[str, object] | None = None) -> Result:
        """Run once, as `simulate` would with these ``options`` (co-simulation) and ``overrides``."""
        if self._used:
            self.cosimulation.reset()
        self._used = True
        start, h, n_steps = run_grid(self.structure, self.parameter_set, options)
        values = {**(self.parameter_set.values if self.parameter_set else {}), **(overrides or {})}
        self.cosimulation.initialize(start, communication_point(start, h, n_steps),
                                     group_parameters(self.cosimulation, values))
        return self.cosimulation.run(start, h, n_steps, options)

    def close(self) -> None:
        """Free the FMUs and the unpacked archive's hold (again: nothing)."""
        self._opened.close()


def _print_log(component: str, status: int, message: str) -> None:
    if status < fmi2Error:  # an error's message is in the exception it becomes
        print(f"{component}: {message}", file=sys.stderr)
