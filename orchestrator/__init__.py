"""quadcosim's master algorithm, SSP reading, experiments and command line.

`simulate` co-simulates an SSP system; see `orchestrator.master`.
"""

from orchestrator.master import SimulationError, simulate
from orchestrator.result import Result

__all__ = ["Result", "SimulationError", "simulate"]
