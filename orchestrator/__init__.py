"""The study on top of the engine: the report's experiments, their builds, figures, sweeps and command line.

`quadcosim.orchestrator.engine` runs any SSP system of FMUs; the modules here
name the experiments (`catalogue`, `experiments`), build their FMUs and archives
(`builds`, `container`), measure and draw them (`metrics`, `figures`,
`reference`), sweep them (`sweep`) and serve them on the command line (`cli`).
`simulate` co-simulates an SSP system or a shipped experiment: see
`quadcosim.orchestrator.experiments.simulate`.
"""

__all__ = ["Result", "RunOptions", "SimulationError", "simulate"]


def __getattr__(name: str) -> object:
    """The API, imported when first used, so that a light submodule (the command line's) loads alone."""
    if name == "simulate":
        from .experiments import simulate

        return simulate
    if name in __all__:
        from . import engine

        return getattr(engine, name)
    raise AttributeError(f"module 'quadcosim.orchestrator' has no attribute {name!r}")
