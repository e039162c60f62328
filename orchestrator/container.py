"""The whole loop of Fig. 2 as one FMU, for tools that import FMUs but not SSP (Simulink, Dymola, ``fmpy simulate``).

`build_container` packs the six FMUs of an archive into one co-simulation FMU
with FMU Manipulation Toolbox (PyPI ``fmu-manipulation-toolbox``,
``pip install fmu-manipulation-toolbox``, the extra ``[container]``), whose runtime ships in its wheel for
Linux and Windows on x86_64.  The container is of FMI 3.0 where every FMU of
the archive is (the FMI 3.0 native archive), else of FMI 2.0.  The container is written
from the archive's SSD and one experiment's parameter set:

* every connection of the SSD is a link between the embedded FMUs;
* the experiment's values are the embedded FMUs' start values: the toolbox's,
  which its runtime sets at instantiation; in FMI 3.0, each native FMU's own,
  built into it (`_build_in`);
* the parameters a user would change (`EXPOSED_PARAMETERS`: the admittance's
  M, D and K, and the push) are the container's parameters, named as
  ``--set`` names them (``admittance.Kx``) and starting at the experiment's
  values;
* the signals of the figures (`EXPOSED_OUTPUTS`) are its outputs, named as
  quadcosim's results name their columns (``plant.x``);
* its DefaultExperiment is the experiment's stop time and the SSD's step.

The toolbox's runtime steps the embedded FMUs in its parallel mode: each one
on the others' outputs of the communication point before the step, which is
quadcosim's ``--algorithm jacobi``; a container's run equals that one.
"""

from __future__ import annotations

import contextlib
import logging
import shutil
import tempfile
import zipfile
from collections.abc import Iterator, Mapping
from pathlib import Path

from lxml import etree

from ..atomic import replacing
from . import catalogue
from .builds import variant_name
from .engine.errors import ConfigurationError
from .engine.loading import load, model_description_of
from .engine.structure import si_exponents

#: The container's parameters: the admittance's apparent inertia, damping and stiffness, and the push.
EXPOSED_PARAMETERS = (*(f"admittance.{k}{axis}" for k in "MDK" for axis in "xyz"),
                      *(f"human.amplitude_{axis}" for axis in "xyz"), "human.t_start", "human.t_end")
#: The container's outputs: what the figures draw.
EXPOSED_OUTPUTS = (*(f"plant.{n}" for n in ("x", "y", "z", "phi", "theta", "psi")),
                   *(f"trajectory.{axis}d" for axis in "xyz"), *(f"admittance.{axis}r" for axis in "xyz"),
                   *(f"human.F{axis}" for axis in "xyz"), *(f"estimator.F{axis}" for axis in "xyz"))


def toolbox() -> type:
    """FMU Manipulation Toolbox's `FMUContainer`, or the error that says how to install it."""
    try:
        from fmu_manipulation_toolbox.container import FMUContainer
    except ImportError:
        raise ConfigurationError("a container FMU is built with FMU Manipulation Toolbox, which is not installed: "
                                 "pip install fmu-manipulation-toolbox (the extra [container] of quadcosim)") from None
    return FMUContainer


@contextlib.contextmanager
def _errors_only() -> Iterator[None]:
    """The toolbox's own log, errors only: its notes on our design (outputs that only the figures read, the
    feed-through loops that its parallel mode breaks as quadcosim's jacobi does) are not the user's concern."""
    log = logging.getLogger("fmu_manipulation_toolbox")
    level = log.level
    log.setLevel(logging.ERROR)
    try:
        yield
    finally:
        log.setLevel(level)


def _start_text(value: object) -> str:
    return ("true" if value else "false") if isinstance(value, bool) else repr(value)


