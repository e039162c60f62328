"""Monolithic reference simulation of the loop of Fig. 2, without FMUs.

It builds the same closed loop from the same model module (`fmus.model`) and
steps it with the same zero-order-hold discretisation as the co-simulation:
at t_k = t0 + k·h every block's outputs are evaluated from the states at t_k
(feed-through included), then every block is advanced over [t_k, t_k + h] with
its inputs held.  The co-simulation must reproduce it to rounding error.

Parameters are read from the FMU source classes themselves, so the reference
and the FMUs share one set of defaults.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping

import numpy as np
from pythonfmu import Fmi2Causality

from fmus import COMPONENTS, model


def default_parameters(component: str) -> dict[str, float]:
    """The parameters of one component and their default values, by name."""
    module = importlib.import_module(f"fmus.{COMPONENTS[component]}")
    slave_class = next(v for v in vars(module).values()
                       if isinstance(v, type) and v.__module__ == module.__name__)
    slave = slave_class(instance_name=component)
    return {v.name: v.getter() for v in slave.vars.values()
            if v.causality == Fmi2Causality.parameter}


def parameters_with(overrides: Mapping[str, float]) -> dict[str, dict[str, float]]:
    """Default parameters of every component, with ``{"component.name": value}`` applied."""
    parameters = {name: default_parameters(name) for name in COMPONENTS}
    for key, value in overrides.items():
        component, _, name = key.partition(".")
        if component not in parameters or name not in parameters[component]:
            raise KeyError(f"no parameter {key!r}")
        parameters[component][name] = type(parameters[component][name])(value)
    return parameters


def _axes(p: Mapping[str, float], prefix: str, suffix: str = "") -> np.ndarray:
    return np.array([p[f"{prefix}{axis}{suffix}"] for axis in "xyz"])


def simulate_reference(stop_time: float, step_size: float,
                       overrides: Mapping[str, float] | None = None,
                       start_time: float = 0.0) -> dict[str, np.ndarray]:
    """Simulate the closed loop of Fig. 2 monolithically.

    Returns arrays by ``component.variable`` name (the co-simulation's column
    names), plus ``time``, sampled at t_k = t0 + k·h for k = 0 … N with
    N = round((stop − t0)/h).
    """
    P = parameters_with(overrides or {})
    pl, es, ad, co, tr, hu = (P[n] for n in ("plant", "estimator", "admittance",
                                              "controller", "trajectory", "human"))
    for component, values in P.items():
        for name, value in values.items():
            model.require(f"{component}.{name}", value, "finite")

    vehicle = [pl[n] for n in ("m", "Ix", "Iy", "Iz", "T1", "T2", "g")]
    plant = model.plant_matrices(*vehicle)
    Phi_p, Gamma_p = model.zoh(plant.A, plant.B, step_size)
    noise = model.MeasurementNoise(pl["noise_variance"], pl["noise_sample_time"],
                                   int(pl["seed"]), start_time)

    augmented = model.augmented_model(*[es[n] for n in ("m", "Ix", "Iy", "Iz", "T1", "T2", "g")])
    W = np.diag([es["W_state"]] * model.N_STATES + [es["W_force"]] * 3)
    V = np.diag([es["V_position"]] * 3 + [es["V_attitude"]] * 3)
    estimator = model.estimator_system(augmented, model.kalman_gain(augmented.A, augmented.C, W, V))
    Phi_e, Gamma_e = model.zoh(estimator.A, estimator.B, step_size)

    admittance = model.admittance_system(_axes(ad, "M"), _axes(ad, "D"), _axes(ad, "K"))
    Phi_a, Gamma_a = model.zoh(admittance.A, admittance.B, step_size)
    switch = model.DwellSwitch()

    gains = [co[n] for n in ("kxp", "kyp", "kzp", "kxd", "kyd", "kzd", "kphi", "ktheta", "kpsi")]
    K = np.hstack(model.controller_gains(*gains, co["m"], co["g"], bool(co["acc_feedforward"])))

    point, centre = _axes(tr, "p"), _axes(tr, "c")
    amplitude = np.array([hu[f"amplitude_{axis}"] for axis in "xyz"])

    n_steps = int(round((stop_time - start_time) / step_size))
    xi = np.array([pl[f"{name}0"] for name in model.STATE_NAMES])
    xi_hat = np.zeros(model.N_AUGMENTED)
    desired = model.desired_trajectory(start_time, tr["mode"], point, centre,
                                       tr["radius"], tr["omega"], tr["climb"])
    xi_ad = desired[0:6].copy()

    names = (["plant." + n for n in model.STATE_NAMES + model.MEASUREMENT_NAMES]
             + ["estimator." + n for n in model.STATE_NAMES + model.FORCE_NAMES]
             + ["admittance." + n for n in model.REFERENCE_NAMES]
             + ["admittance." + n + "_applied" for n in model.FORCE_NAMES]
             + ["controller." + n for n in model.INPUT_NAMES]
             + ["trajectory." + n for n in model.DESIRED_NAMES + ("psid",)]
             + ["human." + n for n in model.FORCE_NAMES])
    record = np.empty((n_steps + 1, len(names)))
    time = start_time + step_size * np.arange(n_steps + 1)

    for k, t in enumerate(time):
        desired = model.desired_trajectory(t, tr["mode"], point, centre,
                                           tr["radius"], tr["omega"], tr["climb"])
        F = model.push(t, amplitude, hu["t_start"], hu["t_end"])
        y = xi[list(model.MEASURED_STATES)] + noise.at(t)
        F_hat = xi_hat[model.N_STATES:]
        if ad["bypass"]:
            F_applied = np.zeros(3)
            reference = desired
        else:
            F_applied = model.switch_force(F_hat, ad["threshold"], ad["switch_mode"], switch.on)
            u_ad = np.concatenate([desired, F_applied])
            reference = admittance.C @ xi_ad + admittance.D @ u_ad
        u = K @ np.concatenate([xi_hat[:model.N_STATES], reference, [tr["yaw"]]])
        record[k] = np.concatenate([xi, y, xi_hat, reference, F_applied, u, desired, [tr["yaw"]], F])
        if k == n_steps:
            break
        xi = Phi_p @ xi + Gamma_p @ np.concatenate([u, F])
        xi_hat = Phi_e @ xi_hat + Gamma_e @ np.concatenate([u, y])
        if not ad["bypass"]:
            xi_ad = Phi_a @ xi_ad + Gamma_a @ u_ad
            if ad["switch_mode"] == model.SWITCH_DWELL:
                switch.advance(F_hat, ad["threshold"], ad["dwell"], step_size)

    result = {"time": time}
    result.update({name: record[:, i] for i, name in enumerate(names)})
    return result
