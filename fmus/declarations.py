"""Every quadcosim FMU's interface, declared once (see ``interface.py``).

The order of the variables is their value references'.  An FMU's outputs are,
in order, what its slave's ``outputs()`` returns.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from . import model
from .interface import Interface, Variable, boolean, inputs, integer, output, real

#: Units of the controller's gains.
_GAIN_UNITS = dict(kxp="1/s2", kyp="1/s2", kzp="1/s2", kxd="1/s", kyd="1/s", kzd="1/s", kphi="1/s", ktheta="1/s",
                   kpsi="1/s")
_GAIN_TEXTS = dict(kxp="Position gain on x, eq. (13)", kyp="Position gain on y", kzp="Position gain on z, eq. (9)",
                   kxd="Velocity gain on x, eq. (13)", kyd="Velocity gain on y", kzd="Velocity gain on z, eq. (9)",
                   kphi="Roll gain", ktheta="Pitch gain, eq. (14)", kpsi="Yaw gain, eq. (10)")


def _vehicle(texts: dict[str, str], tunable: bool = False) -> list[Variable]:
    """The vehicle parameters named in ``texts``, with their units and `model.VEHICLE` defaults."""
    units = dict(m="kg", Ix="kg.m2", Iy="kg.m2", Iz="kg.m2", T1="s", T2="s", g="m/s2")
    return [real(name, model.VEHICLE[name], units[name], text, "> 0", tunable) for name, text in texts.items()]


def _plant() -> Interface:
    inertia = {f"I{axis}": f"Moment of inertia about the body {axis} axis" for axis in "xyz"}
    noise = ("noise_variance_position", "noise_variance_attitude", "noise_sample_time", "seed")
    measured = [model.STATE_NAMES[row] for row in model.MEASURED_STATES]
    return Interface("Plant", "Linear near-hover quadrotor, eqs. (1)-(6) and (18) of the report", [
        *_vehicle({"m": "Vehicle mass m", **inertia, "T1": "Time constant T1 of the torque lag, eq. (5)",
                   "T2": "Time constant T2 of the onboard rate loop, eq. (4)", "g": "Gravitational acceleration g"}),
        real("noise_variance_position", 0.001, "m2", "Variance of the Gaussian measurement noise on each position "
             "channel, x, y and z (0: none)", ">= 0"),
        real("noise_variance_attitude", 0.001, "rad2", "Variance of the Gaussian measurement noise on each attitude "
             "channel, phi, theta and psi (0: none)", ">= 0"),
        real("noise_sample_time", 0.001, "s", "Period at which a new noise sample is drawn", "> 0"),
        integer("seed", 0, "Seed of the measurement noise generator", rule=">= 0"),
        *(real(f"{name}0", 0.0, unit, f"Initial value of the state {name}")
          for name, unit in zip(model.STATE_NAMES, model.STATE_UNITS)),
        *inputs("u", model.INPUT_NAMES + model.FORCE_NAMES, model.INPUT_UNITS + ("N",) * 3, (
            "Collective thrust deviation T = T~ - m g; m z'' = -T, eq. (7)",
            "Commanded roll rate", "Commanded pitch rate", "Commanded yaw rate",
            "External force along x (the human's push)", "External force along y", "External force along z")),
        *(output(name, unit, f"True state {name}", initial_depends=(f"{name}0",))
          for name, unit in zip(model.STATE_NAMES, model.STATE_UNITS)),
        *(output(name, unit, f"Measured {state}, y = C xi + v", initial_depends=(f"{state}0", *noise))
          for name, unit, state in zip(model.MEASUREMENT_NAMES, model.MEASUREMENT_UNITS, measured)),
    ])


PLANT = _plant()

PLANT_NONLINEAR = PLANT.extended(
    "PlantNonlinear", "Nonlinear quadrotor: rigid body with ZYX Euler angles, or the authors' full model", [
        real("Ir", 0.005, "kg.m2", "Rotor inertia Ir of the gyroscopic term", ">= 0"),
        real("Omega_r", 0.0, "rad/s", "Rotor speed Omega_r of the gyroscopic term "
             "(0: none, so the linearisation is the linear plant's; the authors use 70)"),
        real("l", 0.25, "m", "Arm length; scales the roll and pitch torques in the authors' variant", "> 0"),
        integer("variant", model.NONLINEAR_RIGID_BODY,
                "0: rigid body with body rates, Euler's equations and the torque lag of eq. (6); 1: the authors' "
                "full model (torque (I/T2)(w_cmd - Euler rates), scaled by l in roll and pitch, no T1)",
                choices=model.NONLINEAR_VARIANTS),
        real("max_substep", 5e-4, "s", "Longest Runge-Kutta substep within a communication step", "> 0"),
    ])

ESTIMATOR = Interface("Estimator", "Kalman filter with force-augmented state, eqs. (17) and (19)-(23) of the report", [
    *_vehicle({"m": "Vehicle mass m of the filter's model",
               **{f"I{axis}": f"Moment of inertia about the body {axis} axis, filter's model" for axis in "xyz"},
               "T1": "Torque lag T1 of the filter's model, eq. (5)",
               "T2": "Rate-loop time constant T2 of the filter's model, eq. (4)",
               "g": "Gravitational acceleration g of the filter's model"}),
    real("W_state", 1000.0, "1", "Process noise covariance on each of the 15 vehicle states", "> 0"),
    real("W_force", 1000.0, "1", "Process noise covariance on each force state, eq. (17)", "> 0"),
    real("V_position", 10.0, "1", "Measurement noise covariance on each position channel", "> 0"),
    real("V_attitude", 10.0, "1", "Measurement noise covariance on each attitude channel", "> 0"),
    *inputs("uy", model.INPUT_NAMES + model.MEASUREMENT_NAMES, model.INPUT_UNITS + model.MEASUREMENT_UNITS,
            ("Commanded thrust deviation T", "Commanded roll rate", "Commanded pitch rate", "Commanded yaw rate")
            + tuple(f"Measured {n[5:]}" for n in model.MEASUREMENT_NAMES)),
    *(output(name, unit, f"Estimate of the state {name}") for name, unit in zip(model.STATE_NAMES, model.STATE_UNITS)),
    *(output(name, "N", f"Estimate of the external force {name}") for name in model.FORCE_NAMES),
])


def _admittance() -> Interface:
    def initial_depends(axis: str, *others: str) -> tuple[str, ...]:
        """The parameters an initial output along ``axis`` depends on."""
        return (f"M{axis}", f"D{axis}", f"K{axis}", f"{axis}r0", "threshold", "switch_mode", "track_desired_motion",
                *others)

    references = []
    for i, (name, unit) in enumerate(zip(model.REFERENCE_NAMES, model.TRAJECTORY_UNITS)):
        axis = i % 3
        # X_r and v_r are state-like, but equal to their input under bypass, and start on X_d at t0
        depends = ((model.DESIRED_NAMES[i],) if i < 6
                   else (*model.DESIRED_NAMES[axis::3], model.FORCE_NAMES[axis]))
        references.append(output(name, unit, f"Modified reference {name[:-1]}", depends,
                                 initial_depends("xyz"[axis], "bypass")))
    return Interface("Admittance", "Admittance controller, eqs. (15), (16) and (25)-(28) of the report", [
        *(real(f"M{axis}", 2.0, "kg", f"Apparent inertia along {axis}", "> 0") for axis in "xyz"),
        *(real(f"D{axis}", 0.9, "N.s/m", f"Desired damping along {axis}", ">= 0") for axis in "xyz"),
        *(real(f"K{axis}", 0.9, "N/m", f"Desired stiffness along {axis} (0: no return)", ">= 0") for axis in "xyz"),
        real("threshold", 0.3, "N", "Force threshold of the switch", ">= 0", tunable=True),
        integer("switch_mode", model.SWITCH_POSITIVE,
                "Switch rule: 0 per axis F_i > threshold (authors' code); 1 per axis |F_i| > threshold; 2 norm above "
                "threshold for longer than dwell (ECC 2013), same rule to switch off", choices=model.SWITCH_MODES),
        real("dwell", 0.3, "s", "Dwell time of switch rule 2", ">= 0", tunable=True),
        boolean("bypass", False, "Pass the desired trajectory straight through (Figs. 3, 4)"),
        boolean("track_desired_motion", False, "Eq. (15) with the desired velocity and acceleration, starting on "
                "X_d; off: eq. (16) with Xd' = Xd'' = 0, as the authors ran it"),
        *(real(f"{axis}r0", 0.0, "m", f"Initial reference {axis}_r(t0) without track_desired_motion: the vehicle's "
               "initial position") for axis in "xyz"),
        *inputs("u_ad", model.DESIRED_NAMES + model.FORCE_NAMES, model.TRAJECTORY_UNITS + ("N",) * 3,
                tuple(f"Desired trajectory {n[:-1]}" for n in model.DESIRED_NAMES)
                + tuple(f"Estimated external force {n}" for n in model.FORCE_NAMES)),
        *references,
        *(output(f"{name}_applied", "N", f"Force {name} after the switch, seen by the admittance", (name,),
                 ("threshold", "switch_mode", "bypass")) for name in model.FORCE_NAMES),
    ])


ADMITTANCE = _admittance()


def _controller() -> Interface:
    estimates = model.STATE_NAMES + model.CONTROLLER_REFERENCE_NAMES
    # Dependencies are structural: the non-zeros of eq. (24) for any gains.
    K_xi, K_r = model.controller_gains(*([1.0] * 9), m=1.0, g=1.0, acc_feedforward=True, reference_rate=True)
    pattern = np.hstack([K_xi, K_r]) != 0
    texts = ("Thrust deviation T, eq. (9)", "Roll rate command p_cmd", "Pitch rate command q_cmd, eq. (14)",
             "Yaw rate command r_cmd, eq. (10)")
    parameters = (*model.GAIN_NAMES, "m", "g", "acc_feedforward", "reference_rate")
    return Interface("Controller", "Position and attitude controller, eqs. (9), (10), (13) and (14) of the report", [
        *(real(name, model.CONTROLLER_GAINS[name], _GAIN_UNITS[name], _GAIN_TEXTS[name], tunable=True)
          for name in model.GAIN_NAMES),
        *_vehicle({"m": "Vehicle mass m used by eq. (9)", "g": "Gravitational acceleration g used by eq. (13)"},
                  tunable=True),
        boolean("acc_feedforward", False,
                "Add the feed-forward terms of eqs. (9), (13), (14) as printed (off in the authors' code)"),
        boolean("reference_rate", False,
                "Feed the reference's rate into the velocity errors, eqs. (9) and (13) as printed (on for the "
                "controller tested alone, Fig. 4); off: eq. (24) with X_r alone, the vehicle's own velocity damped, "
                "as the authors ran Figs. 6-8"),
        *inputs("xi_r", estimates, model.STATE_UNITS + model.TRAJECTORY_UNITS + ("rad",),
                tuple(f"Estimated state {n}" for n in model.STATE_NAMES)
                + tuple(f"Modified reference {n[:-1]}" for n in model.REFERENCE_NAMES) + ("Yaw reference psi_r",)),
        *(output(name, unit, text, (n for n, used in zip(estimates, pattern[row]) if used), parameters)
          for row, (name, unit, text) in enumerate(zip(model.INPUT_NAMES, model.INPUT_UNITS, texts))),
    ])


CONTROLLER = _controller()

_TRAJECTORY_PARAMETERS = ("mode", "px", "py", "pz", "cx", "cy", "cz", "radius", "omega", "climb")
TRAJECTORY = Interface("Trajectory", "Desired trajectory X_d(t) with its first and second derivatives", [
    integer("mode", model.TRAJECTORY_POINT, "0: fixed point (px, py, pz); 1: circle of radius and omega about "
            "(cx, cy, cz), moving along z at climb (z points down)",
            choices=(model.TRAJECTORY_POINT, model.TRAJECTORY_CIRCLE)),
    *(real(f"p{axis}", 0.0, "m", f"Fixed point, {axis} coordinate", tunable=True) for axis in "xyz"),
    *(real(f"c{axis}", 0.0, "m", f"Centre of the circle, {axis} coordinate", tunable=True) for axis in "xyz"),
    real("radius", 1.0, "m", "Radius of the circle", tunable=True),
    real("omega", 1.0, "rad/s", "Angular rate along the circle", tunable=True),
    real("climb", 0.0, "m/s", "Rate along z, positive downwards (non-zero: a spiral, Fig. 4)", tunable=True),
    real("yaw", 0.0, "rad", "Desired yaw psi_d", tunable=True),
    *(output(name, unit, f"Desired trajectory {name[:-1]}", initial_depends=_TRAJECTORY_PARAMETERS)
      for name, unit in zip(model.DESIRED_NAMES, model.TRAJECTORY_UNITS)),
    output("psid", "rad", "Desired yaw psi_d", initial_depends=("yaw",)),
], stop_time=50.0)

_PUSH_PARAMETERS = ("amplitude_x", "amplitude_y", "amplitude_z", "t_start", "t_end")
HUMAN = Interface("Human", "The human's push: a constant force over a time window", [
    *(real(f"amplitude_{axis}", 0.0, "N", f"Push along {axis} while it lasts", tunable=True) for axis in "xyz"),
    real("t_start", 0.0, "s", "Time the push starts (inclusive)", tunable=True),
    real("t_end", 0.0, "s", "Time the push ends (exclusive)", tunable=True),
    *(output(name, "N", f"Push along {name[1]}", initial_depends=_PUSH_PARAMETERS) for name in model.FORCE_NAMES),
], ordered=(("t_start", "t_end"),))

#: Every FMU's interface, by the FMU's name (`quadcosim.fmus.FMUS`).
INTERFACES = {"plant": PLANT, "estimator": ESTIMATOR, "admittance": ADMITTANCE, "controller": CONTROLLER,
              "trajectory": TRAJECTORY, "human": HUMAN, "plant_nonlinear": PLANT_NONLINEAR}


def parameter_kinds(components: Iterable[str]) -> dict[str, dict[str, str]]:
    """The parameters of ``components`` and their FMI types, as declared here: the kinds table that
    `quadcosim.orchestrator.engine.names.resolve` checks names and values against."""
    return {c: {v.name: v.kind for v in INTERFACES[c].parameters} for c in components}
