"""Native FMUs: C FMUs that need no Python, compiled with ``cc`` (and cross-compiled for win64
where mingw-w64 is installed).

Each component's model is a C file of this folder (``plant.c``, ``estimator.c``,
...), beside the FMI plumbing they share (``runtime.c``) and the linear algebra
they compute their discretisation and Kalman gain with (``linalg.c``).  Only
what comes from `quadcosim.fmus.model` is generated, per component, into two
headers:

* ``model.h``: the sizes, the value references (``VR_<name>``) and the model's
  constants;
* ``model_equations.h``: the variables with their rules and start values, the
  matrices of the model as expressions of the parameters (printed by sympy from
  `model.plant_matrices`, `model.augmented_model`, `model.covariances`,
  `model.admittance_system`, `model.controller_gains`,
  `model.desired_trajectory` and `model.nonlinear_derivative`), and which
  variables each input vector gathers.

The variables, the model description and the start values are those of the
component's Python slave (the pythonfmu source), so the two builds have one
interface.  Every parameter is settable until initialisation ends, and the FMUs
take any communication step.
"""

from __future__ import annotations

import hashlib
import re
import shutil
import subprocess
import tempfile
import zipfile
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from xml.dom.minidom import parseString
from xml.etree.ElementTree import SubElement, tostring

import fmpy
import numpy as np
import sympy
from pythonfmu import Boolean, Fmi2Causality, Integer
from quadcosim.fmus import FMUS, model, slave_class
from quadcosim.fmus.atomic import replacing
from quadcosim.fmus.model import ParameterError
from quadcosim.fmus.slave import QuadcosimSlave

HERE = Path(__file__).resolve().parent
#: The C every native FMU is compiled from, beside its component's ``<component>.c``.
SHARED = ("runtime.c", "runtime.h", "saved_states.h", "linalg.c", "linalg.h", "vehicle.h", "no_derived.h")
FMI_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
_RULES = {"finite": "FINITE", "> 0": "POSITIVE", ">= 0": "NON_NEGATIVE"}


def configured_slave(component: str, parameters: Mapping[str, object]) -> QuadcosimSlave:
    """The component's Python slave with ``parameters`` as its start values, validated and started.

    Raises `quadcosim.fmus.model.ParameterError` for an inadmissible value and `KeyError`
    for a name that is not a parameter of the component.
    """
    slave = slave_class(component)(instance_name=component)
    by_name = {v.name: v for v in slave.vars.values() if v.causality == Fmi2Causality.parameter}
    for name, value in parameters.items():
        if name not in by_name:
            raise KeyError(f"component {component} has no parameter {name!r}")
        by_name[name].setter(value)
    slave.setup_experiment(0.0)
    try:
        slave.validate()
        slave.start()
    except ParameterError as error:
        raise ParameterError(f"{component}.{error.name}", error.value, error.rule) from None
    return slave


# -- C text ------------------------------------------------------------------------------

def _number(x: float) -> str:
    return repr(float(x))


class _Names:
    """The slave's variables as sympy symbols, and C for expressions of them (``V(name)``, see runtime.h)."""

    def __init__(self, slave: QuadcosimSlave) -> None:
        self.vr = {v.name: vr for vr, v in slave.vars.items()}
        self.name = {vr: name for name, vr in self.vr.items()}

    def symbols(self, names: tuple[str, ...]) -> list[sympy.Symbol]:
        return [sympy.Symbol(f"P{self.vr[n]}") for n in names]

    def ccode(self, expression: object) -> str:
        text = sympy.ccode(sympy.sympify(expression), standard="C99")
        return re.sub(r"\bP(\d+)\b", lambda match: f"V({self.name[int(match[1])]})", text)


def _assignments(V: _Names, arrays: Mapping[str, np.ndarray], indent: str = "    ") -> str:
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


