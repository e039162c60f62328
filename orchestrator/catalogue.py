"""The experiments quadcosim ships: the parameter sets of `quadcosim.ssp`, by name, in the report's order."""

from __future__ import annotations

from pathlib import Path

from .. import ssp
from .engine.errors import ConfigurationError, suggest
from .engine.structure import ParameterSet, read_ssv


def _files() -> list[Path]:
    return sorted(ssp.DIR.glob("*.ssv"))


def names() -> list[str]:
    """The experiments' names, without reading their files."""
    return [p.stem for p in _files()]


def check(name: str) -> str:
    """``name``, if it is a shipped experiment; else the error that lists them, with the closest."""
    if name not in names():
        raise ConfigurationError(f"unknown experiment {name!r}{suggest(name, names())}; the experiments are "
                                 f"{', '.join(names())}")
    return name


def parameter_sets() -> dict[str, ParameterSet]:
    """Each experiment's parameter set, read and checked."""
    return {p.stem: read_ssv(p) for p in _files()}


def experiments() -> dict[str, str]:
    """Each experiment's name and one-line description."""
    return {name: pset.description for name, pset in parameter_sets().items()}
