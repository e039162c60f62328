"""A push source that sends its own process a signal mid-run: a user's Ctrl-C (or a SIGTERM), on cue."""

import os
from typing import Any

import numpy as np

from quadcosim.fmus.interface import Interface, integer, output, real
from quadcosim.fmus.slave import QuadcosimSlave


class SignallingHuman(QuadcosimSlave):
    """The human's interface (outputs Fx, Fy, Fz, always zero); at ``signal_time`` it raises ``signal``."""

    interface = Interface("SignallingHuman", "Test double of the human FMU that signals its process at signal_time", [
        real("signal_time", 0.5, "s", "Time of the signal"),
        integer("signal", 2, "The signal's number (2: SIGINT, 15: SIGTERM)"),
        *(output(name, "N", f"Push {name} (always zero)") for name in ("Fx", "Fy", "Fz")),
    ], stop_time=1.0)

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.sent = False

    def outputs(self) -> np.ndarray:
        return np.zeros(3)

    def advance(self, t: float, h: float) -> None:
        if t >= self.signal_time - 1e-9 and not self.sent:
            self.sent = True
            os.kill(os.getpid(), self.signal)
