"""The quadrotor: the linear near-hover model of eqs. (1)-(6) and (18)."""

from typing import Any

import numpy as np
from quadcosim.fmus import model
from quadcosim.fmus.slave import QuadcosimSlave

_MEASURED = np.array(model.MEASURED_STATES)


class Plant(QuadcosimSlave):
    """Linear near-hover quadrotor with Gaussian position and attitude measurements.

    ξ̇ = A ξ + B u + E F and y = C ξ + v (eq. 18), integrated exactly for
    inputs held over each communication step.  v is drawn afresh every
    ``noise_sample_time`` seconds from a generator seeded with ``seed``.
    """

    description = "Linear near-hover quadrotor, eqs. (1)-(6) and (18) of the report"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.parameter("m", 2.0, "kg", "Vehicle mass m", "> 0")
        for axis, inertia in zip("xyz", (0.5, 0.5, 0.9)):
            self.parameter(f"I{axis}", inertia, "kg.m2", f"Moment of inertia about the body {axis} axis", "> 0")
        self.parameter("T1", 0.001, "s", "Time constant T1 of the torque lag, eq. (5)", "> 0")
        self.parameter("T2", 0.001, "s", "Time constant T2 of the onboard rate loop, eq. (4)", "> 0")
        self.parameter("g", 9.81, "m/s2", "Gravitational acceleration g", "> 0")
        self.parameter("noise_variance", 0.001, "1",
                       "Variance of the Gaussian measurement noise on each channel (0: no noise)", ">= 0")
        self.parameter("noise_sample_time", 0.001, "s", "Period at which a new noise sample is drawn", "> 0")
        self.integer_parameter("seed", 0, "Seed of the measurement noise generator", rule=">= 0")
        for name, unit in zip(model.STATE_NAMES, model.STATE_UNITS):
            self.parameter(f"{name}0", 0.0, unit, f"Initial value of the state {name}")

        self.inputs("u", model.INPUT_NAMES + model.FORCE_NAMES, model.INPUT_UNITS + ("N",) * 3, (
            "Collective thrust deviation T = T~ - m g; m z'' = -T, eq. (7)",
            "Commanded roll rate", "Commanded pitch rate", "Commanded yaw rate",
            "External force along x (the human's push)", "External force along y",
            "External force along z"))

        self.xi = np.zeros(model.N_STATES)
        for name, unit in zip(model.STATE_NAMES, model.STATE_UNITS):
            self.output(name, unit, f"True state {name}", initial_depends=(f"{name}0",))
        noise = ("noise_variance", "noise_sample_time", "seed")
        for row, (name, unit) in enumerate(zip(model.MEASUREMENT_NAMES, model.MEASUREMENT_UNITS)):
            state = model.STATE_NAMES[model.MEASURED_STATES[row]]
            self.output(name, unit, f"Measured {state}, y = C xi + v", initial_depends=(f"{state}0", *noise))
        self.default_run(stop_time=20.0)

    def start(self) -> None:
        system = model.plant_matrices(self.m, self.Ix, self.Iy, self.Iz, self.T1, self.T2, self.g)
        self._meta.zoh = model.ZohCache(system.A, system.B)
        self.start_state()

    def start_state(self) -> None:
        """The initial state and the noise generator, as every vehicle starts them."""
        self.xi = np.array([getattr(self, f"{name}0") for name in model.STATE_NAMES])
        self.noise = model.MeasurementNoise(self.noise_variance, self.noise_sample_time,
                                            self.seed, self.time)

    def outputs(self) -> np.ndarray:
        """ξ, then y = C ξ + v (eq. 18)."""
        return np.concatenate((self.xi, self.xi[_MEASURED] + self.noise.at(self.time)))

    def _step_problem(self, t: float, h: float) -> str | None:
        problem = super()._step_problem(t, h)
        if problem is None and self.noise.samples_until(t + h) > model.MAX_NOISE_SAMPLES_PER_STEP:
            return (f"a step to t = {t + h!r} would draw {self.noise.samples_until(t + h)} noise samples, more than "
                    f"{model.MAX_NOISE_SAMPLES_PER_STEP} in one step: noise_sample_time = {self.noise_sample_time!r} "
                    "s is too short for this step, or the communication point jumped")
        return problem

    def advance(self, t: float, h: float) -> None:
        self.xi = np.dot(self._meta.zoh(h), np.concatenate((self.xi, self.u)))  # np.dot: less overhead than @
