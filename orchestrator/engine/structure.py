"""Reading SSP 1.0 files: the system structure (SSD), parameter sets (SSV) and archives (.ssp).

Each file is validated against the SSP 1.0 schemas that fmpy ships before it
is read.  Problems are reported as `StructureError`, whose message names the
file and the offending element.
"""

from __future__ import annotations

import importlib.util
import math
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from typing import TYPE_CHECKING

from lxml import etree

from ...atomic import replacing
from .errors import UserError

if TYPE_CHECKING:
    from fmpy.model_description import ModelDescription

# found without importing fmpy (and numpy), so that reading an SSV is quick
SCHEMA_DIR = Path(importlib.util.find_spec("fmpy").submodule_search_locations[0]) / "ssp" / "schema"
NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "oms": "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
    "qc": "urn:quadcosim:ssp",
}
#: The communication step when the SSD states none.
DEFAULT_STEP = 1e-3
#: Limits on what an archive (an .ssp, or an FMU in it) may unpack to: in all, and per compressed byte.
MAX_UNPACKED_BYTES = 1 << 30
MAX_COMPRESSION_RATIO = 200


class StructureError(UserError, ValueError):
    """A malformed or inconsistent SSD, SSV or SSP archive."""


@dataclass(frozen=True)
class Connector:
    name: str
    kind: str
    unit: str | None
    type: str | None = None  # Real, Integer, Boolean, String or Enumeration, as the SSD declares it


@dataclass
class ComponentSpec:
    """An SSD component: its FMU and its declared connectors.

    ``origin`` names the FMU as the user knows it (``my.ssp:resources/plant.fmu``)
    where ``source`` is a path in a temporary unpacking of an archive.
    """

    name: str
    source: Path
    connectors: dict[str, Connector]
    origin: str | None = None

    @property
    def shown(self) -> str:
        """How messages name the FMU."""
        return self.origin or str(self.source)


@dataclass(frozen=True)
class Connection:
    start: tuple[str, str]
    end: tuple[str, str]

    def __str__(self) -> str:
        return f"{'.'.join(self.start)} -> {'.'.join(self.end)}"


@dataclass
class ParameterSet:
    """An SSV, or the bindings of one name in an SSD: values by ``component.parameter`` name, and the
    experiment's stop time."""

    name: str
    description: str
    values: dict[str, float | int | bool | str] = field(default_factory=dict)
    stop_time: float | None = None


@dataclass
class SystemStructure:
    """What the master needs of an SSD.

    ``bindings`` is what the SSD binds, read as SSP specifies: every
    ParameterBinding of every component applied in document order, a later
    value of a parameter replacing an earlier one.  ``parameter_sets`` are the
    same bindings by the name of their parameter set, as ecos's
    ``--parameterSet`` selects them.
    """

    name: str
    components: dict[str, ComponentSpec]
    connections: list[Connection]
    start_time: float = 0.0
    stop_time: float | None = None
    step_size: float = DEFAULT_STEP
    parameter_sets: dict[str, ParameterSet] = field(default_factory=dict)
    bindings: ParameterSet | None = None


def _parse(path: Path, schema: str, what: str) -> etree._Element:
    try:
        root = etree.parse(str(path)).getroot()
    except OSError as error:
        raise StructureError(f"cannot read {what} {path}: {error}") from None
    except etree.XMLSyntaxError as error:
        raise StructureError(f"malformed {what} {path}: {error}") from None
    validator = etree.XMLSchema(file=str(SCHEMA_DIR / schema))
    if not validator.validate(root):
        first = validator.error_log[0]
        raise StructureError(f"malformed {what} {path}, line {first.line}: {first.message}")
    return root


def _float(element: etree._Element | None, attribute: str, where: str = "") -> float | None:
    """The number of ``attribute``, None where the element or the attribute is absent."""
    if element is None or element.get(attribute) is None:
        return None
    try:
        return float(element.get(attribute))
    except ValueError:
        raise StructureError(f"{where}: {attribute} {element.get(attribute)!r} is not a number") from None


