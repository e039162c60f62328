"""A push source whose output is the communication point of its last step: what the master told it."""

from typing import Any

import numpy as np

from quadcosim.fmus.interface import Interface, output
from quadcosim.fmus.slave import QuadcosimSlave


class ClockHuman(QuadcosimSlave):
    """The human's interface: Fx is the currentCommunicationPoint of the last doStep (0 before any), Fy, Fz zero."""

    interface = Interface("ClockHuman", "Test double of the human FMU that outputs its last communication point", [
        *(output(name, "N", f"Push {name}") for name in ("Fx", "Fy", "Fz")),
    ], stop_time=1.0)

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.point = 0.0

    def outputs(self) -> np.ndarray:
        return np.array([self.point, 0.0, 0.0])

    def advance(self, t: float, h: float) -> None:
        self.point = t
