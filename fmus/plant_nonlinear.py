"""The nonlinear quadrotor: a rigid body whose linearisation at hover is `quadcosim.fmus.plant`."""

from . import declarations, model
from .plant import Plant


class PlantNonlinear(Plant):
    """The vehicle as a 6-DOF rigid body, or the authors' "full model", with `Plant`'s interface.

    The same connectors, units, measurement outputs, noise and parameters as
    `Plant`, plus the rotor's inertia and speed, the arm length and the
    variant (`model.nonlinear_derivative`).  Within each communication step
    the inputs are held and the state is integrated by classical Runge-Kutta
    with equal substeps of at most ``max_substep``.
    """

    interface = declarations.PLANT_NONLINEAR

    def derive(self) -> None:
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
