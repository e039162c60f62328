"""The Kalman filter with the force-augmented state, eqs. (17) and (19)-(23)."""

from typing import Any

import numpy as np

from . import declarations, model
from .slave import QuadcosimSlave


class Estimator(QuadcosimSlave):
    """Steady-state Kalman filter estimating ξ and the external force F.

    d ξ̂k/dt = (Ak − L Ck) ξ̂k + Bk u + L y (eq. 23), integrated exactly for
    (u, y) held over each step.  L is the steady-state continuous-time gain,
    ``lqe(Ak, I, Ck, W, V)``, computed at initialisation from this FMU's own
    model parameters, which may differ from the plant's.
    """

    interface = declarations.ESTIMATOR

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.xi_hat = np.zeros(model.N_AUGMENTED)

    def derive(self) -> None:
        system = model.kalman_filter(*(getattr(self, n)
                                       for n in model.VEHICLE_PARAMETERS + model.COVARIANCE_PARAMETERS))
        self._meta.zoh = model.ZohCache(system.A, system.B)

    def start(self) -> None:
        self.xi_hat = np.zeros(model.N_AUGMENTED)

    def outputs(self) -> np.ndarray:
        """ξ̂k = (ξ̂, F̂)."""
        return self.xi_hat

    def advance(self, t: float, h: float) -> None:
        self.xi_hat = np.dot(self._meta.zoh(h), np.concatenate((self.xi_hat, self.uy)))
