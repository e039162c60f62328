"""The nonlinear quadrotor: a rigid body whose linearisation at hover is `quadcosim.fmus.plant`."""

from typing import Any

from quadcosim.fmus import model
from quadcosim.fmus.plant import Plant


class PlantNonlinear(Plant):
    """The vehicle as a 6-DOF rigid body, or the authors' "full model", with `Plant`'s interface.

    The same connectors, units, measurement outputs, noise and parameters as
    `Plant`, plus the rotor's inertia and speed, the arm length and the
    variant (`model.nonlinear_derivative`).  Within each communication step
    the inputs are held and the state is integrated by classical Runge-Kutta
    with equal substeps of at most ``max_substep``.
    """

    description = "Nonlinear quadrotor: rigid body with ZYX Euler angles, or the authors' full model"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.parameter("Ir", 0.005, "kg.m2", "Rotor inertia Ir of the gyroscopic term", ">= 0")
        self.parameter("Omega_r", 0.0, "rad/s", "Rotor speed Omega_r of the gyroscopic term "
                       "(0: none, so the linearisation is the linear plant's; the authors use 70)")
        self.parameter("l", 0.25, "m", "Arm length; scales the roll and pitch torques in the authors' variant",
                       "> 0")
        self.integer_parameter("variant", model.NONLINEAR_RIGID_BODY,
                               "0: rigid body with body rates, Euler's equations and the torque lag of "
                               "eq. (6); 1: the authors' full model (torque (I/T2)(w_cmd - Euler rates), "
                               "scaled by l in roll and pitch, no T1)", choices=model.NONLINEAR_VARIANTS)
        self.parameter("max_substep", 5e-4, "s", "Longest Runge-Kutta substep within a communication step",
                       "> 0")

    def start(self) -> None:
        self.start_state()
        self._meta.parameters = tuple(getattr(self, n) for n in
                                      model.VEHICLE_PARAMETERS + model.NONLINEAR_PARAMETERS + ("variant",))

    def advance(self, t: float, h: float) -> None:
        u = self.u.tolist()
        parameters = self._meta.parameters
        xi = model.rk4(lambda s: model.nonlinear_derivative(s, u, *parameters), self.xi.tolist(), h,
                       model.substeps_for(h, self.max_substep))
        if self.variant == model.NONLINEAR_AUTHORS:
            xi[12:15] = model.authors_torque(xi, u, self.Ix, self.Iy, self.Iz, self.T2)
        self.xi[:] = xi