def read_ssd(path: Path | str, inside: Path | None = None) -> SystemStructure:
    """Read and check an SSD; component sources are resolved against its folder.

    With ``inside`` (an unpacked archive's folder), a ParameterBinding's SSV outside that folder is refused
    before it is read, as an FMU outside the archive is (`place_in_archive`).
    """
    path = Path(path)
    root = _parse(path, "SystemStructureDescription.xsd", "SSD")
    system = root.find("ssd:System", NS)
    if system.find("ssd:Elements/ssd:System", NS) is not None:
        raise StructureError(f"SSD {path}: nested systems are not supported")
    components, parameter_sets, bound = {}, {}, []
    for element in system.findall("ssd:Elements/ssd:Component", NS):
        name = element.get("name")
        if name in components:
            raise StructureError(f"SSD {path}: two components are named {name!r}")
        connectors = {}
        for c in element.findall("ssd:Connectors/ssd:Connector", NS):
            real = c.find("ssc:Real", NS)
            declared = next((etree.QName(t).localname for t in c if etree.QName(t).namespace == NS["ssc"]), None)
            connectors[c.get("name")] = Connector(c.get("name"), c.get("kind"),
                                                  real.get("unit") if real is not None else None, declared)
        components[name] = ComponentSpec(name, path.parent / element.get("source"), connectors)
        bound += _read_bindings(path, element, parameter_sets, inside)
    connections, fed = [], {}
    for c in system.findall("ssd:Connections/ssd:Connection", NS):
        if c.get("startElement") is None or c.get("endElement") is None:
            raise StructureError(f"SSD {path}: connections to the system's own connectors are not supported")
        connection = Connection((c.get("startElement"), c.get("startConnector")),
                                (c.get("endElement"), c.get("endConnector")))
        _check_connection(path, components, connection)
        if connection.end in fed:
            raise StructureError(f"SSD {path}: input {'.'.join(connection.end)} is connected twice: "
                                 f"{fed[connection.end]} and {connection}")
        fed[connection.end] = connection
        connections.append(connection)

    experiment = root.find("ssd:DefaultExperiment", NS)
    where = f"SSD {path}"
    steps = [_float(system.find("ssd:Annotations/ssc:Annotation/oms:Annotations/oms:SimulationInformation/"
                                "oms:FixedStepMaster", NS), "stepSize", where),
             _float(root.find("ssd:DefaultExperiment/ssd:Annotations/ssc:Annotation/osp:Algorithm/"
                              "osp:FixedStepAlgorithm", NS), "baseStepSize", where)]
    step = next((s for s in steps if s is not None), DEFAULT_STEP)
    if not (math.isfinite(step) and step > 0):  # never silently another step
        raise StructureError(f"{where}: communication step {step!r} is refused: it must be > 0")
    start = _float(experiment, "startTime", where)
    return SystemStructure(root.get("name"), components, connections,
                           start_time=start if start is not None else 0.0,
                           stop_time=_float(experiment, "stopTime", where), step_size=step,
                           parameter_sets=parameter_sets, bindings=_in_document_order(root.get("name"), bound))


