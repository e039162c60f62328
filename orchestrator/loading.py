"""Opening a system: an ``.ssp`` archive or an SSD, and the parameter set to apply."""

from __future__ import annotations

import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from quadcosim.orchestrator.errors import ConfigurationError
from quadcosim.orchestrator.structure import (
    ParameterSet,
    SystemStructure,
    extract_archive,
    place_in_archive,
    read_ssd,
    read_ssv,
)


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
         fmu_dir: Path | str | None = None, allow_external_fmus: bool = False) -> Iterator[Loaded]:
    """Read ``system`` (unpacking an archive into a temporary folder for the duration).

    ``parameter_set`` is an SSV path, or the name of a parameter set that the
    SSD binds or of an SSV beside the SSD or in the archive's resources
    (quadcosim's archives hold each experiment there).  It is the experiment
    run *instead of* what the SSD binds, as choosing one of an archive's SSDs
    would be; without it, the SSD's bindings are the experiment, read as SSP
    specifies (`SystemStructure.bindings`).  An archive's components must have
    their FMUs inside it, unless ``allow_external_fmus``.
    """
    system = Path(system)
    with tempfile.TemporaryDirectory(prefix="quadcosim_ssp_") as unpacked:
        if system.suffix == ".ssp":
            ssd = extract_archive(system, unpacked)
        else:
            ssd = system
        structure = read_ssd(ssd)
        if system.suffix == ".ssp":
            place_in_archive(structure, Path(unpacked), system, allow_external_fmus)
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
        raise ConfigurationError(f"unknown experiment {str(parameter_set)!r}; the experiments are "
                                 f"{', '.join(known) or 'none'}")
    found = known[str(parameter_set)]
    return found if isinstance(found, ParameterSet) else read_ssv(found)
