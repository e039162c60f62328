"""The human's push on the vehicle (Section V-C)."""

import numpy as np

from . import declarations, model
from .slave import QuadcosimSlave


class Human(QuadcosimSlave):
    """A constant push F = amplitude for t_start ≤ t < t_end, zero elsewhere."""

    interface = declarations.HUMAN

    def outputs(self) -> np.ndarray:
        amplitude = (self.amplitude_x, self.amplitude_y, self.amplitude_z)
        return model.push(self.time, amplitude, self.t_start, self.t_end)
