"""Native FMUs: C source FMUs generated from the model, compiled with ``cc`` (and cross-compiled for
win64 where mingw-w64 is installed), needing no Python.

Each component's Python slave (the pythonfmu source) is configured with the
build's parameters and started, so its model description, its variables and
the matrices it computed with `quadcosim.fmus.model` (the exact discretisation for the
build's step, the Kalman gain, the admittance maps) are those of the pythonfmu
FMU.  This module writes them out as C data, with a few lines of C per
component saying which vectors the matrices multiply; the controller's gain
expressions and the trajectory's formulas are printed from `quadcosim.fmus.model` by
sympy.  ``runtime.c`` is the FMI plumbing common to all.

Parameters compiled into matrices (`BAKED`) are fixed at build time; the
native FMU refuses any other value and names the rebuild command.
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
RUNTIME = ("runtime.c", "runtime.h", "saved_states.h")
FMI_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")

#: The parameters each native FMU compiles into its matrices.
BAKED = {
    "plant": model.VEHICLE_PARAMETERS,
    "plant_nonlinear": (),
    "estimator": model.VEHICLE_PARAMETERS + model.COVARIANCE_PARAMETERS,
    "admittance": tuple(f"{k}{axis}" for k in "MDK" for axis in "xyz") + ("track_desired_motion",),
    "controller": (),
    "trajectory": (),
    "human": (),
}
_RULES = {"finite": "FINITE", "> 0": "POSITIVE", ">= 0": "NON_NEGATIVE"}


def compiled_in(values: Mapping[str, object]) -> dict[str, object]:
    """The ``{"component.parameter": value}`` entries that a native build compiles in, sorted by name."""
    return {key: values[key] for key in sorted(values)
            if key.partition(".")[2] in BAKED.get(key.partition(".")[0], ())}


def configured_slave(component: str, parameters: Mapping[str, object], step: float) -> QuadcosimSlave:
    """The component's Python slave with ``parameters`` applied, validated and started.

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
    except ParameterError as error:
        raise ParameterError(f"{component}.{error.name}", error.value, error.rule) from None
    slave.start()
    return slave


# -- C text ------------------------------------------------------------------------------

def _number(x: float) -> str:
    return repr(float(x))


def _array(name: str, values: np.ndarray) -> str:
    flat = ", ".join(_number(x) for x in np.asarray(values, dtype=float).ravel())
    return f"static const double {name}[{np.size(values)}] = {{{flat}}};\n"


class _Names:
    """C expressions for a slave's variables: ``V(name)`` is ``s->v[<value reference>]``."""

    def __init__(self, slave: QuadcosimSlave) -> None:
        self.vr = {v.name: vr for vr, v in slave.vars.items()}

    def __call__(self, name: str) -> str:
        return f"s->v[{self.vr[name]}]"

    def symbols(self, names: tuple[str, ...]) -> list[sympy.Symbol]:
        return [sympy.Symbol(f"P{self.vr[n]}") for n in names]

    @staticmethod
    def ccode(expression: object) -> str:
        text = sympy.ccode(sympy.sympify(expression), standard="C99")
        return re.sub(r"\bP(\d+)\b", r"s->v[\1]", text).replace("TIME", "s->time")


def _gather(target: str, parts: list[tuple[str, int]]) -> str:
    """C lines copying ``parts`` (C array expression, length) one after another into ``target``."""
    lines, offset = [], 0
    for source, length in parts:
        lines.append(f"    for (i = 0; i < {length}; i++) {target}[{offset} + i] = {source}[i];")
        offset += length
    return "\n".join(lines)


def _values(V: _Names, names: tuple[str, ...], array: str) -> str:
    return "\n".join(f"    {array}[{i}] = {V(n)};" for i, n in enumerate(names))


def _linear_block(slave: QuadcosimSlave, step: float, inputs: tuple[str, ...], n: int) -> str:
    """x⁺ = [Φ Γ] (x, u) for the slave's `ZohCache`, as C data and an advance function."""
    V = _Names(slave)
    S = slave._meta.zoh(step)
    return (_array("STEP", S) + f"""
void model_advance(State *s, double h) {{
    double z[{S.shape[1]}], next[{n}];
    int i;
    (void)h;
    for (i = 0; i < {n}; i++) z[i] = s->x[i];
{_values(V, inputs, "(z + " + str(n) + ")")}
    matvec({n}, {S.shape[1]}, STEP, z, next);
    for (i = 0; i < {n}; i++) s->x[i] = next[i];
}}
""")


