"""The choices that a run, a build and a sweep offer, and their defaults.

The API's functions take them and the command line offers them.  This module imports
nothing but the standard library's ``sys``, ``time`` and ``pathlib``, so that the command line builds
its parser (and answers ``--version`` and ``--help``) without loading what only a run needs.
"""

import sys
import time
from pathlib import Path

#: The master's algorithms (`quadcosim.orchestrator.master`): ordered, or Jacobi as ecos and libcosim step.
ALGORITHMS = ("ordered", "jacobi")
DEFAULT_ALGORITHM = "ordered"
#: The integration methods of `solve_ivp` the continuous-time master takes: implicit ones (the loop is stiff:
#: the estimator's fast poles), LSODA, which switches to one where it is, and two explicit ones.  Radau is the
#: default: the only one that runs every experiment at its pace (LSODA and BDF crawl on fig. 4's spiral).
INTEGRATION_METHODS = ("Radau", "BDF", "LSODA", "RK45", "DOP853")
DEFAULT_INTEGRATION_METHOD = "Radau"
#: The file formats a run can be written in, by their name's ending.
FORMATS = ("csv", "csv.gz", "parquet")
#: The formats of a sweep's table.
TABLE_FORMATS = ("csv", "parquet")
#: Where ``quadcosim build`` writes, unless told otherwise.
DEFAULT_BUILD = Path("build/fmus")
DEFAULT_NATIVE_BUILD = Path("build/native")
#: The built-in metrics of a sweep, functions of `quadcosim.orchestrator.metrics` by these names.
METRICS = ("peak_displacement", "final_displacement", "rms_tracking_error", "switch_delay", "peak_force_estimate",
           "force_estimation_rms", "settling_time")
#: The CSVs of ``paper`` hold one point every 10 ms: a tenth of the size, and what a figure needs.
PAPER_OUTPUT_INTERVAL = 0.01


def on_a_terminal() -> bool:
    """Whether progress is shown by default: stdout and stderr are both a terminal."""
    return sys.stdout.isatty() and sys.stderr.isatty()


#: Wall time between the lines of `ProgressLines`.
PROGRESS_LINE_SECONDS = 10.0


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
