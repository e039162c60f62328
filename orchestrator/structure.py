"""Reading SSP 1.0 files: the system structure (SSD), parameter sets (SSV) and archives (.ssp).

Each file is validated against the SSP 1.0 schemas that fmpy ships before it
is read.  Problems are reported as `StructureError`, whose message names the
file and the offending element.
"""

from __future__ import annotations

import os
import zipfile
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath

import fmpy
from lxml import etree
from quadcosim.fmus.atomic import replacing
from quadcosim.orchestrator.errors import UserError

SCHEMA_DIR = Path(fmpy.__file__).parent / "ssp" / "schema"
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
class SystemStructure:
    """What the master needs of an SSD."""

    name: str
    components: dict[str, ComponentSpec]
    connections: list[Connection]
    start_time: float = 0.0
    stop_time: float | None = None
    step_size: float = DEFAULT_STEP


@dataclass
class ParameterSet:
    """An SSV: values by ``component.parameter`` name, and the experiment's stop time."""

    name: str
    description: str
    values: dict[str, float | int | bool | str] = field(default_factory=dict)
    stop_time: float | None = None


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


def _float(element: etree._Element | None, attribute: str) -> float | None:
    if element is None or element.get(attribute) is None:
        return None
    return float(element.get(attribute))


def read_ssd(path: Path | str) -> SystemStructure:
    """Read and check an SSD; component sources are resolved against its folder."""
    path = Path(path)
    root = _parse(path, "SystemStructureDescription.xsd", "SSD")
    system = root.find("ssd:System", NS)
    if system.find("ssd:Elements/ssd:System", NS) is not None:
        raise StructureError(f"SSD {path}: nested systems are not supported")
    components = {}
    for element in system.findall("ssd:Elements/ssd:Component", NS):
        name = element.get("name")
        if name in components:
            raise StructureError(f"SSD {path}: two components are named {name!r}")
        connectors = {}
        for c in element.findall("ssd:Connectors/ssd:Connector", NS):
            real = c.find("ssc:Real", NS)
            connectors[c.get("name")] = Connector(c.get("name"), c.get("kind"),
                                                  real.get("unit") if real is not None else None)
        components[name] = ComponentSpec(name, path.parent / element.get("source"), connectors)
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
    step = (_float(system.find("ssd:Annotations/ssc:Annotation/oms:Annotations/oms:SimulationInformation/"
                               "oms:FixedStepMaster", NS), "stepSize")
            or _float(root.find("ssd:DefaultExperiment/ssd:Annotations/ssc:Annotation/osp:Algorithm/"
                                "osp:FixedStepAlgorithm", NS), "baseStepSize")
            or DEFAULT_STEP)
    return SystemStructure(root.get("name"), components, connections,
                           start_time=_float(experiment, "startTime") or 0.0,
                           stop_time=_float(experiment, "stopTime"), step_size=step)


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
    root = _parse(path, "SystemStructureParameterValues.xsd", "SSV")
    values: dict[str, float | int | bool | str] = {}
    for p in root.findall("ssv:Parameters/ssv:Parameter", NS):
        value = p[0]
        kind = etree.QName(value).localname
        text = value.get("value")
        if kind == "Real":
            values[p.get("name")] = float(text)
        elif kind == "Integer":
            values[p.get("name")] = int(text)
        elif kind == "Boolean":
            values[p.get("name")] = text in ("true", "1")
        else:
            raise StructureError(f"SSV {path}: parameter {p.get('name')} is of unsupported type {kind}")
    experiment = root.find("ssv:Annotations/ssc:Annotation/qc:Experiment", NS)
    return ParameterSet(root.get("name"), root.get("description") or "", values,
                        stop_time=_float(experiment, "stopTime"))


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


def write_ssd(ssd: Path, out: Path, sources: dict[str, tuple[str, str]]) -> Path:
    """Write a copy of an SSD with other component sources: ``sources`` maps a component's name to its
    new ``(source, description)``."""
    tree = etree.parse(str(ssd))
    root = tree.getroot()
    for name, (source, description) in sources.items():
        component = root.find(f"ssd:System/ssd:Elements/ssd:Component[@name='{name}']", NS)
        component.set("source", source)
        component.set("description", description)
    tree.write(str(out), xml_declaration=True, encoding="UTF-8")
    return out


def write_archive(ssd: Path, fmus: dict[str, Path], parameter_sets: list[Path], out: Path) -> Path:
    """Write an ``.ssp``: the SSD at the root, the FMUs and SSVs under ``resources/``; whole or not at all."""
    with replacing(out) as temporary, zipfile.ZipFile(temporary, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.write(ssd, "SystemStructure.ssd")
        for name, fmu in fmus.items():
            zf.write(fmu, f"resources/{name}.fmu")
        for ssv in parameter_sets:
            zf.write(ssv, f"resources/{os.path.basename(ssv)}")
    return out