def _plant_interface(slave: QuadcosimSlave) -> str:
    """The start and the outputs that both vehicles share: ξ, then y = C ξ + v (eq. 18)."""
    V = _Names(slave)
    starts = "\n".join(f"    s->x[{i}] = {V(name + '0')};" for i, name in enumerate(model.STATE_NAMES))
    measured = "\n".join(f"    out[{model.N_STATES + r}] = s->x[{row}] + v[{r}];"
                         for r, row in enumerate(model.MEASURED_STATES))
    noise = f"{V('noise_variance')}, {V('noise_sample_time')}"
    return f"""
void model_start(State *s) {{
{starts}
    noise_start(s, {V('noise_variance')}, {V('noise_sample_time')}, {V('seed')});
}}

void model_outputs(State *s, double *out) {{
    const double *v = noise_at(s, s->time, {noise});
    int i;
    for (i = 0; i < {model.N_STATES}; i++) out[i] = s->x[i];
{measured}
}}
"""


def _plant(slave: QuadcosimSlave, step: float) -> str:
    return (_linear_block(slave, step, model.INPUT_NAMES + model.FORCE_NAMES, model.N_STATES)
            + _plant_interface(slave))


def _plant_nonlinear(slave: QuadcosimSlave, step: float) -> str:
    """`model.nonlinear_derivative` printed for each variant, integrated as `model.rk4` does."""
    V = _Names(slave)
    n = model.N_STATES
    names = model.VEHICLE_PARAMETERS + model.NONLINEAR_PARAMETERS
    xi, u = list(sympy.symbols(f"X0:{n}")), list(sympy.symbols("U0:7"))

    def ccode(expression: object, state: str = "x") -> str:
        """C for an expression of ξ (``X<i>``, read from ``state``), u (``U<i>``) and the parameters."""
        text = re.sub(r"\bX(\d+)\b", state + r"[\1]", V.ccode(expression))
        return re.sub(r"\bU(\d+)\b", r"u[\1]", text)

    def derivative(variant: int) -> str:
        f = model.nonlinear_derivative(xi, u, *V.symbols(names), variant, trig=sympy)
        shared, values = sympy.cse(f, symbols=sympy.numbered_symbols("w"))
        lines = [f"    const double {w} = {ccode(e)};" for w, e in shared]
        lines += [f"    dx[{i}] = {ccode(e)};" for i, e in enumerate(values)]
        body = "\n".join(lines)
        return f"""
static void derivative_{variant}(const State *s, const double *x, const double *u, double *dx) {{
    (void)s; (void)x; (void)u;
{body}
}}
"""
    inputs = model.INPUT_NAMES + model.FORCE_NAMES
    torque = model.authors_torque(xi, u, *V.symbols(("Ix", "Iy", "Iz", "T2")))
    torque_lines = "\n".join(f"        s->x[{12 + i}] = {ccode(e, 's->x')};" for i, e in enumerate(torque))
    rigid, authors = model.NONLINEAR_RIGID_BODY, model.NONLINEAR_AUTHORS
    return derivative(rigid) + derivative(authors) + f"""
static void derivative(const State *s, const double *x, const double *u, double *dx) {{
    if ((int){V('variant')} == {authors}) derivative_{authors}(s, x, u, dx);
    else derivative_{rigid}(s, x, u, dx);
}}

/* model.rk4 over model.substeps_for(h, max_substep) substeps, with the inputs held */
void model_advance(State *s, double h) {{
    double u[7], k1[{n}], k2[{n}], k3[{n}], k4[{n}], y[{n}];
    double substeps = ceil(h / {V('max_substep')} - 1e-9), dt;
    int i, j;
    if (!(substeps >= 1.0)) substeps = 1.0;
    if (substeps > {model.MAX_SUBSTEPS}) substeps = {model.MAX_SUBSTEPS};
    dt = h / substeps;
{_values(V, inputs, "u")}
    for (j = 0; j < substeps; j++) {{
        derivative(s, s->x, u, k1);
        for (i = 0; i < {n}; i++) y[i] = s->x[i] + 0.5 * dt * k1[i];
        derivative(s, y, u, k2);
        for (i = 0; i < {n}; i++) y[i] = s->x[i] + 0.5 * dt * k2[i];
        derivative(s, y, u, k3);
        for (i = 0; i < {n}; i++) y[i] = s->x[i] + dt * k3[i];
        derivative(s, y, u, k4);
        for (i = 0; i < {n}; i++) s->x[i] = s->x[i] + dt / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
    }}
    if ((int){V('variant')} == {authors}) {{
{torque_lines}
    }}
}}
""" + _plant_interface(slave)


