"""The C that a native FMU is generated with: its ``config.h`` and ``model_equations.h``.

Both come from the component's declared `Interface` (``fmus/declarations.py``)
and the mathematics of `quadcosim.fmus.model`, through the templates
``config.h.in`` and ``model_equations.h.in`` of this folder:

* ``config.h``: the sizes, the value references (``VR_<name>``), the header of the
  model's ModelData and its constants;
* ``model_equations.h``: the variables with their rules and start values, the
  matrices of the model as expressions of the parameters (printed by sympy from
  `model.plant_matrices`, `model.augmented_model`, `model.covariances`,
  `model.admittance_system`, `model.controller_gains`,
  `model.desired_trajectory` and `model.nonlinear_derivative`), and which
  variables each input vector gathers.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from string import Template

import numpy as np
import sympy

from .. import model
from ..interface import Interface
from ..model_description import EventIndicator

HERE = Path(__file__).resolve().parent
_KINDS = {"Real": "REAL", "Integer": "INTEGER", "Boolean": "BOOLEAN"}
_CAUSALITIES = {"parameter": "PARAMETER", "input": "INPUT", "output": "OUTPUT"}
_RULES = {"finite": "FINITE", "> 0": "POSITIVE", ">= 0": "NON_NEGATIVE"}
#: The constants of `quadcosim.fmus.model` that the C reads.
_CONSTANTS = ("EDGE_TOLERANCE", "TIME_ULPS", "NOISE_CLOCK_RESOLUTION", "MAX_NOISE_SAMPLES_PER_STEP", "MAX_SUBSTEPS",
              "SWITCH_POSITIVE", "SWITCH_ABSOLUTE", "SWITCH_DWELL", "NONLINEAR_RIGID_BODY", "NONLINEAR_AUTHORS",
              "TRAJECTORY_POINT", "TRAJECTORY_CIRCLE")


class Names:
    """An interface's variables as sympy symbols, and C for expressions of them (``V(name)``, see model.h)."""

    def __init__(self, interface: Interface) -> None:
        self.vr = dict(interface.index)
        self.name = {vr: name for name, vr in self.vr.items()}

    def symbols(self, names: tuple[str, ...]) -> list[sympy.Symbol]:
        return [sympy.Symbol(f"P{self.vr[n]}") for n in names]

    def ccode(self, expression: object) -> str:
        text = sympy.ccode(sympy.sympify(expression), standard="C99")
        return re.sub(r"\bP(\d+)\b", lambda match: f"V({self.name[int(match[1])]})", text)


def _no_equations(V: Names) -> str:
    return ""


def _no_data(V: Names) -> dict[str, list[int]]:
    return {}


@dataclass(frozen=True)
class NativeModel:
    """What the native build needs of a component beside its interface.

    ``source`` implements the ``model_`` functions of ``model.h``;
    ``n_states`` is the length of its state ``s->x``, whose first values its
    first outputs are (for Model Exchange, its continuous states);
    ``event_indicators`` are its Model Exchange event indicators, and
    ``time_events`` says whether it has time events; ``linear``, whether
    its outputs and derivatives are linear in its inputs and states with its
    discrete state held (it then gives directional derivatives, from
    ``model_seed``); ``equations`` prints
    the C functions it calls (the model's matrices); ``data`` gives the integer
    arrays it reads (value references) beside its input vectors; ``model_data``
    is the header of this folder that declares its discrete state, ``ModelData``
    (``model.h``'s ``State.m``).
    """

    source: Path
    n_states: int = 0
    event_indicators: tuple[EventIndicator, ...] = ()
    time_events: bool = False
    linear: bool = False
    equations: Callable[[Names], str] = field(default=_no_equations)
    data: Callable[[Names], dict[str, list[int]]] = field(default=_no_data)
    model_data: str = "no_model_data.h"

    def state_outputs(self, interface: Interface) -> tuple[str, ...]:
        """The outputs whose values the states hold: the first `n_states`."""
        return tuple(v.name for v in interface.outputs[:self.n_states])


def _number(x: float) -> str:
    return repr(float(x))


def _assignments(V: Names, arrays: Mapping[str, np.ndarray], indent: str = "    ") -> str:
    """C zeroing each array, then setting its non-zero entries (row-major) to their expressions."""
    lines = [f"{indent}memset({name}, 0, sizeof(double) * {np.size(values)});" for name, values in arrays.items()]
    for name, values in arrays.items():
        for index, value in enumerate(np.asarray(values, dtype=object).ravel()):
            if value != 0:
                lines.append(f"{indent}{name}[{index}] = {V.ccode(value)};")
    return "\n".join(lines)


def _function(name: str, arguments: str, body: str) -> str:
    return f"static inline void {name}(const State *s, {arguments}) {{\n    (void)s;\n{body}\n}}\n"


def _on_flag(flag: str, when_set: str, otherwise: str, indent: str = "    ") -> str:
    """C choosing between two bodies on a Boolean or Integer parameter's test ``flag``."""
    return f"{indent}if ({flag}) {{\n{when_set}\n{indent}}} else {{\n{otherwise}\n{indent}}}"


