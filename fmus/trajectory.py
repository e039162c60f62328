"""The desired trajectory X_d(t) of the experiments (Section V)."""

import numpy as np

from . import declarations, model
from .slave import QuadcosimSlave


class Trajectory(QuadcosimSlave):
    """A fixed point, or a circle (a spiral with a climb rate), and its derivatives."""

    interface = declarations.TRAJECTORY

    def outputs(self) -> np.ndarray:
        """X_d, Ẋ_d, Ẍ_d at the current time, then ψ_d."""
        out = np.empty(10)
        out[:9] = model.desired_trajectory(self.time, self.mode, (self.px, self.py, self.pz),
                                           (self.cx, self.cy, self.cz), self.radius, self.omega, self.climb)
        out[9] = self.yaw
        return out