def _estimator(slave: QuadcosimSlave, step: float) -> str:
    return _linear_block(slave, step, model.INPUT_NAMES + model.MEASUREMENT_NAMES, model.N_AUGMENTED) + f"""
void model_start(State *s) {{
    int i;
    for (i = 0; i < {model.N_AUGMENTED}; i++) s->x[i] = 0.0;
}}

void model_outputs(State *s, double *out) {{
    int i;
    for (i = 0; i < {model.N_AUGMENTED}; i++) out[i] = s->x[i];
}}
"""


def _admittance(slave: QuadcosimSlave, step: float) -> str:
    """Eq. (16), or (15) with ``track_desired_motion``; the switch of `model.switch_force`, `model.DwellSwitch`."""
    V = _Names(slave)
    S = slave._meta.zoh(step)
    desired = model.DESIRED_NAMES
    force = ", ".join(V(n) for n in model.FORCE_NAMES)
    return (_array("STEP", S) + _array("OUT", slave._meta.output_map) + f"""
static void applied_force(const State *s, double a[3]) {{
    const double F[3] = {{{force}}};
    const double threshold = {V('threshold')};
    const int mode = (int){V('switch_mode')};
    int i;
    for (i = 0; i < 3; i++) {{
        int pass = mode == {model.SWITCH_POSITIVE} ? F[i] > threshold
                 : mode == {model.SWITCH_ABSOLUTE} ? fabs(F[i]) > threshold : s->switch_on;
        a[i] = pass ? F[i] : 0.0;
    }}
}}

/* z = (X_r, v_r, X_d, Xd', Xd'', F_applied) */
static void signals(const State *s, double z[18], double a[3]) {{
    int i;
    applied_force(s, a);
    for (i = 0; i < 6; i++) z[i] = s->x[i];
{_values(V, desired, "(z + 6)")}
    for (i = 0; i < 3; i++) z[15 + i] = a[i];
}}

void model_start(State *s) {{
    if ({V('track_desired_motion')} != 0.0) {{
{chr(10).join(f"        s->x[{i}] = {V(n)};" for i, n in enumerate(desired[:6]))}
    }} else {{
{chr(10).join(f"        s->x[{i}] = {V(axis + 'r0')};" for i, axis in enumerate("xyz"))}
        s->x[3] = s->x[4] = s->x[5] = 0.0;
    }}
    s->switch_on = 0;
    s->elapsed = 0.0;
}}

void model_outputs(State *s, double *out) {{
    double z[18], a[3];
    int i;
    if ({V('bypass')} != 0.0) {{
{_values(V, desired, "out")}
        for (i = 9; i < 12; i++) out[i] = 0.0;
        return;
    }}
    signals(s, z, a);
    matvec(9, 18, OUT, z, out);
    for (i = 0; i < 3; i++) out[9 + i] = a[i];
}}

void model_advance(State *s, double h) {{
    double z[18], a[3], next[6];
    int i;
    if ({V('bypass')} != 0.0) return;
    signals(s, z, a);
    matvec(6, 18, STEP, z, next);
    for (i = 0; i < 6; i++) s->x[i] = next[i];
    if ((int){V('switch_mode')} == {model.SWITCH_DWELL}) {{
        const double F[3] = {{{force}}};
        int above = sqrt(F[0] * F[0] + F[1] * F[1] + F[2] * F[2]) > {V('threshold')};
        if (above == s->switch_on) {{
            s->elapsed = 0.0;
        }} else {{
            s->elapsed += h;
            if (s->elapsed > {V('dwell')}) {{
                s->switch_on = above;
                s->elapsed = 0.0;
            }}
        }}
    }}
}}
""")


def _controller(slave: QuadcosimSlave, step: float) -> str:
    """Eq. (24), with the entries of K_ξ and K_r printed from `model.controller_gains`."""
    V = _Names(slave)
    gains = (*model.GAIN_NAMES, "m", "g")
    inputs = model.STATE_NAMES + model.CONTROLLER_REFERENCE_NAMES

    def entries(feedforward: bool) -> str:
        K = np.hstack(model.controller_gains(*V.symbols(gains), acc_feedforward=feedforward))
        return "\n".join(f"        K[{i * K.shape[1] + j}] = {V.ccode(K[i, j])};"
                         for i in range(K.shape[0]) for j in range(K.shape[1]) if K[i, j] != 0)
    return f"""
void model_start(State *s) {{ (void)s; }}

void model_advance(State *s, double h) {{ (void)s; (void)h; }}

void model_outputs(State *s, double *out) {{
    double K[{4 * len(inputs)}] = {{0.0}}, z[{len(inputs)}];
    if ({V('acc_feedforward')} != 0.0) {{
{entries(True)}
    }} else {{
{entries(False)}
    }}
{_values(V, inputs, "z")}
    matvec(4, {len(inputs)}, K, z, out);
}}
"""


