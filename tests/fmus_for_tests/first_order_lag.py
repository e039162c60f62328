"""A component that exists for the tests alone: declared in a few lines, built by both builds.

A first-order lag, tau y' = k u - y, integrated exactly for u held over a step:
y(t + h) = a y(t) + (1 - a) k u with a = exp(-h / tau).  Its native model is
``first_order_lag.c`` beside this file.
"""

import math

import numpy as np

from quadcosim.fmus.interface import Interface, inputs, output, real
from quadcosim.fmus.slave import QuadcosimSlave

INTERFACE = Interface("FirstOrderLag", "Test component: the first-order lag tau y' = k u - y", [
    real("tau", 0.5, "s", "Time constant", "> 0"),
    real("k", 2.0, "1", "Static gain"),
    real("y0", 0.0, "m", "Initial value of y"),
    *inputs("u", ["u"], ["m"], ["The lagged input"]),
    output("y", "m", "The lag's output", initial_depends=("y0",)),
    output("e", "m", "Distance to the steady state, k u - y", depends=("u",), initial_depends=("k", "y0")),
])


class FirstOrderLag(QuadcosimSlave):
    interface = INTERFACE

    def start(self) -> None:
        self.y = self.y0

    def outputs(self) -> np.ndarray:
        return np.array([self.y, self.k * self.u[0] - self.y])

    def advance(self, t: float, h: float) -> None:
        a = math.exp(-h / self.tau)
        self.y = a * self.y + (1.0 - a) * self.k * self.u[0]