def _read_bindings(path: Path, component: etree._Element, parameter_sets: dict[str, ParameterSet],
                   inside: Path | None = None) -> list[ParameterSet]:
    """Add a component's ParameterBindings (inline, or an SSV by ``source``) to ``parameter_sets``.

    Returns them in document order, their values named ``component.parameter``.
    """
    name = component.get("name")
    bound_here = []
    for binding in component.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
        where = f"SSD {path}: component {name}: ParameterBinding"
        if binding.get("prefix") or binding.find("ssd:ParameterMapping", NS) is not None:
            raise StructureError(f"{where}: prefixes and parameter mappings are not supported")
        if binding.get("source"):
            source = path.parent / binding.get("source")
            if inside is not None and not source.resolve().is_relative_to(inside.resolve()):
                raise StructureError(f"{where}: its source {binding.get('source')} is outside the archive")
            element = _parse(source, "SystemStructureParameterValues.xsd", "SSV")
        else:
            element = binding.find("ssd:ParameterValues/ssv:ParameterSet", NS)
            if element is None:
                raise StructureError(f"{where} has neither a source nor an ssv:ParameterSet")
        bound = _parameter_set(element, where)
        bound.values = {f"{name}.{key}": value for key, value in bound.values.items()}
        bound_here.append(bound)
        merged = parameter_sets.setdefault(bound.name, ParameterSet(bound.name, bound.description,
                                                                    stop_time=bound.stop_time))
        if bound.stop_time is not None and merged.stop_time not in (None, bound.stop_time):
            raise StructureError(f"{where}: parameter set {bound.name} has stop time {bound.stop_time!r} here and "
                                 f"{merged.stop_time!r} on another component")
        merged.stop_time = merged.stop_time if merged.stop_time is not None else bound.stop_time
        merged.values.update(bound.values)
    return bound_here


def _in_document_order(name: str, bound: list[ParameterSet]) -> ParameterSet | None:
    """The bindings ``bound`` applied in document order, a later value replacing an earlier one; None if
    there are none.  Named after the parameter set where all bear one name, else after the SSD ``name``."""
    if not bound:
        return None
    names = {b.name for b in bound}
    reading = ParameterSet(bound[0].name if len(names) == 1 else name, bound[0].description)
    for b in bound:
        reading.values.update(b.values)
        reading.stop_time = b.stop_time if b.stop_time is not None else reading.stop_time
    return reading


def _check_connection(path: Path, components: dict[str, ComponentSpec], connection: Connection) -> None:
    ends = []
    for (element, connector), kind in ((connection.start, "output"), (connection.end, "input")):
        if element not in components:
            raise StructureError(f"SSD {path}: connection {connection}: no component {element!r}")
        declared = components[element].connectors.get(connector)
        if declared is None:
            raise StructureError(f"SSD {path}: connection {connection}: component {element} "
                                 f"has no connector {connector!r}")
        if declared.kind != kind:
            raise StructureError(f"SSD {path}: connection {connection}: {element}.{connector} "
                                 f"is an {declared.kind}, not an {kind}")
        ends.append(declared)
    if ends[0].unit != ends[1].unit:
        raise StructureError(f"SSD {path}: unit mismatch on connection {connection}: "
                             f"{ends[0].unit} -> {ends[1].unit}")


def read_ssv(path: Path | str) -> ParameterSet:
    """Read an SSV parameter set, with the stop time of its quadcosim annotation if any."""
    path = Path(path)
    return _parameter_set(_parse(path, "SystemStructureParameterValues.xsd", "SSV"), f"SSV {path}")


def _parameter_set(root: etree._Element, where: str) -> ParameterSet:
    """An ``ssv:ParameterSet`` element's values, and the stop time of its quadcosim annotation if any."""
    values: dict[str, float | int | bool | str] = {}
    for p in root.findall("ssv:Parameters/ssv:Parameter", NS):
        name, value = p.get("name"), p[0]
        kind, text = etree.QName(value).localname, value.get("value")
        if name in values:
            raise StructureError(f"{where}: parameter {name} is given twice")
        if kind not in _READ_VALUE:
            raise StructureError(f"{where}: parameter {name} is of unsupported type {kind}")
        try:  # inline bindings reach here unchecked by the schema, whose SSD admits any content there
            values[name] = _READ_VALUE[kind](text)
        except (TypeError, ValueError):
            raise StructureError(f"{where}: parameter {name} = {text!r} is not {_WHAT_VALUE[kind]}") from None
    experiment = root.find("ssv:Annotations/ssc:Annotation/qc:Experiment", NS)
    return ParameterSet(root.get("name"), root.get("description") or "", values,
                        stop_time=_float(experiment, "stopTime", where))


def _boolean(text: str) -> bool:
    if text not in ("true", "false", "1", "0"):  # xs:boolean
        raise ValueError(text)
    return text in ("true", "1")