def _trajectory(slave: QuadcosimSlave, step: float) -> str:
    """`model.desired_trajectory`, printed for both modes."""
    V = _Names(slave)

    def formulas(mode: int) -> str:
        d = model.desired_trajectory(sympy.Symbol("TIME"), mode, V.symbols(("px", "py", "pz")),
                                     V.symbols(("cx", "cy", "cz")), *V.symbols(("radius", "omega", "climb")))
        return "\n".join(f"        out[{i}] = {V.ccode(e)};" for i, e in enumerate(d))
    return f"""
void model_start(State *s) {{ (void)s; }}

void model_advance(State *s, double h) {{ (void)s; (void)h; }}

void model_outputs(State *s, double *out) {{
    if ((int){V('mode')} == {model.TRAJECTORY_POINT}) {{
{formulas(model.TRAJECTORY_POINT)}
    }} else {{
{formulas(model.TRAJECTORY_CIRCLE)}
    }}
    out[9] = {V('yaw')};
}}
"""


def _human(slave: QuadcosimSlave, step: float) -> str:
    """`model.push`: the amplitude for t_start ≤ t < t_end, edges within `model.EDGE_TOLERANCE`."""
    V = _Names(slave)
    tol = _number(model.EDGE_TOLERANCE)
    return f"""
void model_start(State *s) {{ (void)s; }}

void model_advance(State *s, double h) {{ (void)s; (void)h; }}

void model_outputs(State *s, double *out) {{
    int on = s->time >= {V('t_start')} - {tol} && s->time < {V('t_end')} - {tol};
    out[0] = on ? {V('amplitude_x')} : 0.0;
    out[1] = on ? {V('amplitude_y')} : 0.0;
    out[2] = on ? {V('amplitude_z')} : 0.0;
}}
"""


_GENERATORS: dict[str, Callable[[QuadcosimSlave, float], str]] = {
    "plant": _plant, "plant_nonlinear": _plant_nonlinear, "estimator": _estimator, "admittance": _admittance,
    "controller": _controller, "trajectory": _trajectory, "human": _human,
}
_N_STATES = {"plant": model.N_STATES, "plant_nonlinear": model.N_STATES, "estimator": model.N_AUGMENTED,
             "admittance": 6}


def _variables_table(component: str, slave: QuadcosimSlave) -> str:
    rows = []
    for vr, v in slave.vars.items():
        kind = "INTEGER" if isinstance(v, Integer) else "BOOLEAN" if isinstance(v, Boolean) else "REAL"
        causality = {Fmi2Causality.parameter: "PARAMETER", Fmi2Causality.input: "INPUT"}.get(v.causality,
                                                                                              "OUTPUT")
        start = 0.0 if causality == "OUTPUT" else float(v.getter())
        choices = slave._meta.choices.get(v.name, ())
        rows.append(f'    {{"{v.name}", {kind}, {causality}, {_RULES[slave._meta.rules.get(v.name, "finite")]}, '
                    f'{int(v.name in BAKED[component] and causality == "PARAMETER")}, '
                    f'{int(v.name in slave._meta.tunable)}, {_number(start)}, '
                    f'{len(choices)}, "{choices}", {slave._meta.output_slots.get(vr, 0)}}},')
    index = {v.name: vr for vr, v in slave.vars.items()}
    # C has no empty arrays: an FMU without ordered parameters carries one unused pair
    ordered = [f"{{{index[a]}, {index[b]}}}" for a, b in slave._meta.ordered] or ["{0, 0}"]
    return ("const Variable VARIABLES[N_VARIABLES] = {\n" + "\n".join(rows) + "\n};\n"
            f"const int N_ORDERED = {len(slave._meta.ordered)};\n"
            f"const int ORDERED[][2] = {{{', '.join(ordered)}}};\n")


