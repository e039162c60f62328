"""quadcosim: admittance control for physical human–quadcopter interaction, as FMI co-simulation.

The installed package holds three subpackages, kept in the repository's top-level folders:

- `quadcosim.fmus`: the FMU sources, their mathematics (`quadcosim.fmus.model`) and their builds;
- `quadcosim.orchestrator`: the engine that runs any SSP system of FMUs (`quadcosim.orchestrator.engine`), and
  the study on it: the experiments, their builds and figures, sweeps and the command line;
- `quadcosim.ssp`: the system structure and the experiments' parameter sets.

``quadcosim.simulate`` co-simulates an SSP system (`quadcosim.orchestrator.experiments.simulate`);
``quadcosim.sweep`` runs one over a grid of parameters and noise seeds (`quadcosim.orchestrator.sweep.sweep`).
"""

from pathlib import Path

# In the repository itself (not installed), the subpackages are the folders beside this one.
_REPOSITORY = Path(__file__).resolve().parent.parent
if not (Path(__file__).parent / "orchestrator").is_dir() and (_REPOSITORY / "orchestrator" / "engine").is_dir():
    __path__.append(str(_REPOSITORY))  # noqa: F821 - a package's own __path__

__all__ = ["Result", "RunOptions", "SimulationError", "simulate", "sweep"]


def __getattr__(name: str) -> object:
    """The API, imported when first used: ``import quadcosim`` alone costs nothing (the command line's
    ``--version`` and ``list`` need none of it), and ``quadcosim.sweep`` needs pandas."""
    if name == "sweep":
        from .orchestrator.sweep import sweep

        return sweep
    if name in __all__:
        from . import orchestrator

        return getattr(orchestrator, name)
    raise AttributeError(f"module 'quadcosim' has no attribute {name!r}")


def __dir__() -> list[str]:
    """The module's own names and the lazily imported API, so that tab completion finds ``simulate`` and
    ``sweep`` before they are imported."""
    return sorted({*globals(), *__all__})
