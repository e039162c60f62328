"""The human's push on the vehicle (Section V-C)."""

from typing import Any

import numpy as np
from quadcosim.fmus import model
from quadcosim.fmus.slave import QuadcosimSlave


class Human(QuadcosimSlave):
    """A constant push F = amplitude for t_start ≤ t < t_end, zero elsewhere."""

    description = "The human's push: a constant force over a time window"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        for axis in "xyz":
            self.parameter(f"amplitude_{axis}", 0.0, "N", f"Push along {axis} while it lasts", tunable=True)
        self.parameter("t_start", 0.0, "s", "Time the push starts (inclusive)", tunable=True)
        self.parameter("t_end", 0.0, "s", "Time the push ends (exclusive)", tunable=True)
        self.ordered("t_start", "t_end")

        params = ("amplitude_x", "amplitude_y", "amplitude_z", "t_start", "t_end")
        for name in model.FORCE_NAMES:
            self.output(name, "N", f"Push along {name[1]}", initial_depends=params)
        self.default_run(stop_time=20.0)

    def outputs(self) -> np.ndarray:
        amplitude = (self.amplitude_x, self.amplitude_y, self.amplitude_z)
        return model.push(self.time, amplitude, self.t_start, self.t_end)