def _matrices(name: str, V: Names, system: Callable[..., Mapping[str, np.ndarray]],
              flags: tuple[str, ...] = ()) -> str:
    """A generated function setting the arrays of ``system(*forms)``: one form for each combination of the
    Boolean parameters ``flags``, chosen by nested tests."""
    def chosen(forms: tuple[bool, ...], indent: str) -> str:
        if len(forms) == len(flags):
            return _assignments(V, system(*forms), indent)
        inner = indent + "    "
        return _on_flag(f"V({flags[len(forms)]}) != 0.0", chosen((*forms, True), inner),
                        chosen((*forms, False), inner), indent)
    arguments = ", ".join(f"double *{a}" for a in system(*(False,) * len(flags)))
    return _function(name, arguments, chosen((), "    "))


def _plant_equations(V: Names) -> str:
    """`model.plant_matrices`: A and B of ξ̇ = A ξ + B u."""
    S = model.plant_matrices(*V.symbols(model.VEHICLE_PARAMETERS))
    return _matrices("plant_system", V, lambda: {"A": S.A, "B": S.B})


def _estimator_equations(V: Names) -> str:
    """`model.augmented_model` (Ak, Bk, Ck) and `model.covariances` (W, V), and the covariances' names."""
    S = model.augmented_model(*V.symbols(model.VEHICLE_PARAMETERS))
    W, Vy = model.covariances(*V.symbols(model.COVARIANCE_PARAMETERS))
    return (f'#define COVARIANCE_NAMES "{", ".join(model.COVARIANCE_PARAMETERS)}"\n\n'
            + _matrices("augmented_system", V, lambda: {"Ak": S.A, "Bk": S.B, "Ck": S.C})
            + _matrices("filter_covariances", V, lambda: {"W": W, "Vy": Vy}))


def _admittance_equations(V: Names) -> str:
    """`model.admittance_system` in both forms: eq. (16), and eq. (15) with ``track_desired_motion``."""
    per_axis = [V.symbols(tuple(f"{k}{axis}" for axis in "xyz")) for k in "MDK"]

    def system(track: bool) -> dict[str, np.ndarray]:
        S = model.admittance_system(*per_axis, track_desired_motion=track)
        return {"A": S.A, "B": S.B, "C": S.C, "D": S.D}
    return _matrices("admittance_system", V, system, ("track_desired_motion",))


def _controller_equations(V: Names) -> str:
    """`model.controller_gains`: K = [K_ξ K_r] of eq. (24), with and without the feed-forward and the
    reference's rate."""
    gains = V.symbols((*model.GAIN_NAMES, "m", "g"))

    def system(feedforward: bool, rate: bool) -> dict[str, np.ndarray]:
        return {"K": np.hstack(model.controller_gains(*gains, acc_feedforward=feedforward, reference_rate=rate))}
    return _matrices("controller_gains", V, system, ("acc_feedforward", "reference_rate"))


def _trajectory_equations(V: Names) -> str:
    """`model.desired_trajectory` at time t, for both modes."""
    def formulas(mode: int) -> str:
        d = model.desired_trajectory(sympy.Symbol("t"), mode, V.symbols(("px", "py", "pz")),
                                     V.symbols(("cx", "cy", "cz")), *V.symbols(("radius", "omega", "climb")))
        return "\n".join(f"        out[{i}] = {V.ccode(e)};" for i, e in enumerate(d))
    body = _on_flag(f"(int)V(mode) == {model.TRAJECTORY_CIRCLE}", formulas(model.TRAJECTORY_CIRCLE),
                    formulas(model.TRAJECTORY_POINT))
    return _function("desired_trajectory", "double t, double *out", "    (void)t;\n" + body)


def _nonlinear_equations(V: Names) -> str:
    """`model.nonlinear_derivative` for each variant, and `model.authors_torque`."""
    n = model.N_STATES
    names = model.VEHICLE_PARAMETERS + model.NONLINEAR_PARAMETERS
    xi, u = list(sympy.symbols(f"X0:{n}")), list(sympy.symbols("U0:7"))

    def ccode(expression: object) -> str:
        """C for an expression of ξ (``X<i>``: x[i]), u (``U<i>``: u[i]) and the parameters."""
        return re.sub(r"\bU(\d+)\b", r"u[\1]", re.sub(r"\bX(\d+)\b", r"x[\1]", V.ccode(expression)))

    def derivative(name: str, variant: int) -> str:
        f = model.nonlinear_derivative(xi, u, *V.symbols(names), variant, trig=sympy)
        shared, values = sympy.cse(f, symbols=sympy.numbered_symbols("w"))
        lines = [f"    const double {w} = {ccode(e)};" for w, e in shared]
        lines += [f"    dx[{i}] = {ccode(e)};" for i, e in enumerate(values)]
        return _function(name, "const double *x, const double *u, double *dx",
                         "    (void)x; (void)u;\n" + "\n".join(lines))
    torque = model.authors_torque(xi, u, *V.symbols(("Ix", "Iy", "Iz", "T2")))
    return (derivative("derivative_rigid_body", model.NONLINEAR_RIGID_BODY)
            + derivative("derivative_authors", model.NONLINEAR_AUTHORS)
            + _function("authors_torque", "const double *x, const double *u, double *tau",
                        "\n".join(f"    tau[{i}] = {ccode(e)};" for i, e in enumerate(torque))))