def _matrices(name: str, V: _Names, system: Callable[..., Mapping[str, np.ndarray]],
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


def _plant_equations(V: _Names) -> str:
    """`model.plant_matrices`: A and B of ξ̇ = A ξ + B u."""
    S = model.plant_matrices(*V.symbols(model.VEHICLE_PARAMETERS))
    return _matrices("plant_system", V, lambda: {"A": S.A, "B": S.B})


def _estimator_equations(V: _Names) -> str:
    """`model.augmented_model` (Ak, Bk, Ck) and `model.covariances` (W, V)."""
    S = model.augmented_model(*V.symbols(model.VEHICLE_PARAMETERS))
    W, Vy = model.covariances(*V.symbols(model.COVARIANCE_PARAMETERS))
    return (_matrices("augmented_system", V, lambda: {"Ak": S.A, "Bk": S.B, "Ck": S.C})
            + _matrices("filter_covariances", V, lambda: {"W": W, "Vy": Vy}))


def _admittance_equations(V: _Names) -> str:
    """`model.admittance_system` in both forms: eq. (16), and eq. (15) with ``track_desired_motion``."""
    per_axis = [V.symbols(tuple(f"{k}{axis}" for axis in "xyz")) for k in "MDK"]

    def system(track: bool) -> dict[str, np.ndarray]:
        S = model.admittance_system(*per_axis, track_desired_motion=track)
        return {"A": S.A, "B": S.B, "C": S.C, "D": S.D}
    return _matrices("admittance_system", V, system, ("track_desired_motion",))


def _controller_equations(V: _Names) -> str:
    """`model.controller_gains`: K = [K_ξ K_r] of eq. (24), with and without the feed-forward and the
    reference's rate."""
    gains = V.symbols((*model.GAIN_NAMES, "m", "g"))

    def system(feedforward: bool, rate: bool) -> dict[str, np.ndarray]:
        return {"K": np.hstack(model.controller_gains(*gains, acc_feedforward=feedforward, reference_rate=rate))}
    return _matrices("controller_gains", V, system, ("acc_feedforward", "reference_rate"))


def _trajectory_equations(V: _Names) -> str:
    """`model.desired_trajectory` at time t, for both modes."""
    def formulas(mode: int) -> str:
        d = model.desired_trajectory(sympy.Symbol("t"), mode, V.symbols(("px", "py", "pz")),
                                     V.symbols(("cx", "cy", "cz")), *V.symbols(("radius", "omega", "climb")))
        return "\n".join(f"        out[{i}] = {V.ccode(e)};" for i, e in enumerate(d))
    body = _on_flag(f"(int)V(mode) == {model.TRAJECTORY_CIRCLE}", formulas(model.TRAJECTORY_CIRCLE),
                    formulas(model.TRAJECTORY_POINT))
    return _function("desired_trajectory", "double t, double *out", "    (void)t;\n" + body)


def _nonlinear_equations(V: _Names) -> str:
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


def _vehicle_data(V: _Names) -> dict[str, list[int]]:
    return {"INITIAL_STATE": [V.vr[f"{name}0"] for name in model.STATE_NAMES],
            "MEASURED_STATES": list(model.MEASURED_STATES)}


_EQUATIONS: dict[str, Callable[[_Names], str]] = {
    "plant": _plant_equations, "plant_nonlinear": _nonlinear_equations, "estimator": _estimator_equations,
    "admittance": _admittance_equations, "controller": _controller_equations, "trajectory": _trajectory_equations,
    "human": lambda V: "",
}
#: Integer arrays a component's C reads beside its input vectors.
_DATA: dict[str, Callable[[_Names], dict[str, list[int]]]] = {
    "plant": _vehicle_data, "plant_nonlinear": _vehicle_data,
    "estimator": lambda V: {"COVARIANCES": [V.vr[n] for n in model.COVARIANCE_PARAMETERS]},
}
_N_STATES = {"plant": model.N_STATES, "plant_nonlinear": model.N_STATES, "estimator": model.N_AUGMENTED,
             "admittance": 6}
#: The constants of `quadcosim.fmus.model` that the C reads.
_CONSTANTS = ("EDGE_TOLERANCE", "MAX_NOISE_SAMPLES_PER_STEP", "MAX_SUBSTEPS", "SWITCH_POSITIVE", "SWITCH_ABSOLUTE",
              "SWITCH_DWELL", "NONLINEAR_RIGID_BODY", "NONLINEAR_AUTHORS", "TRAJECTORY_POINT", "TRAJECTORY_CIRCLE")


def _int_array(name: str, values: list[int]) -> str:
    return f"static const int {name}[{len(values)}] = {{{', '.join(map(str, values))}}};\n"


def _model_header(component: str, slave: QuadcosimSlave, V: _Names) -> str:
    lines = [f"#define N_VARIABLES {len(slave.vars)}", f"#define N_OUTPUTS {len(slave._meta.output_slots)}",
             f"#define N_STATES {_N_STATES.get(component, 0)}", f"#define N_MEASURED {len(model.MEASURED_STATES)}"]
    lines += [f"#define {name} {getattr(model, name)!r}" for name in _CONSTANTS]
    for attribute, names in slave._meta.input_arrays:
        lines.append(f"#define N_INPUTS_{attribute.upper()} {len(names)}")
    lines.append("enum {\n" + "\n".join(f"    VR_{name} = {vr}," for name, vr in V.vr.items()) + "\n};")
    return "\n".join(lines) + "\n"


def _equations_header(component: str, slave: QuadcosimSlave, V: _Names) -> str:
    text = _variables_table(slave)
    for attribute, names in slave._meta.input_arrays:
        text += _int_array(f"INPUTS_{attribute.upper()}", [V.vr[n] for n in names])
    for name, values in _DATA.get(component, lambda V: {})(V).items():
        text += _int_array(name, values)
    if component == "estimator":
        text += f'#define COVARIANCE_NAMES "{", ".join(model.COVARIANCE_PARAMETERS)}"\n'
    return text + "\n" + _EQUATIONS[component](V)


def _variables_table(slave: QuadcosimSlave) -> str:
    rows = []
    for vr, v in slave.vars.items():
        kind = "INTEGER" if isinstance(v, Integer) else "BOOLEAN" if isinstance(v, Boolean) else "REAL"
        causality = {Fmi2Causality.parameter: "PARAMETER", Fmi2Causality.input: "INPUT"}.get(v.causality,
                                                                                              "OUTPUT")
        start = 0.0 if causality == "OUTPUT" else float(v.getter())
        choices = slave._meta.choices.get(v.name, ())
        rows.append(f'    {{"{v.name}", {kind}, {causality}, {_RULES[slave._meta.rules.get(v.name, "finite")]}, '
                    f'{int(v.name in slave._meta.tunable)}, {_number(start)}, '
                    f'{len(choices)}, "{choices}", {slave._meta.output_slots.get(vr, 0)}}},')
    index = {v.name: vr for vr, v in slave.vars.items()}
    # C has no empty arrays: an FMU without ordered parameters carries one unused pair
    ordered = [f"{{{index[a]}, {index[b]}}}" for a, b in slave._meta.ordered] or ["{0, 0}"]
    return ("const Variable VARIABLES[N_VARIABLES] = {\n" + "\n".join(rows) + "\n};\n"
            f"const int N_ORDERED = {len(slave._meta.ordered)};\n"
            f"const int ORDERED[][2] = {{{', '.join(ordered)}}};\n")


def _model_description(slave: QuadcosimSlave, sources: Iterable[str]) -> bytes:
    root = slave.to_xml()
    root.set("generationTool", "quadcosim native build")
    cosim = root.find("CoSimulation")
    cosim.set("needsExecutionTool", "false")
    cosim.set("canHandleVariableCommunicationStepSize", "true")
    cosim.set("canNotUseMemoryManagementFunctions", "true")
    cosim.set("canGetAndSetFMUstate", "true")
    cosim.set("canSerializeFMUstate", "true")
    files = SubElement(cosim, "SourceFiles")
    for name in sources:
        SubElement(files, "File", name=name)
    return parseString(tostring(root, "UTF-8")).toprettyxml(encoding="UTF-8")


#: The C compiler that builds the native FMUs (any compiler that takes cc's options will do).
COMPILER = "cc"
#: The cross-compiler of the win64 binaries (Debian: gcc-mingw-w64-x86-64); without it, linux64 only.
WIN64_COMPILER = "x86_64-w64-mingw32-gcc"
_FLAGS = ["-std=c99", "-O2", "-Wall", "-shared"]
# C99 printf (%zu) from mingw's own stdio, and libgcc linked in: the DLL needs only Windows' system DLLs.
_WIN64_FLAGS = [*_FLAGS, "-D__USE_MINGW_ANSI_STDIO=1", "-static", "-static-libgcc", "-s", "-lm"]


def build_native_fmu(component: str, fmu: Path, parameters: Mapping[str, object] | None = None,
                     compiler: str = COMPILER) -> Path:
    """Generate the headers of one component, compile and pack its native FMU.

    ``parameters`` are start values other than the Python slave's.  The FMU
    carries a linux64 binary and, where `WIN64_COMPILER` is installed, a win64 DLL.
    """
    slave = configured_slave(component, parameters or {})
    names = _Names(slave)
    generated = "/* Generated by quadcosim (fmus/native) from fmus/model.py; do not edit. */\n"
    model_h = generated + _model_header(component, slave, names)
    equations_h = (generated + "#include <math.h>\n#include <string.h>\n\n#include \"runtime.h\"\n\n"
                   + _equations_header(component, slave, names))
    source = f"{component}.c"
    compiled = [*(name for name in SHARED if name.endswith(".c")), source]
    # a serialised state restores only into an FMU built from the same sources
    digest = hashlib.sha1((model_h + equations_h).encode()
                          + b"".join((HERE / name).read_bytes() for name in (*SHARED, source)))
    model_h += f"#define MODEL_DIGEST 0x{digest.hexdigest()[:16]}ULL\n"
    identifier = slave.modelName
    fmu.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="quadcosim_native_") as staging:
        root = Path(staging)
        sources = root / "sources"
        sources.mkdir()
        for name in (*SHARED, source):
            shutil.copy2(HERE / name, sources / name)
        for name in FMI_HEADERS:
            shutil.copy2(Path(fmpy.__file__).parent / "c-code" / name, sources / name)
        (sources / "model.h").write_text(model_h)
        (sources / "model_equations.h").write_text(equations_h)
        (root / "modelDescription.xml").write_bytes(_model_description(slave, compiled))
        platforms = {"linux64": (compiler, [*_FLAGS, "-fPIC", "-lm"], ".so")}
        if shutil.which(WIN64_COMPILER):
            platforms["win64"] = (WIN64_COMPILER, _WIN64_FLAGS, ".dll")
        for platform, (cc, flags, suffix) in platforms.items():
            binary = root / "binaries" / platform / f"{identifier}{suffix}"
            binary.parent.mkdir(parents=True)
            subprocess.run([cc, f"-I{sources}", *(str(sources / name) for name in compiled), "-o", str(binary),
                            *flags], check=True)
        with replacing(fmu) as temporary, zipfile.ZipFile(temporary, "w", zipfile.ZIP_DEFLATED) as zf:
            for path in sorted(root.rglob("*")):
                if path.is_file():
                    zf.write(path, path.relative_to(root).as_posix())
    return fmu


def build_native_fmus(out: Path | str, parameters: Mapping[str, Mapping[str, object]] | None = None,
                      names: Iterable[str] = FMUS) -> dict[str, Path]:
    """Build the FMUs ``names`` (by default all of `FMUS`) natively into ``out/<name>.fmu``.

    ``parameters`` are start values by FMU name; ``names`` may be a progress bar over them.
    """
    parameters = parameters or {}
    return {name: build_native_fmu(name, Path(out) / f"{name}.fmu", parameters.get(name, {}))
            for name in names}
