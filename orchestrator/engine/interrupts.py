"""Signals during a run: SIGINT and SIGTERM noted and acted on between two chunks, unless the process ignores
them."""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable


def handle_unless_ignored(number: int, handler: Callable[[int, object], None]) -> object | None:
    """Handle signal ``number`` with ``handler`` and return the handler it had, unless the process ignores it:
    then leave it ignored and return None.  A job a shell starts in the background, without job control,
    ignores SIGINT, as does every process it starts: the user asked it to run on through a Ctrl-C."""
    if signal.getsignal(number) is signal.SIG_IGN:
        return None
    return signal.signal(number, handler)


class Interrupts:
    """While a run lasts, SIGINT and SIGTERM are noted, and the run stops between two chunks.

    So no signal lands inside an FMU's code (a pythonfmu FMU would report it as
    its own fmi2Fatal), and the points computed are kept.  A second signal
    interrupts at once.  Outside the main thread, signals are left alone, and so
    is a signal the process ignores (`handle_unless_ignored`).
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __enter__(self) -> Interrupts:
        self.received: int | None = None
        self._previous = {}
        if threading.current_thread() is threading.main_thread():
            for number in self.SIGNALS:
                previous = handle_unless_ignored(number, self._note)
                if previous is not None:
                    self._previous[number] = previous
        return self

    def _note(self, number: int, frame: object) -> None:
        if self.received is not None:
            raise KeyboardInterrupt
        self.received = number

    def __exit__(self, *exc: object) -> None:
        for number, handler in self._previous.items():
            signal.signal(number, handler)
