"""A push source that fails mid-run: a stand-in for a third-party FMU that returns fmi2Error."""

from typing import Any

import numpy as np
from quadcosim.fmus.slave import QuadcosimSlave


class FaultyHuman(QuadcosimSlave):
    """The human's interface (outputs Fx, Fy, Fz), refusing every step from ``fail_time`` on."""

    description = "Test double of the human FMU that fails at fail_time"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.parameter("fail_time", 0.5, "s", "Time from which every step fails")
        for name in ("Fx", "Fy", "Fz"):
            self.output(name, "N", f"Push {name} (always zero)")
        self.default_run(stop_time=1.0)

    def outputs(self) -> np.ndarray:
        return np.zeros(3)

    def do_step(self, current_time: float, step_size: float) -> bool:
        if current_time >= self.fail_time - 1e-9:
            self.refuse(f"simulated failure at t = {current_time!r}")
            return False
        return super().do_step(current_time, step_size)
