"""The quadrotor: the linear near-hover model of eqs. (1)-(6) and (18)."""

from typing import Any

import numpy as np

from . import declarations, model
from .slave import QuadcosimSlave

_MEASURED = np.array(model.MEASURED_STATES)


class Plant(QuadcosimSlave):
    """Linear near-hover quadrotor with Gaussian position and attitude measurements.

    ξ̇ = A ξ + B u + E F and y = C ξ + v (eq. 18), integrated exactly for
    inputs held over each communication step.  v is drawn afresh every
    ``noise_sample_time`` seconds from a generator seeded with ``seed``.
    """

    interface = declarations.PLANT

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.xi = np.zeros(model.N_STATES)

    def derive(self) -> None:
        system = model.plant_matrices(self.m, self.Ix, self.Iy, self.Iz, self.T1, self.T2, self.g)
        self._meta.zoh = model.ZohCache(system.A, system.B)

    def start(self) -> None:
        """The initial state and the noise generator, as every vehicle starts them."""
        self.xi = np.array([getattr(self, f"{name}0") for name in model.STATE_NAMES])
        self.noise = model.MeasurementNoise(self.noise_variance_position, self.noise_variance_attitude,
                                            self.noise_sample_time, self.seed, self.time)

    def outputs(self) -> np.ndarray:
        """ξ, then y = C ξ + v (eq. 18)."""
        return np.concatenate((self.xi, self.xi[_MEASURED] + self.noise.at(self.time)))

    def _step_problem(self, t: float, h: float) -> str | None:
        problem = super()._step_problem(t, h) or self.noise.clock_problem(t + h)
        if problem is None and self.noise.samples_until(t + h) > model.MAX_NOISE_SAMPLES_PER_STEP:
            return (f"a step to t = {t + h!r} would draw {self.noise.samples_until(t + h)} noise samples, more than "
                    f"{model.MAX_NOISE_SAMPLES_PER_STEP} in one step: noise_sample_time = {self.noise_sample_time!r} "
                    "s is too short for this step, or the communication point jumped")
        return problem

    def advance(self, t: float, h: float) -> None:
        self.xi = np.dot(self._meta.zoh(h), np.concatenate((self.xi, self.u)))  # np.dot: less overhead than @
