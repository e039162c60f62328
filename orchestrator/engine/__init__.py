"""The engine: runs any SSP system of FMI 2.0 and 3.0 FMUs, and knows nothing of the study.

One module per concept, each importing only those below it:

- `options`: a run's settings (`RunOptions`), validated once;
- `structure`: reading and writing SSD, SSV and ``.ssp`` files;
- `grid`: a run's time grid, its decimal communication points;
- `loading`: an archive unpacked and a system read with its parameter set;
- `component`: one FMU instance, a class per FMI version (`component.open_component`);
- `system`: what both masters share (`System`): ordering, signals, initialisation, reset and close;
- `cosimulation` and `continuous`: the fixed-step master and the continuous-time master;
- `stepping` and ``_stepping.c``: the fixed-step master's inner loop, compiled or in Python;
- `result` and ``_csv_writer.c``: the recorded signals and their files;
- `simulation`: `simulate`, a system run once.

The study (`quadcosim.orchestrator`) names experiments, builds the FMUs and draws figures on top of it.
"""

__all__ = ["Result", "RunOptions", "SimulationError", "simulate"]


def __getattr__(name: str) -> object:
    """The API, imported when first used, so that a light submodule (`options`) loads alone."""
    if name == "Result":
        from .result import Result

        return Result
    if name == "RunOptions":
        from .options import RunOptions

        return RunOptions
    if name == "SimulationError":
        from .errors import SimulationError

        return SimulationError
    if name == "simulate":
        from .simulation import simulate

        return simulate
    raise AttributeError(f"module 'quadcosim.orchestrator.engine' has no attribute {name!r}")