def _model_description(slave: QuadcosimSlave, step: float) -> bytes:
    root = slave.to_xml()
    root.set("generationTool", "quadcosim native build")
    cosim = root.find("CoSimulation")
    cosim.set("needsExecutionTool", "false")
    cosim.set("canHandleVariableCommunicationStepSize", "false")
    cosim.set("canNotUseMemoryManagementFunctions", "true")
    cosim.set("canGetAndSetFMUstate", "true")
    cosim.set("canSerializeFMUstate", "true")
    files = SubElement(cosim, "SourceFiles")
    for name in ("runtime.c", "model.c"):
        SubElement(files, "File", name=name)
    root.find("DefaultExperiment").set("stepSize", repr(step))
    return parseString(tostring(root, "UTF-8")).toprettyxml(encoding="UTF-8")


#: The C compiler that builds the native FMUs (any compiler that takes cc's options will do).
COMPILER = "cc"
#: The cross-compiler of the win64 binaries (Debian: gcc-mingw-w64-x86-64); without it, linux64 only.
WIN64_COMPILER = "x86_64-w64-mingw32-gcc"
_FLAGS = ["-std=c99", "-O2", "-Wall", "-shared"]
# C99 printf (%zu) from mingw's own stdio, and libgcc linked in: the DLL needs only Windows' system DLLs.
_WIN64_FLAGS = [*_FLAGS, "-D__USE_MINGW_ANSI_STDIO=1", "-static", "-static-libgcc", "-s", "-lm"]


def build_native_fmu(component: str, fmu: Path, step: float = 1e-3,
                     parameters: Mapping[str, object] | None = None, compiler: str = COMPILER) -> Path:
    """Generate, compile and pack the native FMU of one component with communication step ``step``.

    The FMU carries a linux64 binary and, where `WIN64_COMPILER` is installed, a win64 DLL.
    """
    slave = configured_slave(component, parameters or {}, step)
    n_outputs = len(slave._meta.output_slots)
    header = (f"#define N_VARIABLES {len(slave.vars)}\n#define N_OUTPUTS {n_outputs}\n"
              f"#define N_STATES {_N_STATES.get(component, 0)}\n#define STEP_SIZE {_number(step)}\n"
              f"#define MAX_NOISE_SAMPLES_PER_STEP {model.MAX_NOISE_SAMPLES_PER_STEP}\n")
    source = ("/* Generated by quadcosim (fmus/native) from the Python model; do not edit. */\n"
              "#include <math.h>\n#include \"runtime.h\"\n\n"
              + _variables_table(component, slave) + _GENERATORS[component](slave, step))
    # a serialised state restores only into an FMU built from the same sources
    digest = hashlib.sha1(source.encode() + b"".join((HERE / name).read_bytes() for name in RUNTIME))
    header += f"#define MODEL_DIGEST 0x{digest.hexdigest()[:16]}ULL\n"
    identifier = slave.modelName
    fmu.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="quadcosim_native_") as staging:
        root = Path(staging)
        sources = root / "sources"
        sources.mkdir()
        for name in RUNTIME:
            shutil.copy2(HERE / name, sources / name)
        for name in FMI_HEADERS:
            shutil.copy2(Path(fmpy.__file__).parent / "c-code" / name, sources / name)
        (sources / "model.h").write_text("/* Generated by quadcosim; do not edit. */\n" + header)
        (sources / "model.c").write_text(source)
        (root / "modelDescription.xml").write_bytes(_model_description(slave, step))
        platforms = {"linux64": (compiler, [*_FLAGS, "-fPIC", "-lm"], ".so")}
        if shutil.which(WIN64_COMPILER):
            platforms["win64"] = (WIN64_COMPILER, _WIN64_FLAGS, ".dll")
        for platform, (cc, flags, suffix) in platforms.items():
            binary = root / "binaries" / platform / f"{identifier}{suffix}"
            binary.parent.mkdir(parents=True)
            subprocess.run([cc, f"-I{sources}", str(sources / "runtime.c"), str(sources / "model.c"), "-o",
                            str(binary), *flags], check=True)
        with replacing(fmu) as temporary, zipfile.ZipFile(temporary, "w", zipfile.ZIP_DEFLATED) as zf:
            for path in sorted(root.rglob("*")):
                if path.is_file():
                    zf.write(path, path.relative_to(root).as_posix())
    return fmu


def build_native_fmus(out: Path | str, step: float = 1e-3,
                      parameters: Mapping[str, Mapping[str, object]] | None = None,
                      names: Iterable[str] = FMUS) -> dict[str, Path]:
    """Build the FMUs ``names`` (by default all of `FMUS`) natively into ``out/<name>.fmu``.

    ``parameters`` are by FMU name; ``names`` may be a progress bar over them.
    """
    parameters = parameters or {}
    return {name: build_native_fmu(name, Path(out) / f"{name}.fmu", step, parameters.get(name, {}))
            for name in names}
