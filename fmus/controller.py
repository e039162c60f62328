"""The position and attitude controller, eqs. (9), (10), (13), (14) and (24)."""

from typing import Any

import numpy as np

from . import declarations, model
from .slave import QuadcosimSlave


class Controller(QuadcosimSlave):
    """Backstepping-like near-hover controller, u = K_ξ ξ̂ + K_r r (eq. 24).

    A static map: every output is a direct feed-through of the inputs.
    """

    interface = declarations.CONTROLLER

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.gains_for = None
        self.gains = np.zeros((4, len(model.STATE_NAMES + model.CONTROLLER_REFERENCE_NAMES)))

    def outputs(self) -> np.ndarray:
        """u = K_ξ ξ̂ + K_r r, eq. (24)."""
        if self.gains_for != self.parameter_changes:
            values = [getattr(self, n) for n in model.GAIN_NAMES]
            self.gains = np.hstack(model.controller_gains(*values, self.m, self.g, self.acc_feedforward,
                                                                self.reference_rate))
            self.gains_for = self.parameter_changes
        return np.dot(self.gains, self.xi_r)
