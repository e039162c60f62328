"""quadcosim's master algorithm, SSP reading, experiments and command line.

`simulate` co-simulates an SSP system; see `quadcosim.orchestrator.master`.
"""

__all__ = ["Result", "SimulationError", "simulate"]


def __getattr__(name: str) -> object:
    """The API, imported when first used, so that a light submodule (the command line's) loads alone."""
    if name == "Result":
        from .result import Result

        return Result
    if name in __all__:
        from . import master

        return getattr(master, name)
    raise AttributeError(f"module 'quadcosim.orchestrator' has no attribute {name!r}")