#: How an SSV value's text is read, by its element, and what it must be.
_READ_VALUE = {"Real": float, "Integer": int, "Boolean": _boolean}
_WHAT_VALUE = {"Real": "a number", "Integer": "a whole number", "Boolean": "true, false, 1 or 0"}


def check_zip(path: Path, what: str) -> None:
    """Refuse ``path`` unless it is a zip whose entries stay inside it and unpack to a bounded size.

    ``what`` names it in the message.  Entries with an absolute path or ``..``
    are refused, and so is more than `MAX_UNPACKED_BYTES` in all or a ratio
    of unpacked to packed size above `MAX_COMPRESSION_RATIO`.
    """
    try:
        with zipfile.ZipFile(path) as zf:
            entries = zf.infolist()
    except zipfile.BadZipFile:
        raise StructureError(f"{what} {path.name} is not a zip file") from None
    except OSError as error:
        raise StructureError(f"cannot read {what} {path}: {error}") from None
    for entry in entries:
        pure = PurePosixPath(entry.filename.replace("\\", "/"))
        if pure.is_absolute() or ".." in pure.parts or (pure.parts and ":" in pure.parts[0]):
            raise StructureError(f"{what} {path.name}: entry {entry.filename!r} escapes the archive")
    unpacked = sum(entry.file_size for entry in entries)
    packed = max(1, sum(entry.compress_size for entry in entries))
    if unpacked > MAX_UNPACKED_BYTES or unpacked > MAX_COMPRESSION_RATIO * packed:
        raise StructureError(f"{what} {path.name} would unpack to {unpacked / 2**20:.1f} MiB from "
                             f"{packed / 2**20:.1f} MiB: more than {MAX_UNPACKED_BYTES / 2**20:.0f} MiB or "
                             f"{MAX_COMPRESSION_RATIO} times its size is refused")


def extract_archive(archive: Path | str, destination: Path | str) -> Path:
    """Unpack an ``.ssp`` into ``destination`` and return the path of its SSD.

    The archive is checked first (`check_zip`); nothing is written for one that is refused.
    The bytes written are counted too, so an entry that lies about its size is stopped.
    """
    archive, destination = Path(archive), Path(destination)
    check_zip(archive, "SSP archive")
    written = 0
    try:
        with zipfile.ZipFile(archive) as zf:
            if "SystemStructure.ssd" not in zf.namelist():
                raise StructureError(f"SSP archive {archive} has no SystemStructure.ssd at its root")
            for entry in zf.infolist():
                target = destination / entry.filename
                if entry.is_dir():
                    target.mkdir(parents=True, exist_ok=True)
                    continue
                target.parent.mkdir(parents=True, exist_ok=True)
                with zf.open(entry) as source, open(target, "wb") as out:
                    while chunk := source.read(1 << 20):
                        written += len(chunk)
                        if written > MAX_UNPACKED_BYTES:
                            raise StructureError(f"SSP archive {archive} unpacks to more than "
                                                 f"{MAX_UNPACKED_BYTES / 2**20:.0f} MiB: refused")
                        out.write(chunk)
    except zipfile.BadZipFile as error:
        raise StructureError(f"SSP archive {archive} is corrupt: {error}") from None
    except OSError as error:
        raise StructureError(f"cannot read SSP archive {archive}: {error}") from None
    return destination / "SystemStructure.ssd"


def place_in_archive(structure: SystemStructure, folder: Path, archive: Path, allow_external_fmus: bool) -> None:
    """Name each component's FMU as inside ``archive`` (unpacked into ``folder``), for messages.

    A component whose FMU is not inside the archive is refused unless ``allow_external_fmus``.
    """
    inside = folder.resolve()
    for name, spec in structure.components.items():
        source = spec.source.resolve()
        if source.is_relative_to(inside):
            spec.origin = f"{archive}:{source.relative_to(inside)}"
        elif not allow_external_fmus:
            raise StructureError(f"component {name}: its source {spec.source} is outside the archive; pass "
                                 "--allow-external-fmus (allow_external_fmus=True) to load it")


