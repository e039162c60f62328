"""The admittance controller, eqs. (15), (16) and (25)-(28)."""

from typing import Any

import numpy as np

from . import declarations, model
from .slave import QuadcosimSlave


class Admittance(QuadcosimSlave):
    """Mass-spring-damper admittance that bends the desired trajectory under a push.

    By default eq. (16) as the authors ran it: M Ẍ_r + D Ẋ_r + K (X_r − X_d) = F̃,
    with the sign of the authors' files (``docs/model.md``) (the reference yields towards the push)
    and F̃ the estimated force after the switch of Section V-C.  The reference
    starts at rest at (xr0, yr0, zr0), the vehicle's initial position.

    With ``track_desired_motion``, eq. (15) with the derivatives of X_d:
    M (Ẍ_r − Ẍ_d) + D (Ẋ_r − Ẋ_d) + K (X_r − X_d) = F̃, and the reference starts
    on the desired trajectory, X_r(t0) = X_d(t0), Ẋ_r(t0) = Ẋ_d(t0).
    """

    interface = declarations.ADMITTANCE

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.xi_ad = np.zeros(6)

    def derive(self) -> None:
        system = model.admittance_system(self.per_axis("M{}"), self.per_axis("D{}"), self.per_axis("K{}"),
                                         self.track_desired_motion)
        # [C D] on (ξ_ad, u_ad), and rows that pass the switched force through: every output in one product
        passed = np.hstack([np.zeros((3, 15)), np.eye(3)])
        self._meta.output_map = np.vstack([np.hstack([system.C, system.D]), passed])
        self._meta.zoh = model.ZohCache(system.A, system.B)
        self._meta.operand = np.empty(18)

    def start(self) -> None:
        self.xi_ad = model.initial_reference(self.u_ad[0:6], self.per_axis("{}r0"), self.track_desired_motion)
        self.switch = model.DwellSwitch()

    def per_axis(self, pattern: str) -> np.ndarray:
        """The parameters named ``pattern.format(axis)`` for x, y, z."""
        return np.array([getattr(self, pattern.format(axis)) for axis in "xyz"])

    def applied_force(self) -> np.ndarray:
        if self.bypass:
            return np.zeros(3)
        return model.switch_force(self.u_ad[9:12], self.threshold, self.switch_mode, self.switch.on)

    def operand(self, applied: np.ndarray) -> np.ndarray:
        """(ξ_ad, X_d, Ẋ_d, Ẍ_d, F̃): what the maps of eq. (15) act on, in one reused array."""
        w = self._meta.operand
        w[:6], w[6:15], w[15:] = self.xi_ad, self.u_ad[0:9], applied
        return w

    def outputs(self) -> np.ndarray:
        """(X_r, v_r, a_r) and the switched force; a_r is fed through from the current inputs."""
        if self.bypass:
            return np.concatenate((self.u_ad[0:9], np.zeros(3)))
        return np.dot(self._meta.output_map, self.operand(self.applied_force()))

    def advance(self, t: float, h: float) -> None:
        if self.bypass:
            return
        self.xi_ad = np.dot(self._meta.zoh(h), self.operand(self.applied_force()))
        if self.switch_mode == model.SWITCH_DWELL:
            self.switch.advance(self.u_ad[9:12], self.threshold, self.dwell, h)
