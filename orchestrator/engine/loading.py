"""Opening a system (an ``.ssp`` archive or an SSD, and the parameter set to apply) and its FMUs."""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
import warnings
import zipfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import fmpy
from fmpy import read_model_description
from fmpy.model_description import ModelDescription

from ...atomic import scratch_folder
from .component import Component, LogSink
from .errors import ConfigurationError, InterfaceError, suggest
from .fmi2 import FMI2Component
from .fmi3 import FMI3Component
from .structure import (
    ComponentSpec,
    ParameterSet,
    StructureError,
    SystemStructure,
    check_zip,
    extract_archive,
    place_in_archive,
    read_ssd,
    read_ssv,
)

#: The file a build leaves beside the archives it writes (and their experiments' folders).
BUILT_HERE = "built-by-quadcosim.txt"


class TrustWarning(UserWarning):
    """An archive from elsewhere holds pythonfmu FMUs: running it runs the Python code inside them."""


def _warn_of_python(archive: Path, structure: SystemStructure) -> None:
    """A `TrustWarning` if ``archive``, built elsewhere than on this machine by quadcosim, holds FMUs that run
    Python (pythonfmu's, which carry resources/slavemodule.txt)."""
    if any((folder / BUILT_HERE).is_file() for folder in (archive.parent, archive.parent.parent)):
        return
    python = []
    for name, spec in structure.components.items():
        try:
            with zipfile.ZipFile(spec.source) as zf:
                if "resources/slavemodule.txt" in zf.namelist():
                    python.append(name)
        except (OSError, zipfile.BadZipFile):
            continue  # refused, with its reason, when it is opened
    if python:
        warnings.warn(f"{archive} was not built by quadcosim here, and its FMUs {', '.join(python)} are pythonfmu "
                      "FMUs: running them runs the Python code they carry; run archives you trust",
                      TrustWarning, stacklevel=4)


def check_fmu(name: str, spec: ComponentSpec) -> None:
    """Refuse a component's FMU that is missing, not a zip, or would unpack beyond the limits (`check_zip`):
    every entry point that reads an FMU checks it so first."""
    if not spec.source.is_file():
        raise StructureError(f"component {name}: FMU {spec.shown} is missing")
    check_zip(spec.source, f"component {name}: FMU")


#: The class of each FMI version's instances.
COMPONENT_CLASSES = {2: FMI2Component, 3: FMI3Component}


def open_component(fmu: Path | str, name: str, log: LogSink | None = None, logging: bool = True,
                   interface: str = "cs", shown: str | None = None) -> Component:
    """Instantiate the FMU ``fmu`` as ``name``, for ``interface`` (``"cs"``, or ``"me"`` for Model Exchange), with
    the class of its FMI version; a clear error, naming the FMU as ``shown`` (by default its path), for an FMU
    that offers no such interface."""
    unzip_dir = fmpy.extract(str(fmu), str(scratch_folder("quadcosim-fmu")))
    try:
        description = read_model_description(unzip_dir)
        version = int(description.fmiVersion.split(".")[0])
        kind = description.modelExchange if interface == "me" else description.coSimulation
        if kind is None or version not in COMPONENT_CLASSES or interface not in COMPONENT_CLASSES[version].INTERFACES:
            what = "a Model Exchange" if interface == "me" else "a co-simulation"
            raise InterfaceError(f"component {name}: FMU {shown or fmu} is not {what} FMU", interface)
        return COMPONENT_CLASSES[version](unzip_dir, description, name, log, logging, interface)
    except BaseException:
        shutil.rmtree(unzip_dir, ignore_errors=True)
        raise


def model_description_of(name: str, spec: ComponentSpec) -> ModelDescription:
    """A component's model description, from an FMU that `check_fmu` passes; a clear error if it has none."""
    check_fmu(name, spec)
    try:
        return read_model_description(str(spec.source))
    except Exception as error:  # fmpy's: no modelDescription.xml, malformed XML, ...
        raise StructureError(f"component {name}: FMU {spec.shown} has no readable model description: "
                             f"{error}") from None


def cache_folder() -> Path:
    """Where quadcosim keeps the builds that runs need and the archives it has unpacked:
    ``$XDG_CACHE_HOME/quadcosim`` (~/.cache)."""
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "quadcosim"


#: How many unpacked archives the cache keeps: the most recently loaded.
KEPT_UNPACKED = 8
#: The file that marks an unpacked archive as whole and checked.
_UNPACKED_MARK = "unpacked-by-quadcosim"