def _vehicle_data(V: Names) -> dict[str, list[int]]:
    return {"INITIAL_STATE": [V.vr[f"{name}0"] for name in model.STATE_NAMES],
            "MEASURED_STATES": list(model.MEASURED_STATES)}


#: Where the admittance's switch of each axis turns (admittance.c, model_event_indicators).
ADMITTANCE_SWITCH = tuple(
    EventIndicator(f"switch.{axis}", "N", f"Crosses 0 where the switch of axis {axis} turns: F^{axis} - threshold "
                   f"(switch_mode 0), |F^{axis}| - threshold (1); |F^| - threshold on axis x (2); else 1")
    for axis in "xyz")


#: The native model of every FMU of `quadcosim.fmus.FMUS`.
NATIVE_MODELS = {
    "plant": NativeModel(HERE / "plant.c", model.N_STATES, time_events=True, linear=True, equations=_plant_equations,
                         data=_vehicle_data, model_data="vehicle_data.h"),
    "plant_nonlinear": NativeModel(HERE / "plant_nonlinear.c", model.N_STATES, time_events=True,
                                   equations=_nonlinear_equations, data=_vehicle_data, model_data="vehicle_data.h"),
    "estimator": NativeModel(HERE / "estimator.c", model.N_AUGMENTED, linear=True, equations=_estimator_equations,
                             data=lambda V: {"COVARIANCES": [V.vr[n] for n in model.COVARIANCE_PARAMETERS]}),
    "admittance": NativeModel(HERE / "admittance.c", 6, ADMITTANCE_SWITCH, time_events=True, linear=True,
                              equations=_admittance_equations, model_data="admittance_data.h"),
    "controller": NativeModel(HERE / "controller.c", linear=True, equations=_controller_equations),
    "trajectory": NativeModel(HERE / "trajectory.c", equations=_trajectory_equations),
    "human": NativeModel(HERE / "human.c", time_events=True, model_data="human_data.h"),
}


def _int_array(name: str, values: list[int]) -> str:
    return f"static const int {name}[{len(values)}] = {{{', '.join(map(str, values))}}};\n"


def _variable_rows(interface: Interface, starts: Mapping[str, object]) -> str:
    outputs = {v.name: i for i, v in enumerate(interface.outputs)}
    rows = []
    for v in interface.variables:
        start = 0.0 if v.causality == "output" else float(starts.get(v.name, v.start))
        rows.append(f'    {{"{v.name}", {_KINDS[v.kind]}, {_CAUSALITIES[v.causality]}, {_RULES[v.rule]}, '
                    f'{int(v.tunable)}, {_number(start)}, {len(v.choices)}, "{v.choices}", '
                    f'{outputs.get(v.name, 0)}}},')
    return "\n".join(rows)


def _template(name: str) -> Template:
    return Template((HERE / name).read_text())


def model_equations_h(interface: Interface, native: NativeModel, starts: Mapping[str, object]) -> str:
    """``model_equations.h``: the variable table with ``starts`` as start values, the arrays and equations."""
    V = Names(interface)
    arrays = "".join(_int_array(f"INPUTS_{attribute.upper()}", [V.vr[n] for n in names])
                     for attribute, names in interface.input_arrays.items())
    arrays += "".join(_int_array(name, values) for name, values in native.data(V).items())
    ordered = [f"{{{V.vr[a]}, {V.vr[b]}}}" for a, b in interface.ordered] or ["{0, 0}"]
    return _template("model_equations.h.in").substitute(
        variables=_variable_rows(interface, starts), n_ordered=len(interface.ordered), ordered=", ".join(ordered),
        arrays=arrays, equations=native.equations(V))


def config_h(interface: Interface, native: NativeModel, digest: str, guid: str = "") -> str:
    """``config.h``: the sizes, constants and value references, the ``digest`` of the FMU's sources and the
    ``guid`` of its model description."""
    return _template("config.h.in").substitute(
        n_variables=len(interface.variables), n_outputs=len(interface.outputs), n_states=native.n_states,
        n_event_indicators=len(native.event_indicators), has_time_events=int(native.time_events),
        is_linear=int(native.linear),
        n_measured=len(model.MEASURED_STATES),
        constants="\n".join(f"#define {name} {getattr(model, name)!r}" for name in _CONSTANTS),
        input_sizes="\n".join(f"#define N_INPUTS_{attribute.upper()} {len(names)}"
                              for attribute, names in interface.input_arrays.items()),
        value_references="\n".join(f"    VR_{name} = {vr}," for name, vr in interface.index.items()),
        digest=digest, guid=guid, model_data=native.model_data)
