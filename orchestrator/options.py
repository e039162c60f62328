"""The choices that a run, a build and a sweep offer, and their defaults.

The API's functions take them and the command line offers them.  This module imports
nothing but the standard library's ``sys`` and ``pathlib``, so that the command line builds
its parser (and answers ``--version`` and ``--help``) without loading what only a run needs.
"""

import sys
from pathlib import Path

#: The master's algorithms (`quadcosim.orchestrator.master`): ordered, or Jacobi as ecos and libcosim step.
ALGORITHMS = ("ordered", "jacobi")
DEFAULT_ALGORITHM = "ordered"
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
