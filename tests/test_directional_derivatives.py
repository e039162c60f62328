"""The native FMUs' directional derivatives (fmi2GetDirectionalDerivative, fmi3GetDirectionalDerivative), called
through fmpy, against the report's matrices as ``fmus/model.py`` computes them with numpy and scipy, and against
central differences of the FMU's own outputs and derivatives.

The linear blocks provide them: the plant (eqs. 1-6, 18), the estimator (eq. 23), the admittance (eqs. 15-16,
its switch held as it is) and the controller (eq. 24).  The others declare that they do not.
"""

from __future__ import annotations

import zipfile
from pathlib import Path
from xml.etree import ElementTree

import fmpy
import numpy as np
import pytest
from conftest import QUIET

from quadcosim.fmus import FMUS, model
from quadcosim.fmus.declarations import INTERFACES
from quadcosim.fmus.model_description import state_names
from quadcosim.orchestrator.engine.component import Component, ComponentError
from quadcosim.orchestrator.engine.loading import open_component

LINEAR = ("plant", "estimator", "admittance", "controller")
#: The held inputs of each run: the admittance's estimated force above its threshold (0.3 N) on x and y, below on z.
HELD = {"plant": {"T": 9.0, "p_cmd": 0.1, "Fx": 1.0}, "estimator": {"meas_x": 0.2, "T": 9.0},
        "admittance": {"Fx": 3.0, "Fy": -1.0, "Fz": 0.1, "xd": 0.5}, "controller": {"x": 0.3, "xr": 1.0}}


def opened(fmu: Path, component: str, interface: str = "cs") -> Component:
    """``fmu`` instantiated through quadcosim's `Component` (fmpy's calls) and initialised with the `HELD`
    inputs; for Model Exchange, after its first event update."""
    c = open_component(fmu, component, interface=interface)
    c.setup(0.0, parameters=QUIET if component == "plant" else {})
    c.set(HELD[component])
    c.exit_initialization()
    if interface == "me":
        c.event_update(at_initialisation=True)
    return c


def defaults(component: str) -> dict[str, float]:
    return INTERFACES[component].start_values()


def truth(component: str) -> tuple[list[str], list[str], np.ndarray]:
    """(unknowns, knowns, J) of ``component`` at its default parameters, from fmus/model.py: the rows are its
    outputs, then its state derivatives; the columns its states, then the inputs of its input array."""
    values, interface = defaults(component), INTERFACES[component]
    inputs = [name for names in interface.input_arrays.values() for name in names]
    outputs = [v.name for v in interface.outputs]
    if component == "controller":
        gains = [values[n] for n in model.GAIN_NAMES]
        K = np.hstack(model.controller_gains(*gains, values["m"], values["g"], bool(values["acc_feedforward"]),
                                            bool(values["reference_rate"])))
        return outputs, inputs, K
    if component == "plant":
        system = model.plant_matrices(*(values[n] for n in model.VEHICLE_PARAMETERS))
        n = system.A.shape[0]
        output_rows = np.vstack([np.hstack([np.eye(n), np.zeros((n, system.B.shape[1]))]),
                                 np.hstack([system.C, system.D])])  # xi, then y = C xi (the noise is no input)
    elif component == "estimator":
        system = model.kalman_filter(*(values[n] for n in model.VEHICLE_PARAMETERS + model.COVARIANCE_PARAMETERS))
        n = system.A.shape[0]
        output_rows = np.hstack([np.eye(n), np.zeros((n, system.B.shape[1]))])
    else:  # the admittance with F~ = F^ on the axes whose switch passes (rule 0: F^i > threshold)
        system = model.admittance_system(*(np.array([values[f"{k}{a}"] for a in "xyz"]) for k in "MDK"))
        n = system.A.shape[0]
        passing = np.diag([float(HELD[component][f"F{a}"] > values["threshold"]) for a in "xyz"])
        switch = np.eye(system.B.shape[1])
        switch[9:, 9:] = passing
        applied = np.hstack([np.zeros((3, n + 9)), passing])
        output_rows = np.vstack([np.hstack([system.C, system.D @ switch]), applied])
        system = type(system)(system.A, system.B @ switch, system.C, system.D)
    states = [state_names(o)[0] for o in outputs[:n]]
    derivatives = [state_names(o)[1] for o in outputs[:n]]
    return outputs + derivatives, states + inputs, np.vstack([output_rows, np.hstack([system.A, system.B])])


@pytest.mark.parametrize("interface", ["cs", "me"])
@pytest.mark.parametrize("component", LINEAR)
def test_directional_derivatives_are_the_models_jacobian(native_build_dir, component, interface):
    """Every unit seed of every state and input: the report's matrices of the block at its default parameters,
    [C D; A B] (the controller's gains [K_xi K_r]), to 1e-12 relative to their largest entry."""
    unknowns, knowns, expected = truth(component)
    with opened(native_build_dir / f"{component}.fmu", component, interface) as c:
        got = c.jacobian(unknowns, knowns)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12 * np.abs(expected).max())