#: The SSP connector type of each FMI variable type.
# SSP 1.0 names FMI 2.0's types; FMI 3.0's Float64 and Int32 are its Real and Integer
_CONNECTOR_TYPES = {"Real": "Real", "Integer": "Integer", "Boolean": "Boolean", "Enumeration": "Integer",
                    "Float64": "Real", "Int32": "Integer"}


def write_ssd(ssd: Path, out: Path, sources: Mapping[str, tuple[str, str]],
              descriptions: Mapping[str, ModelDescription],
              experiment: ParameterSet | None = None, ssd_name: str | None = None) -> Path:
    """Write a copy of an SSD for the components' FMUs, with their parameters and one experiment.

    ``sources`` maps a component's name to its new ``(source, description)``;
    ``descriptions`` each component's FMU model description (fmpy's).  Each
    component gets a connector for every input, output and parameter of its FMU
    that the SSD does not declare, the SSD the units they use and, with
    ``experiment``, each component one inline ParameterBinding: its values for
    that component, in a parameter set named after the experiment.  The SSD's
    DefaultExperiment then takes the experiment's stop time, and its
    description says what it binds.  ``ssd_name`` renames the SSD (the variant
    name that OMSimulator keys an archive's SSDs by).

    One experiment at most: SSP applies every binding, in order, so an SSD
    that bound several would be read as one mixture of them by a strict
    reader, as the last by OMSimulator and as the first by libcosim.
    """
    tree = etree.parse(str(ssd))
    root = tree.getroot()
    for name, (source, description) in sources.items():
        component = root.find(f"ssd:System/ssd:Elements/ssd:Component[@name='{name}']", NS)
        component.set("source", source)
        component.set("description", description)
    units: dict[str, object] = {}  # the FMUs' unit definitions that the connectors use, by name
    for name, md in descriptions.items():
        component = root.find(f"ssd:System/ssd:Elements/ssd:Component[@name='{name}']", NS)
        connectors = component.find("ssd:Connectors", NS)
        if connectors is None:  # an SSD element's children come in the schema's order: Connectors first
            connectors = etree.Element(f"{{{NS['ssd']}}}Connectors")
            component.insert(0, connectors)
        declared = {c.get("name") for c in connectors}
        wanted = [v for v in md.modelVariables
                  if v.causality in ("input", "output", "parameter") and v.name not in declared]
        for v in sorted(wanted, key=lambda v: v.causality == "parameter"):  # inputs and outputs, then parameters
            connector = etree.SubElement(connectors, f"{{{NS['ssd']}}}Connector", name=v.name, kind=v.causality)
            if v.description:
                connector.set("description", v.description)
            kind = etree.SubElement(connector, f"{{{NS['ssc']}}}{_CONNECTOR_TYPES[v.type]}")
            if v.unit:
                kind.set("unit", v.unit)
                units[v.unit] = next(u for u in md.unitDefinitions if u.name == v.unit)
        if experiment is not None:
            _write_binding(component, name, experiment)
    _declare_units(root, units)
    if ssd_name is not None:
        root.set("name", ssd_name)
    if experiment is not None:
        root.set("description", f"{root.get('description')}; binds experiment {experiment.name}: "
                                f"{experiment.description}")
        if experiment.stop_time is not None:
            root.find("ssd:DefaultExperiment", NS).set("stopTime", repr(experiment.stop_time))
    etree.cleanup_namespaces(tree)
    etree.indent(tree, space="  ")
    tree.write(str(out), xml_declaration=True, encoding="UTF-8")
    return out


def _declare_units(root: etree._Element, definitions: Mapping[str, object]) -> None:
    """An ``ssc:Unit`` for each of the FMUs' unit definitions (fmpy's) that the SSD does not declare yet, with its
    SI exponents, in name order."""
    units = root.find("ssd:Units", NS)
    if units is None:  # after the System (and Enumerations), before the DefaultExperiment
        units = etree.Element(f"{{{NS['ssd']}}}Units")
        root.find("ssd:DefaultExperiment", NS).addprevious(units)
    declared = {unit.get("name") for unit in units}
    for name in sorted(set(definitions) - declared):
        unit = etree.SubElement(units, f"{{{NS['ssc']}}}Unit", name=name)
        etree.SubElement(unit, f"{{{NS['ssc']}}}BaseUnit", si_exponents(definitions[name]))