def build_container(archive: Path | str, experiment: str, out: Path | str) -> Path:
    """Build ``out`` (a ``.fmu``): the system of ``archive`` running ``experiment``, as one FMU.

    ``experiment`` is one of the shipped experiments (`catalogue.names`); the
    archive's own parameter set of that name gives the values.
    """
    FMUContainer = toolbox()
    catalogue.check(experiment)
    out = Path(out)
    with load(archive, experiment) as loaded, tempfile.TemporaryDirectory(prefix="quadcosim_container_") as staging, \
            _errors_only():
        structure, experiment_set = loaded.structure, loaded.parameter_set
        folder = Path(staging)
        for name, spec in structure.components.items():
            shutil.copy(spec.source, folder / f"{name}.fmu")
        descriptions = {name: model_description_of(name, spec) for name, spec in structure.components.items()}
        identifier = variant_name(experiment)  # a C name, as FMI wants a model identifier
        fmi3 = all(md.fmiVersion.startswith("3") for md in descriptions.values())
        built_in = _build_in(folder, descriptions, experiment_set.values) if fmi3 else set()
        container = FMUContainer(identifier, folder, fmi_version=3 if fmi3 else 2)
        for name in structure.components:
            container.get_fmu(f"{name}.fmu")
        for connection in structure.connections:
            (start, output), (end, target) = connection.start, connection.end
            container.add_link(f"{start}.fmu", output, f"{end}.fmu", target)
        for key in EXPOSED_PARAMETERS:
            component, _, name = key.partition(".")
            container.add_input(key, f"{component}.fmu", name)
        for key, value in experiment_set.values.items():
            component, _, name = key.partition(".")
            if component not in built_in:
                container.add_start_value(f"{component}.fmu", name, _start_text(value))
        for key in EXPOSED_OUTPUTS:
            component, _, name = key.partition(".")
            container.add_output(f"{component}.fmu", name, key)
        container.start_time = structure.start_time or 0.0
        container.stop_time = experiment_set.stop_time or structure.stop_time
        container.make_fmu(f"{identifier}.fmu", step_size=structure.step_size)
        built = folder / f"{identifier}.fmu"
        description = _described(built, descriptions, f"quadcosim {experiment}: {experiment_set.description}")
        out.parent.mkdir(parents=True, exist_ok=True)
        with zipfile.ZipFile(built) as source, replacing(out) as temporary, \
                zipfile.ZipFile(temporary, "w", zipfile.ZIP_DEFLATED) as packed:
            for info in source.infolist():
                packed.writestr(info, description if info.filename == "modelDescription.xml" else source.read(info))
    return out


def _build_in(folder: Path, descriptions: Mapping[str, object], values: Mapping[str, object]) -> set[str]:
    """Build each native FMU in ``folder`` (``<component>.fmu``) whose parameters ``values`` set again, with those
    values as its own start values; the components so built.

    FMU Manipulation Toolbox's FMI 3.0 runtime sets the toolbox's start values in fmi3EnterInitializationMode,
    over whatever the importer set before it (where fmpy's ``start_values`` go), so that a user's value of a
    container parameter would be lost.  Built into the FMU, the experiment's value is the FMU's start, and the
    user's holds.  A value of a container parameter of another FMU is refused, for the same reason.
    """
    from ..fmus.native.build import build_native_fmu, component_of

    by_component: dict[str, dict[str, object]] = {}
    for key, value in values.items():
        component, _, name = key.partition(".")
        by_component.setdefault(component, {})[name] = value
    built = set()
    for component, parameters in by_component.items():
        kind = component_of(descriptions[component])
        if kind is not None:
            build_native_fmu(kind, folder / f"{component}.fmu", parameters, fmi_version=3)
            built.add(component)
        elif exposed := sorted(f"{component}.{name}" for name in parameters
                               if f"{component}.{name}" in EXPOSED_PARAMETERS):
            raise ConfigurationError(f"an FMI 3.0 container cannot take {', '.join(exposed)} of component "
                                     f"{component}, which is not a quadcosim native FMU: the container's runtime "
                                     "sets the experiment's value again at initialisation, over a user's")
    return built


def _described(container: Path, descriptions: Mapping[str, object], text: str) -> bytes:
    """The container's model description, completed from its FMUs': a unit on each of its variables (with the
    ``UnitDefinitions``), and its own description and authorship.

    The toolbox names the value passed along each link ``component.output``, as a local variable; where the
    container also exposes that output under the same name, the local one goes, so that names stay unique.
    """
    with zipfile.ZipFile(container) as archive:
        root = etree.fromstring(archive.read("modelDescription.xml"))
    fmi3 = root.get("fmiVersion").startswith("3")
    root.set("description", text)
    root.set("author", "quadcosim developers")
    root.set("license", "MIT; the container runtime is FMU Manipulation Toolbox's (BSD-2-Clause)")
    root.attrib.pop("copyright", None)
    variables = root.find("ModelVariables")
    by_index = {str(i): v.get("name") for i, v in enumerate(variables, start=1)}
    exposed = {v.get("name") for v in variables if v.get("causality") != "local"}
    for v in list(variables):
        if v.get("causality") == "local" and v.get("name") in exposed:
            variables.remove(v)
    position = {v.get("name"): str(i) for i, v in enumerate(variables, start=1)}
    for unknown in root.iter("Unknown"):  # FMI 2.0 refers to a variable by its position; 3.0 by value reference
        unknown.set("index", position[by_index[unknown.get("index")]])

    used = {}
    for v in variables:
        component, _, name = v.get("name").partition(".")
        md = descriptions.get(component)
        declared = next((m for m in md.modelVariables if m.name == name), None) if md else None
        typed = v if fmi3 else next(iter(v), None)  # FMI 2.0's type is the child of a ScalarVariable
        if declared is not None and declared.unit and typed is not None and typed.tag in ("Real", "Float64"):
            typed.set("unit", declared.unit)
            used[declared.unit] = next(u for u in md.unitDefinitions if u.name == declared.unit)
    if used:
        units = etree.Element("UnitDefinitions")
        for name in sorted(used):
            etree.SubElement(etree.SubElement(units, "Unit", name=name), "BaseUnit", si_exponents(used[name]))
        root.find("CoSimulation").addnext(units)
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)
