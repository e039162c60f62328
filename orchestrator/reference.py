"""Monolithic reference simulation of the loop of Fig. 2, without FMUs.

It builds the same closed loop from the same model module (`quadcosim.fmus.model`) and
steps it with the same zero-order-hold discretisation as the co-simulation:
at t_k = t0 + k·h every block's outputs are evaluated from the states at t_k
(feed-through included), then every block is advanced over [t_k, t_k + h] with
its inputs held.  The co-simulation must reproduce it to rounding error.

Parameters, their defaults and the recorded signals are those of the FMUs'
declared interfaces (`quadcosim.fmus.declarations`), so the reference and the
FMUs share one set of names and defaults.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ..fmus import COMPONENTS, model
from ..fmus.declarations import ESTIMATOR, INTERFACES, TRAJECTORY, parameter_kinds
from .engine import names
from .engine.grid import communication_points


def default_parameters(component: str) -> dict[str, float | int | bool]:
    """The parameters of one component and their default values, by name."""
    return INTERFACES[component].start_values()


def parameters_with(overrides: Mapping[str, object]) -> dict[str, dict[str, float | int | bool]]:
    """Default parameters of every component, with ``{"component.name": value}`` applied and checked.

    Raises `quadcosim.orchestrator.errors.ConfigurationError` for an unknown name and
    `quadcosim.fmus.interface.ParameterError` for an inadmissible value.
    """
    parameters = {name: default_parameters(name) for name in COMPONENTS}
    for component, values in names.resolve(overrides, parameter_kinds(COMPONENTS)).items():
        parameters[component].update(values)
    for component, values in parameters.items():
        try:
            INTERFACES[component].validate(values)
        except model.ParameterError as error:
            raise model.ParameterError(f"{component}.{error.name}", error.value, error.rule) from None
    return parameters


def _axes(p: Mapping[str, float], prefix: str, suffix: str = "") -> np.ndarray:
    return np.array([p[f"{prefix}{axis}{suffix}"] for axis in "xyz"])


def _layout(**sizes: int) -> dict[str, slice]:
    """Consecutive slices of the given sizes, by name."""
    ends = np.cumsum(list(sizes.values()))
    return {name: slice(int(end - size), int(end)) for (name, size), end in zip(sizes.items(), ends)}


#: Layout of the loop's signal vector z = (ξ, ξ̂k, ξ_ad, X_d Ẋ_d Ẍ_d, ψ_d, F, v, F_applied): the states, then
#: what comes from outside the loop, then the switched force.
_Z = _layout(xi=model.N_STATES, xi_hat=len(ESTIMATOR.outputs), xi_ad=6, desired=len(model.DESIRED_NAMES),
             psi=len(TRAJECTORY.outputs) - len(model.DESIRED_NAMES), push=len(model.FORCE_NAMES),
             noise=len(model.MEASURED_STATES), applied=len(model.FORCE_NAMES))
_N_STATE, _N_Z = _Z["xi_ad"].stop, _Z["applied"].stop
#: The recorded signals: every output of every component, as the co-simulation names its columns.
RECORDED = [f"{component}.{v.name}" for component in COMPONENTS for v in INTERFACES[component].outputs]


def loop_matrices(P: Mapping[str, Mapping[str, float]], step_size: float) -> tuple[np.ndarray, np.ndarray]:
    """The loop of Fig. 2 over one step, as two matrices on the signal vector z.

    With the force after the switch, F_applied, taken as an input, every block
    is linear: the next state is (ξ, ξ̂k, ξ_ad)⁺ = T z and the recorded signals
    are O z.  Each block is discretised with `model.zoh` for inputs held over
    the step, exactly as in its FMU:

    * y = C ξ + v (eq. 18);
    * r = C_ad ξ_ad + D_ad (X_d, Ẋ_d, Ẍ_d, F_applied) (eqs. 15, 25), or r = X_d under bypass;
    * u = K_ξ ξ̂ + K_r (r, ψ_d) (eq. 24);
    * ξ⁺ = Φ ξ + Γ (u, F), ξ̂k⁺ = Φ_e ξ̂k + Γ_e (u, y) (eq. 23), ξ_ad⁺ = Φ_ad ξ_ad + Γ_ad (X_d, …, F_applied).
    """
    pl, es, ad, co = P["plant"], P["estimator"], P["admittance"], P["controller"]
    z = {name: np.eye(_N_Z)[rows] for name, rows in _Z.items()}

    plant = model.plant_matrices(*(pl[n] for n in model.VEHICLE_PARAMETERS))
    estimator = model.kalman_filter(*(es[n] for n in model.VEHICLE_PARAMETERS + model.COVARIANCE_PARAMETERS))
    admittance = model.admittance_system(_axes(ad, "M"), _axes(ad, "D"), _axes(ad, "K"),
                                         bool(ad["track_desired_motion"]))
    gains = [co[n] for n in model.GAIN_NAMES]
    K = np.hstack(model.controller_gains(*gains, co["m"], co["g"], bool(co["acc_feedforward"]),
                                        bool(co["reference_rate"])))

    y = plant.C @ z["xi"] + z["noise"]
    u_ad = np.vstack([z["desired"], z["applied"]])
    reference = z["desired"] if ad["bypass"] else admittance.C @ z["xi_ad"] + admittance.D @ u_ad
    u = K @ np.vstack([z["xi_hat"][:model.N_STATES], reference, z["psi"]])

    Phi_p, Gamma_p = model.zoh(plant.A, plant.B, step_size)
    Phi_e, Gamma_e = model.zoh(estimator.A, estimator.B, step_size)
    Phi_a, Gamma_a = model.zoh(admittance.A, admittance.B, step_size)
    T = np.vstack([Phi_p @ z["xi"] + Gamma_p @ np.vstack([u, z["push"]]),
                   Phi_e @ z["xi_hat"] + Gamma_e @ np.vstack([u, y]),
                   z["xi_ad"] if ad["bypass"] else Phi_a @ z["xi_ad"] + Gamma_a @ u_ad])
    outputs = {"plant": [z["xi"], y], "estimator": [z["xi_hat"]], "admittance": [reference, z["applied"]],
               "controller": [u], "trajectory": [z["desired"], z["psi"]], "human": [z["push"]]}
    O = np.vstack([block for component in COMPONENTS for block in outputs[component]])
    return T, O


def simulate_reference(stop_time: float, step_size: float,
                       overrides: Mapping[str, float] | None = None,
                       start_time: float = 0.0) -> dict[str, np.ndarray]:
    """Simulate the closed loop of Fig. 2 monolithically.

    Returns arrays by ``component.variable`` name (the co-simulation's column
    names), plus ``time``, sampled at the points t_k = t0 + k·h for k = 0 … N (`communication_points`) with
    N = round((stop − t0)/h).  Only the switch of the admittance controller is
    not linear; it is applied at each step to the estimated force, as in the
    admittance FMU, and the rest of the step is `loop_matrices`.
    """
    P = parameters_with(overrides or {})
    pl, ad, tr, hu = P["plant"], P["admittance"], P["trajectory"], P["human"]
    T, O = loop_matrices(P, step_size)

    n_steps = int(round((stop_time - start_time) / step_size))
    time = communication_points(start_time, step_size, n_steps)  # the master's own points
    desired = model.desired_trajectory(time, tr["mode"], _axes(tr, "p"), _axes(tr, "c"),
                                       tr["radius"], tr["omega"], tr["climb"])
    push = model.push(time, [hu[f"amplitude_{axis}"] for axis in "xyz"], hu["t_start"], hu["t_end"])
    noise = model.MeasurementNoise(pl["noise_variance_position"], pl["noise_variance_attitude"],
                                   pl["noise_sample_time"], int(pl["seed"]), start_time).samples(time)
    exogenous = np.column_stack([desired.T, np.full(len(time), tr["yaw"]), push.T, noise])

    X = np.zeros(_N_STATE)
    X[_Z["xi"]] = [pl[f"{name}0"] for name in model.STATE_NAMES]
    X[_Z["xi_ad"]] = model.initial_reference(desired[0:6, 0], [ad[f"{axis}r0"] for axis in "xyz"],
                                             bool(ad["track_desired_motion"]))
    switch = model.DwellSwitch()
    no_force = np.zeros(3)
    Z = np.empty((n_steps + 1, _N_Z))
    for k in range(n_steps + 1):
        F_hat = X[_Z["xi_hat"]][model.N_STATES:]
        applied = no_force if ad["bypass"] else model.switch_force(F_hat, ad["threshold"], ad["switch_mode"],
                                                                    switch.on)
        Z[k] = np.concatenate((X, exogenous[k], applied))
        X = T @ Z[k]
        if ad["switch_mode"] == model.SWITCH_DWELL:
            switch.advance(F_hat, ad["threshold"], ad["dwell"], step_size)

    recorded = Z @ O.T
    result = {"time": time}
    result.update({name: recorded[:, i] for i, name in enumerate(RECORDED)})
    return result
