"""The Kalman filter with the force-augmented state, eqs. (17) and (19)-(23)."""

from typing import Any

import numpy as np
from quadcosim.fmus import model
from quadcosim.fmus.slave import QuadcosimSlave


class Estimator(QuadcosimSlave):
    """Steady-state Kalman filter estimating ξ and the external force F.

    d ξ̂k/dt = (Ak − L Ck) ξ̂k + Bk u + L y (eq. 23), integrated exactly for
    (u, y) held over each step.  L is the steady-state continuous-time gain,
    ``lqe(Ak, I, Ck, W, V)``, computed at initialisation from this FMU's own
    model parameters, which may differ from the plant's.
    """

    description = "Kalman filter with force-augmented state, eqs. (17) and (19)-(23) of the report"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.parameter("m", 2.0, "kg", "Vehicle mass m of the filter's model", "> 0")
        for axis, inertia in zip("xyz", (0.5, 0.5, 0.9)):
            self.parameter(f"I{axis}", inertia, "kg.m2",
                           f"Moment of inertia about the body {axis} axis, filter's model", "> 0")
        self.parameter("T1", 0.001, "s", "Torque lag T1 of the filter's model, eq. (5)", "> 0")
        self.parameter("T2", 0.001, "s", "Rate-loop time constant T2 of the filter's model, eq. (4)", "> 0")
        self.parameter("g", 9.81, "m/s2", "Gravitational acceleration g of the filter's model", "> 0")
        self.parameter("W_state", 1000.0, "1", "Process noise covariance on each of the 15 vehicle states", "> 0")
        self.parameter("W_force", 1000.0, "1", "Process noise covariance on each force state, eq. (17)", "> 0")
        self.parameter("V_position", 10.0, "1", "Measurement noise covariance on each position channel", "> 0")
        self.parameter("V_attitude", 10.0, "1", "Measurement noise covariance on each attitude channel", "> 0")

        self.inputs("uy", model.INPUT_NAMES + model.MEASUREMENT_NAMES,
                    model.INPUT_UNITS + model.MEASUREMENT_UNITS,
                    ("Commanded thrust deviation T", "Commanded roll rate", "Commanded pitch rate",
                     "Commanded yaw rate")
                    + tuple(f"Measured {n[5:]}" for n in model.MEASUREMENT_NAMES))

        self.xi_hat = np.zeros(model.N_AUGMENTED)
        for name, unit in zip(model.STATE_NAMES, model.STATE_UNITS):
            self.output(name, unit, f"Estimate of the state {name}")
        for name in model.FORCE_NAMES:
            self.output(name, "N", f"Estimate of the external force {name}")
        self.default_run(stop_time=20.0)

    def start(self) -> None:
        system = model.kalman_filter(*(getattr(self, n)
                                       for n in model.VEHICLE_PARAMETERS + model.COVARIANCE_PARAMETERS))
        self._meta.zoh = model.ZohCache(system.A, system.B)
        self.xi_hat = np.zeros(model.N_AUGMENTED)

    def outputs(self) -> np.ndarray:
        """ξ̂k = (ξ̂, F̂)."""
        return self.xi_hat

    def advance(self, t: float, h: float) -> None:
        self.xi_hat = np.dot(self._meta.zoh(h), np.concatenate((self.xi_hat, self.uy)))
