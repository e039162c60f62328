"""A push source that fails mid-run: a stand-in for a third-party FMU that returns fmi2Error."""

import numpy as np

from quadcosim.fmus.interface import Interface, output, real
from quadcosim.fmus.slave import QuadcosimSlave


class FaultyHuman(QuadcosimSlave):
    """The human's interface (outputs Fx, Fy, Fz), refusing every step from ``fail_time`` on."""

    interface = Interface("FaultyHuman", "Test double of the human FMU that fails at fail_time", [
        real("fail_time", 0.5, "s", "Time from which every step fails"),
        *(output(name, "N", f"Push {name} (always zero)") for name in ("Fx", "Fy", "Fz")),
    ], stop_time=1.0)

    def outputs(self) -> np.ndarray:
        return np.zeros(3)

    def do_step(self, current_time: float, step_size: float) -> bool:
        if current_time >= self.fail_time - 1e-9:
            self.refuse(f"simulated failure at t = {current_time!r}")
            return False
        return super().do_step(current_time, step_size)
