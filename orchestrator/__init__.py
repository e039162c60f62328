"""quadcosim's master algorithm, SSP reading, experiments and command line.

`simulate` co-simulates an SSP system; see `quadcosim.orchestrator.master`.
"""

from quadcosim.orchestrator.master import SimulationError, simulate
from quadcosim.orchestrator.result import Result

__all__ = ["Result", "SimulationError", "simulate"]
