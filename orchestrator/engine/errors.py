"""Errors that a user's input can cause.  The CLI prints them in one line, without a traceback."""

from __future__ import annotations

import difflib
from collections.abc import Iterable


def suggest(name: str, known: Iterable[str]) -> str:
    """``"; did you mean a, b?"`` for the names of ``known`` closest to ``name``, or ``""``, for the errors that
    refuse an unknown name."""
    matcher = difflib.SequenceMatcher(b=name)
    scored = []
    for candidate in known:
        matcher.set_seq1(candidate)
        if matcher.ratio() >= 0.5:
            scored.append((matcher.ratio(), candidate))
    # the closest first; names as close as each other in the order they are known in (Kx, Ky, Kz)
    close = [candidate for _, candidate in sorted(scored, key=lambda pair: -pair[0])[:3]]
    return f"; did you mean {', '.join(close)}?" if close else ""


class UserError(Exception):
    """Base of the errors whose message is meant for the user."""


class ConfigurationError(UserError, ValueError):
    """An unknown experiment, component or parameter, a bad value, or a bad step or stop time."""


class InterfaceError(ConfigurationError):
    """An FMU that does not offer the FMI interface a run asks for: ``interface``, ``"cs"`` or ``"me"``."""

    def __init__(self, message: str, interface: str) -> None:
        super().__init__(message)
        self.interface = interface


class SimulationError(UserError, RuntimeError):
    """A run that stopped early.  ``result`` (a `quadcosim.orchestrator.engine.result.Result`) holds what was
    computed up to then.

    ``signal`` is the number of the signal (SIGINT, SIGTERM) that interrupted it, if one did.
    """

    def __init__(self, message: str, result: object, signal: int | None = None) -> None:
        super().__init__(message)
        self.result, self.signal = result, signal


class Diverged(SimulationError):
    """A run stopped because a recorded signal was not finite or left its bound."""

