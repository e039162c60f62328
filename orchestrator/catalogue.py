"""The experiments quadcosim ships: the parameter sets of `quadcosim.ssp`, by name."""

from __future__ import annotations

from quadcosim.orchestrator.structure import read_ssv

from quadcosim import ssp


def experiments() -> dict[str, str]:
    """Each experiment's name and one-line description, in the report's order."""
    return {p.stem: read_ssv(p).description for p in sorted(ssp.DIR.glob("*.ssv"))}