def si_exponents(definition: object) -> dict[str, str]:
    """The non-zero SI exponents of an FMU's unit definition (fmpy's), as ``BaseUnit`` attributes."""
    base = definition.baseUnit
    exponents = {si: getattr(base, si, 0) if base is not None else 0
                 for si in ("kg", "m", "s", "A", "K", "mol", "cd", "rad")}
    return {si: str(e) for si, e in exponents.items() if e}


_SSV_TYPES = {bool: "Boolean", int: "Integer", float: "Real"}
#: The namespaces of an SSV written alone.
_SSV_NSMAP = {key: NS[key] for key in ("ssv", "ssc", "qc")}


def _write_binding(component: etree._Element, name: str, experiment: ParameterSet) -> None:
    """An inline ParameterBinding of the experiment's values for component ``name`` (an empty set where it has
    none, so that ecos's ``--parameterSet`` finds the name on every component)."""
    bindings = etree.Element(f"{{{NS['ssd']}}}ParameterBindings")
    annotations = component.find("ssd:Annotations", NS)  # the schema puts the bindings before it
    if annotations is not None:
        annotations.addprevious(bindings)
    else:
        component.append(bindings)
    values = etree.SubElement(etree.SubElement(bindings, f"{{{NS['ssd']}}}ParameterBinding"),
                              f"{{{NS['ssd']}}}ParameterValues")
    values.append(_ssv_element(experiment, f"{name}."))


def _ssv_element(experiment: ParameterSet, prefix: str = "") -> etree._Element:
    """An ``ssv:ParameterSet`` of the experiment's values whose names start with ``prefix`` (without it), and
    its stop time as quadcosim's annotation."""
    element = etree.Element(f"{{{NS['ssv']}}}ParameterSet", version="1.0", name=experiment.name, nsmap=_SSV_NSMAP)
    if experiment.description:
        element.set("description", experiment.description)
    parameters = etree.SubElement(element, f"{{{NS['ssv']}}}Parameters")
    for key, value in experiment.values.items():
        if not key.startswith(prefix):
            continue
        p = etree.SubElement(parameters, f"{{{NS['ssv']}}}Parameter", name=key[len(prefix):])
        text = ("true" if value else "false") if isinstance(value, bool) else repr(value)
        etree.SubElement(p, f"{{{NS['ssv']}}}{_SSV_TYPES[type(value)]}", value=text)
    if experiment.stop_time is not None:
        annotation = etree.SubElement(etree.SubElement(element, f"{{{NS['ssv']}}}Annotations"),
                                      f"{{{NS['ssc']}}}Annotation", type="org.quadcosim.experiment")
        etree.SubElement(annotation, f"{{{NS['qc']}}}Experiment", stopTime=repr(experiment.stop_time))
    return element


def write_ssv(experiment: ParameterSet, out: Path) -> Path:
    """Write the experiment as an SSV file, whole or not at all."""
    tree = etree.ElementTree(_ssv_element(experiment))
    etree.indent(tree, space="  ")
    with replacing(out) as temporary:
        tree.write(str(temporary), xml_declaration=True, encoding="UTF-8")
    return out


def write_archive(ssds: Mapping[str, Path], resources: Mapping[str, Path], out: Path) -> Path:
    """Write an ``.ssp``: the SSDs at the root (``SystemStructure.ssd`` first), and ``resources`` (FMUs and
    SSVs, by their names under ``resources/``); whole or not at all."""
    with replacing(out) as temporary, zipfile.ZipFile(temporary, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, ssd in ssds.items():
            zf.write(ssd, name)
        for name, resource in resources.items():
            zf.write(resource, f"resources/{name}")
    return out
