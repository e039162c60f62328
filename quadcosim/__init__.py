"""quadcosim: admittance control for physical human–quadcopter interaction, as FMI co-simulation.

The installed package holds three subpackages, kept in the repository's top-level folders:

- `quadcosim.fmus`: the FMU sources, their mathematics (`quadcosim.fmus.model`) and their builds;
- `quadcosim.orchestrator`: the master algorithm, the experiments and the command line;
- `quadcosim.ssp`: the system structure and the experiments' parameter sets.

``quadcosim.simulate`` co-simulates an SSP system (`quadcosim.orchestrator.master.simulate`);
``quadcosim.sweep`` runs one over a grid of parameters and noise seeds (`quadcosim.orchestrator.sweep.sweep`).
"""

from pathlib import Path

# In the repository itself (not installed), the subpackages are the folders beside this one.
_REPOSITORY = Path(__file__).resolve().parent.parent
if not (Path(__file__).parent / "orchestrator").is_dir() and (_REPOSITORY / "orchestrator" / "master.py").is_file():
    __path__.append(str(_REPOSITORY))  # noqa: F821 - a package's own __path__

from quadcosim.orchestrator import Result, SimulationError, simulate  # noqa: E402

__all__ = ["Result", "SimulationError", "simulate", "sweep"]


def __getattr__(name: str) -> object:
    """``quadcosim.sweep``, imported when first used (it needs pandas)."""
    if name == "sweep":
        from quadcosim.orchestrator.sweep import sweep

        return sweep
    raise AttributeError(f"module 'quadcosim' has no attribute {name!r}")
