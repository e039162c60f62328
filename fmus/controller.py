"""The position and attitude controller, eqs. (9), (10), (13), (14) and (24)."""

from typing import Any

import numpy as np
from quadcosim.fmus import model
from quadcosim.fmus.slave import QuadcosimSlave


class Controller(QuadcosimSlave):
    """Backstepping-like near-hover controller, u = K_ξ ξ̂ + K_r r (eq. 24).

    A static map: every output is a direct feed-through of the inputs.
    """

    description = "Position and attitude controller, eqs. (9), (10), (13) and (14) of the report"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        defaults = dict(kxp=20.0, kyp=20.0, kzp=20.0, kxd=10.0, kyd=10.0, kzd=10.0,
                        kphi=20.0, ktheta=20.0, kpsi=1.0)
        units = dict(kxp="1/s2", kyp="1/s2", kzp="1/s2", kxd="1/s", kyd="1/s", kzd="1/s",
                     kphi="1/s", ktheta="1/s", kpsi="1/s")
        texts = dict(kxp="Position gain on x, eq. (13)", kyp="Position gain on y",
                     kzp="Position gain on z, eq. (9)", kxd="Velocity gain on x, eq. (13)",
                     kyd="Velocity gain on y", kzd="Velocity gain on z, eq. (9)",
                     kphi="Roll gain", ktheta="Pitch gain, eq. (14)", kpsi="Yaw gain, eq. (10)")
        for name in model.GAIN_NAMES:
            self.parameter(name, defaults[name], units[name], texts[name], tunable=True)
        self.parameter("m", 2.0, "kg", "Vehicle mass m used by eq. (9)", "> 0", tunable=True)
        self.parameter("g", 9.81, "m/s2", "Gravitational acceleration g used by eq. (13)", "> 0",
                       tunable=True)
        self.boolean_parameter("acc_feedforward", False,
                               "Add the feed-forward terms of eqs. (9), (13), (14) as printed "
                               "(off in the authors' code)")
        self.boolean_parameter("reference_rate", False,
                               "Feed the reference's rate into the velocity errors, eqs. (9) and (13) as printed "
                               "(on for the controller tested alone, Fig. 4); off: eq. (24) with X_r alone, "
                               "the vehicle's own velocity damped, as the authors ran Figs. 6-8")

        reference_units = model.TRAJECTORY_UNITS + ("rad",)
        self.inputs("xi_r", model.STATE_NAMES + model.CONTROLLER_REFERENCE_NAMES,
                    model.STATE_UNITS + reference_units,
                    tuple(f"Estimated state {n}" for n in model.STATE_NAMES)
                    + tuple(f"Modified reference {n[:-1]}" for n in model.REFERENCE_NAMES)
                    + ("Yaw reference psi_r",))

        # Dependencies are structural: the non-zeros of eq. (24) for any gains.
        K_xi, K_r = model.controller_gains(*([1.0] * 9), m=1.0, g=1.0, acc_feedforward=True,
                                          reference_rate=True)
        pattern = np.hstack([K_xi, K_r]) != 0
        inputs = model.STATE_NAMES + model.CONTROLLER_REFERENCE_NAMES
        texts = ("Thrust deviation T, eq. (9)", "Roll rate command p_cmd",
                 "Pitch rate command q_cmd, eq. (14)", "Yaw rate command r_cmd, eq. (10)")
        for row, (name, unit, text) in enumerate(zip(model.INPUT_NAMES, model.INPUT_UNITS, texts)):
            depends = tuple(n for n, used in zip(inputs, pattern[row]) if used)
            self.output(name, unit, text, depends=depends,
                        initial_depends=(*model.GAIN_NAMES, "m", "g", "acc_feedforward", "reference_rate"))
        self.gains_for = None
        self.gains = np.zeros((4, len(inputs)))
        self.default_run(stop_time=20.0)

    def outputs(self) -> np.ndarray:
        """u = K_ξ ξ̂ + K_r r, eq. (24)."""
        if self.gains_for != self.parameter_changes:
            values = [getattr(self, n) for n in model.GAIN_NAMES]
            self.gains = np.hstack(model.controller_gains(*values, self.m, self.g, self.acc_feedforward,
                                                                self.reference_rate))
            self.gains_for = self.parameter_changes
        return np.dot(self.gains, self.xi_r)
