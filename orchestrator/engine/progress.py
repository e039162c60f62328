"""Progress of a long run or sweep: a bar on a terminal, a line now and then off one."""

from __future__ import annotations

import sys
import time


def on_a_terminal() -> bool:
    """Whether progress is shown by default: stdout and stderr are both a terminal."""
    return sys.stdout.isatty() and sys.stderr.isatty()


#: Wall time between the lines of `ProgressLines`.
PROGRESS_LINE_SECONDS = 10.0
#: Runs of at least this many points show their progress by default.
LONG_RUN_POINTS = 2_000


class ProgressLines:
    """Progress off a terminal (a log, a pipe): a line on stderr every `PROGRESS_LINE_SECONDS` of wall time,
    so that a long run or sweep is seen to go on, and a short one prints nothing.

    ``total`` counts in updates; ``scale`` turns a count into ``unit`` (a step into simulated seconds).
    """

    def __init__(self, total: int, label: str, unit: str, scale: float = 1.0) -> None:
        self.total, self.label, self.unit, self.scale = total, label, unit, scale
        self.done = 0
        self.started = self.last = time.monotonic()

    def update(self, count: int) -> None:
        self.done += count
        now = time.monotonic()
        if now - self.last >= PROGRESS_LINE_SECONDS:
            self.last = now
            done, total = min(self.done, self.total) * self.scale, self.total * self.scale  # points, not steps
            print(f"quadcosim: {self.label}: {done:g} of {total:g} {self.unit}, {100 * done / total:.0f} % after "
                  f"{now - self.started:.0f} s", file=sys.stderr, flush=True)

    def close(self) -> None:
        """Nothing to close: the lines are written as they come."""


class ProgressBar:
    """A progress bar in simulated seconds, with the speed in × real time and the time left (tqdm)."""

    def __init__(self, n_steps: int, step_size: float, label: str | None) -> None:
        from tqdm import tqdm

        self.step_size = step_size
        self.bar = tqdm(total=round(n_steps * step_size, 9), unit="s", desc=label, leave=False, file=sys.stderr,
                        bar_format="{desc}{percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} s simulated "
                                   "[{elapsed}<{remaining}{postfix}]")

    def update(self, steps: int) -> None:
        self.bar.update(steps * self.step_size)
        elapsed = self.bar.format_dict["elapsed"]
        if elapsed > 0:
            self.bar.set_postfix_str(f"{self.bar.n / elapsed:.0f}× real time", refresh=False)

    def close(self) -> None:
        self.bar.close()


def run_progress(n_steps: int, step_size: float, progress: bool | None,
                 label: str | None) -> ProgressBar | ProgressLines | None:
    """A run's progress over ``n_steps`` of ``step_size``: by default (None), a bar on a terminal or lines off
    one for a long run, nothing for a short one; True: a bar; False: nothing."""
    if progress is None and n_steps >= LONG_RUN_POINTS:
        if on_a_terminal():
            return ProgressBar(n_steps, step_size, label)
        return ProgressLines(n_steps, (label or "").strip() or "run", "s simulated", step_size)
    return ProgressBar(n_steps, step_size, label) if progress else None
