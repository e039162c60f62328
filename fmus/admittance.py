"""The admittance controller, eqs. (15), (16) and (25)-(28)."""

from typing import Any

import numpy as np
from quadcosim.fmus import model
from quadcosim.fmus.slave import QuadcosimSlave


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

    description = "Admittance controller, eqs. (15), (16) and (25)-(28) of the report"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        for axis in "xyz":
            self.parameter(f"M{axis}", 2.0, "kg", f"Apparent inertia along {axis}", "> 0")
        for axis in "xyz":
            self.parameter(f"D{axis}", 0.9, "N.s/m", f"Desired damping along {axis}", ">= 0")
        for axis in "xyz":
            self.parameter(f"K{axis}", 0.9, "N/m", f"Desired stiffness along {axis} (0: no return)", ">= 0")
        self.parameter("threshold", 0.3, "N", "Force threshold of the switch", ">= 0", tunable=True)
        self.integer_parameter("switch_mode", model.SWITCH_POSITIVE,
                               "Switch rule: 0 per axis F_i > threshold (authors' code); "
                               "1 per axis |F_i| > threshold; 2 norm above threshold for longer "
                               "than dwell (ECC 2013), same rule to switch off",
                               choices=model.SWITCH_MODES)
        self.parameter("dwell", 0.3, "s", "Dwell time of switch rule 2", ">= 0", tunable=True)
        self.boolean_parameter("bypass", False, "Pass the desired trajectory straight through (Figs. 3, 4)")
        self.boolean_parameter("track_desired_motion", False,
                               "Eq. (15) with the desired velocity and acceleration, starting on X_d; "
                               "off: eq. (16) with Xd' = Xd'' = 0, as the authors ran it")
        for axis in "xyz":
            self.parameter(f"{axis}r0", 0.0, "m", f"Initial reference {axis}_r(t0) without track_desired_motion: "
                           "the vehicle's initial position")

        self.inputs("u_ad", model.DESIRED_NAMES + model.FORCE_NAMES, model.TRAJECTORY_UNITS + ("N",) * 3,
                    tuple(f"Desired trajectory {n[:-1]}" for n in model.DESIRED_NAMES)
                    + tuple(f"Estimated external force {n}" for n in model.FORCE_NAMES))

        self.xi_ad = np.zeros(6)
        for i, (name, unit) in enumerate(zip(model.REFERENCE_NAMES, model.TRAJECTORY_UNITS)):
            axis = i % 3
            desired = model.DESIRED_NAMES[i]
            if i < 6:
                # State-like, but equal to its input under bypass; at t0 it starts on X_d.
                depends = (desired,)
            else:
                depends = tuple(model.DESIRED_NAMES[axis::3]) + (model.FORCE_NAMES[axis],)
            self.output(name, unit, f"Modified reference {name[:-1]}", depends=depends,
                        initial_depends=self._parameters_of(axis, "bypass"))
        for name in model.FORCE_NAMES:
            self.output(f"{name}_applied", "N", f"Force {name} after the switch, seen by the admittance",
                        depends=(name,), initial_depends=("threshold", "switch_mode", "bypass"))
        self.default_run(stop_time=20.0)

    @staticmethod
    def _parameters_of(axis: int, *others: str) -> tuple[str, ...]:
        """The parameters an initial output along ``axis`` depends on."""
        name = "xyz"[axis]
        return (f"M{name}", f"D{name}", f"K{name}", f"{name}r0", "threshold", "switch_mode",
                "track_desired_motion", *others)

    def start(self) -> None:
        system = model.admittance_system(self.per_axis("M{}"), self.per_axis("D{}"), self.per_axis("K{}"),
                                         self.track_desired_motion)
        # [C D] on (ξ_ad, u_ad), and rows that pass the switched force through: every output in one product
        passed = np.hstack([np.zeros((3, 15)), np.eye(3)])
        self._meta.output_map = np.vstack([np.hstack([system.C, system.D]), passed])
        self._meta.zoh = model.ZohCache(system.A, system.B)
        self._meta.operand = np.empty(18)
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