@pytest.mark.parametrize("component", LINEAR)
def test_directional_derivatives_are_central_differences_of_the_fmus_own_evaluations(native_build_dir, component):
    """Model Exchange: J e_k against (f(z + e_k δ) - f(z - e_k δ)) / 2δ, δ = 1e-3, from fmi2GetReal and
    fmi2GetDerivatives, for each state and input (linear: exact but for rounding)."""
    with opened(native_build_dir / f"{component}.fmu", component, "me") as c:
        outputs, inputs = c.names("output", "Real"), c.names("input", "Real")
        states = [state_names(o)[0] for o in outputs[:c.n_states]]
        unknowns = outputs + [state_names(o)[1] for o in outputs[:c.n_states]]
        J = c.jacobian(unknowns, states + inputs)
        x0, u0 = c.states(), {**dict.fromkeys(inputs, 0.0), **HELD[component]}

        def evaluated(x: np.ndarray, u: dict[str, float]) -> np.ndarray:
            c.set(u)
            c.set_states(x)
            return np.concatenate([c.get(outputs), c.derivatives()])
        delta, columns = 1e-3, []
        for k in range(c.n_states):
            step = delta * np.eye(c.n_states)[k]
            columns.append((evaluated(x0 + step, u0) - evaluated(x0 - step, u0)) / (2 * delta))
        for name in inputs:
            columns.append((evaluated(x0, {**u0, name: u0[name] + delta})
                            - evaluated(x0, {**u0, name: u0[name] - delta})) / (2 * delta))
    np.testing.assert_allclose(J, np.column_stack(columns), rtol=0, atol=1e-9 * max(1.0, np.abs(J).max()))


def test_fmi3_directional_derivatives_are_declared_and_are_the_fmi2_ones_bit_for_bit(native_build_dir, native_builds):
    """FMI 3.0 declares them with its own attribute, providesDirectionalDerivatives (which fmpy 0.3 does not read
    into its model description), and gives FMI 2.0's numbers."""
    fmu3 = native_builds("admittance", fmi_version=3)
    with zipfile.ZipFile(fmu3) as zf:
        root = ElementTree.fromstring(zf.read("modelDescription.xml"))
    assert [root.find(kind).get("providesDirectionalDerivatives") for kind in ("ModelExchange", "CoSimulation")] == \
        ["true", "true"]
    unknowns, knowns, _ = truth("admittance")
    with opened(native_build_dir / "admittance.fmu", "admittance") as c2, opened(fmu3, "admittance") as c3:
        np.testing.assert_array_equal(c3.jacobian(unknowns, knowns), c2.jacobian(unknowns, knowns))


#: Directional derivatives that an FMU refuses: (component, unknowns, knowns, seed, the message).
REFUSED = {
    "a nonlinear model": ("plant_nonlinear", ["x"], ["T"], [1.0], "fmi2GetDirectionalDerivative is not supported "
                          "by this FMU: its outputs and derivatives are not linear"),
    "a parameter as known": ("plant", ["x"], ["m"], [1.0], "fmi2GetDirectionalDerivative is refused: known {m} is "
                             "not an input or a continuous state of this FMU"),
    "an input as unknown": ("plant", ["T"], ["Fx"], [1.0], "fmi2GetDirectionalDerivative is refused: unknown {T} is "
                            "not an output or a state derivative of this FMU"),
    "a seed of nan": ("plant", ["x"], ["Fx"], [float("nan")], "fmi2GetDirectionalDerivative is refused: seed 0 = "
                      "nan must be finite"),
}


@pytest.mark.parametrize("case", list(REFUSED))
def test_a_directional_derivative_out_of_its_domain_is_refused_naming_it(native_build_dir, case):
    component, unknowns, knowns, seed, message = REFUSED[case]
    with open_component(native_build_dir / f"{component}.fmu", component) as c:
        c.setup(0.0)
        c.exit_initialization()
        references = {n: c.variable(n).valueReference for n in (*unknowns, *knowns)}
        with pytest.raises(ComponentError) as error:
            c.directional_derivative(unknowns, knowns, seed)
    assert message.format(**references) in str(error.value)


def test_the_fmus_that_are_not_linear_declare_no_directional_derivatives(native_build_dir):
    for component in FMUS:
        md = fmpy.read_model_description(str(native_build_dir / f"{component}.fmu"))
        declared = md.coSimulation.providesDirectionalDerivative, md.modelExchange.providesDirectionalDerivative
        assert declared == ((True, True) if component in LINEAR else (False, False)), component