def unpacked(archive: Path) -> Path:
    """The SSD of ``archive`` in its unpacked copy in the cache, unpacked and checked once per content.

    The copy is named after the SHA-1 of the archive's bytes, so an archive that changes is unpacked
    anew. It is unpacked under a temporary name and renamed when whole (a copy cut short is never
    used, and of two processes unpacking one archive, the first to finish is kept). Loading a copy
    marks it as used; beyond the `KEPT_UNPACKED` most recently used, copies are removed.
    """
    digest = hashlib.sha1()
    try:
        with open(archive, "rb") as file:
            while chunk := file.read(1 << 20):
                digest.update(chunk)
    except OSError as error:
        raise StructureError(f"cannot read SSP archive {archive}: {error}") from None
    root = cache_folder() / "unpacked"
    folder = root / digest.hexdigest()
    if not (folder / _UNPACKED_MARK).is_file():
        root.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=".unpacking-", dir=root))
        try:
            extract_archive(archive, staging)
            (staging / _UNPACKED_MARK).write_text(f"{archive}\n")
            if not (folder / _UNPACKED_MARK).is_file():  # else another process finished first
                shutil.rmtree(folder, ignore_errors=True)  # what is left of a copy being removed
                try:
                    os.rename(staging, folder)
                except OSError:
                    if not (folder / _UNPACKED_MARK).is_file():  # not another process's whole copy
                        raise
        finally:
            shutil.rmtree(staging, ignore_errors=True)
    (folder / _UNPACKED_MARK).touch()
    copies = sorted(root.glob("*/" + _UNPACKED_MARK), key=lambda mark: mark.stat().st_mtime, reverse=True)
    for mark in copies[KEPT_UNPACKED:]:
        shutil.rmtree(mark.parent, ignore_errors=True)
    return folder / "SystemStructure.ssd"


@dataclass
class Loaded:
    structure: SystemStructure
    parameter_set: ParameterSet | None
    folder: Path

    def experiments(self) -> dict[str, ParameterSet | Path]:
        """The experiments by name: the parameter sets the SSD binds, and the SSVs beside the SSD and in the
        archive's resources."""
        ssvs = {p.stem: p for folder in (self.folder, self.folder / "resources") for p in sorted(folder.glob("*.ssv"))}
        return {**ssvs, **self.structure.parameter_sets}


@contextmanager
def load(system: Path | str, parameter_set: Path | str | None = None,
         fmu_dir: Path | str | None = None, allow_external_fmus: bool = False,
         running: bool = True) -> Iterator[Loaded]:
    """Read ``system`` (an archive from its copy in the cache, unpacked if it is not there: `unpacked`).

    ``parameter_set`` is an SSV path, or the name of a parameter set that the
    SSD binds or of an SSV beside the SSD or in the archive's resources
    (quadcosim's archives hold each experiment there).  It is the experiment
    run *instead of* what the SSD binds, as choosing one of an archive's SSDs
    would be; without it, the SSD's bindings are the experiment, read as SSP
    specifies (`SystemStructure.bindings`).  An archive's components must have
    their FMUs inside it, unless ``allow_external_fmus``.  ``running``: the system is to be run, so an
    archive from elsewhere that holds pythonfmu FMUs is a `TrustWarning` (`describe` only reads it).
    """
    system = Path(system)
    ssd = unpacked(system) if system.suffix == ".ssp" else system
    archive = system.suffix == ".ssp"
    structure = read_ssd(ssd, ssd.parent if archive and not allow_external_fmus else None)
    if archive:
        place_in_archive(structure, ssd.parent, system, allow_external_fmus)
        if running:
            _warn_of_python(system, structure)
    if fmu_dir is not None:
        for spec in structure.components.values():
            spec.source = Path(fmu_dir) / spec.source.name
    loaded = Loaded(structure, structure.bindings, ssd.parent)
    if parameter_set is not None:
        loaded.parameter_set = _find_parameter_set(loaded, parameter_set)
    yield loaded


def _find_parameter_set(loaded: Loaded, parameter_set: Path | str) -> ParameterSet:
    path = Path(parameter_set)
    if path.suffix == ".ssv":
        return read_ssv(path)
    known = loaded.experiments()
    if str(parameter_set) not in known:
        raise ConfigurationError(f"unknown experiment {str(parameter_set)!r}{suggest(str(parameter_set), known)}; "
                                 f"the experiments are {', '.join(known) or 'none'}")
    found = known[str(parameter_set)]
    return found if isinstance(found, ParameterSet) else read_ssv(found)
