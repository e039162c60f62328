"""The desired trajectory X_d(t) of the experiments (Section V)."""

from typing import Any

import numpy as np
from quadcosim.fmus import model
from quadcosim.fmus.slave import QuadcosimSlave


class Trajectory(QuadcosimSlave):
    """A fixed point, or a circle (a spiral with a climb rate), and its derivatives."""

    description = "Desired trajectory X_d(t) with its first and second derivatives"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.integer_parameter("mode", model.TRAJECTORY_POINT,
                               "0: fixed point (px, py, pz); 1: circle of radius and omega about "
                               "(cx, cy, cz), climbing at climb", choices=(0, 1))
        for axis in "xyz":
            self.parameter(f"p{axis}", 0.0, "m", f"Fixed point, {axis} coordinate", tunable=True)
        for axis in "xyz":
            self.parameter(f"c{axis}", 0.0, "m", f"Centre of the circle, {axis} coordinate", tunable=True)
        self.parameter("radius", 1.0, "m", "Radius of the circle", tunable=True)
        self.parameter("omega", 1.0, "rad/s", "Angular rate along the circle", tunable=True)
        self.parameter("climb", 0.0, "m/s", "Rate along z (non-zero: a spiral, Fig. 4)", tunable=True)
        self.parameter("yaw", 0.0, "rad", "Desired yaw psi_d", tunable=True)

        params = ("mode", "px", "py", "pz", "cx", "cy", "cz", "radius", "omega", "climb")
        for name, unit in zip(model.DESIRED_NAMES, model.TRAJECTORY_UNITS):
            self.output(name, unit, f"Desired trajectory {name[:-1]}", initial_depends=params)
        self.output("psid", "rad", "Desired yaw psi_d", initial_depends=("yaw",))
        self.default_run(stop_time=50.0)

    def outputs(self) -> np.ndarray:
        """X_d, Ẋ_d, Ẍ_d at the current time, then ψ_d."""
        out = np.empty(10)
        out[:9] = model.desired_trajectory(self.time, self.mode, (self.px, self.py, self.pz),
                                           (self.cx, self.cy, self.cz), self.radius, self.omega, self.climb)
        out[9] = self.yaw
        return out
