"""The study's own choices and their defaults: where builds go, a sweep's metrics and table, paper's CSVs.

A run's settings are the engine's (`quadcosim.orchestrator.engine.options`).  This module imports
nothing but the standard library's ``pathlib``, so that the command line builds its parser (and
answers ``--version`` and ``--help``) without loading what only a run needs.
"""

from pathlib import Path

#: The formats of a sweep's table.
TABLE_FORMATS = ("csv", "parquet")
#: Where ``quadcosim build`` writes, unless told otherwise.
DEFAULT_BUILD = Path("quadcosim-build/fmus")
DEFAULT_NATIVE_BUILD = Path("quadcosim-build/native")
#: The built-in metrics of a sweep, functions of `quadcosim.orchestrator.metrics` by these names.
METRICS = ("peak_displacement", "final_displacement", "rms_tracking_error", "switch_delay", "peak_force_estimate",
           "force_estimation_rms", "settling_time")
#: The CSVs of ``paper`` hold one point every 10 ms: a tenth of the size, and what a figure needs.
PAPER_OUTPUT_INTERVAL = 0.01
