"""The builds: the FMUs of both builds and the archives of every vehicle, and the cache that builds them once.

`build_system` and `build_native_system` build into a folder; `ensure_built`
keeps a build in the user's cache (`loading.cache_folder`) and rebuilds it only
when its sources change.
"""

from __future__ import annotations

import hashlib
import shutil
import sys
import tempfile
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path

from fmpy import platform_tuple, read_model_description
from lxml import etree

from .. import ssp
from ..atomic import locked, replacing
from ..fmus import COMPONENTS, FMUS, PLANTS, shim
from ..fmus.build import HERE as FMU_SOURCES
from ..fmus.build import build_fmus
from . import catalogue
from .choices import DEFAULT_BUILD, DEFAULT_NATIVE_BUILD
from .engine import names
from .engine.errors import ConfigurationError
from .engine.loading import BUILT_HERE, cache_folder
from .engine.options import DEFAULT_RTOL
from .engine.progress import on_a_terminal
from .engine.structure import NS, write_archive, write_ssd, write_ssv

#: The SSD of Fig. 2 and the experiments' parameter sets.
SSD = ssp.DIR / "SystemStructure.ssd"


def archive_name(plant: str = "linear", native: bool = False, fmi_version: int = 2) -> str:
    """The archive of one vehicle of `PLANTS`: ``quadcopter[-nonlinear][-native[-fmi3]].ssp``."""
    return ("quadcopter" + ("" if plant == "linear" else f"-{plant}") + ("-native" if native else "")
            + ("-fmi3" if fmi_version == 3 else "") + ".ssp")


def fmu_folder(out: Path, fmi_version: int = 2) -> Path:
    """Where a build into ``out`` writes its FMUs: ``out``, or ``out/fmi3`` for FMI 3.0's, beside FMI 2.0's."""
    return out / "fmi3" if fmi_version == 3 else out


def variant_name(experiment: str) -> str:
    """The name of an experiment's SSD in an archive (``fig3_regulation``): distinct from the root SSD's
    ``quadcopter``, as OMSimulator keys the SSDs of an archive by name, and a name it takes (letters, digits
    and ``_``)."""
    return experiment.replace("-", "_")


def experiment_archives(archive: Path, interface: str = "cs") -> dict[str, Path]:
    """The archives of one experiment each beside ``archive``: ``quadcopter-native/fig3-regulation.ssp``; with
    ``interface="me"`` their Model Exchange variants, ``quadcopter-native-me/fig3-regulation.ssp`` (native
    archives only)."""
    folder = archive.parent / (archive.stem + ("-me" if interface == "me" else ""))
    return {name: folder / f"{name}.ssp" for name in catalogue.names()}


def _continuous_time_ssd(ssd: Path, out: Path) -> Path:
    """A copy of ``ssd`` that tells OMSimulator to run its system as one of Model Exchange FMUs integrated by
    CVODE (a strongly coupled system): its ``oms:FixedStepMaster`` becomes an ``oms:VariableStepSolver`` of
    quadcosim's tolerance, its step the maximum step."""
    tree = etree.parse(str(ssd))
    master = tree.find("ssd:System/ssd:Annotations/ssc:Annotation/oms:Annotations/oms:SimulationInformation/"
                       "oms:FixedStepMaster", NS)
    solver = etree.Element(f"{{{NS['oms']}}}VariableStepSolver", description="cvode",
                           relativeTolerance=repr(DEFAULT_RTOL), minimumStepSize="1e-12",
                           maximumStepSize=master.get("stepSize"), initialStepSize="1e-06")
    master.getparent().replace(master, solver)
    tree.write(str(out), xml_declaration=True, encoding="UTF-8")
    return out


def _write_archives(out: Path, fmus: Mapping[str, Path], native: bool, fmi_version: int = 2) -> dict[str, Path]:
    """One archive per vehicle of `PLANTS` in ``out``, the vehicle's FMU as the instance ``plant``, and
    beside it the archives of one experiment each (`experiment_archives`) and, of the native FMUs, their
    Model Exchange variants.

    An archive's ``SystemStructure.ssd`` binds one experiment, `ssp.DEFAULT_EXPERIMENT`, so that
    every tool reads it alike; ``EXPERIMENT.ssd`` binds that experiment instead (named
    `variant_name`) and ``resources/EXPERIMENT.ssv`` holds it as a parameter set.  An experiment's
    own archive binds it in its ``SystemStructure.ssd``: for the tools that read that SSD alone
    (OMSimulator's command line, ecos).
    """
    from ..fmus.declarations import INTERFACES  # numpy and scipy, which only builds need

    archives = {}
    parameter_sets = catalogue.parameter_sets()
    descriptions = {name: read_model_description(str(path)) for name, path in fmus.items()}
    with tempfile.TemporaryDirectory(prefix="quadcosim_ssd_") as staging:
        folder = Path(staging)
        ssvs = {f"{name}.ssv": write_ssv(pset, folder / f"{name}.ssv") for name, pset in parameter_sets.items()}
        for plant, fmu in PLANTS.items():
            sources = {"plant": (f"resources/{fmu}.fmu", INTERFACES[fmu].description)}
            by_component = {name: descriptions[fmu if name == "plant" else name] for name in COMPONENTS}
            members = {**{f"{name}.fmu": fmus[name] for name in COMPONENTS if name != "plant"},
                       f"{fmu}.fmu": fmus[fmu]}
            ssds = {file: write_ssd(SSD, folder / file, sources, by_component, parameter_sets[experiment], ssd_name)
                    for file, experiment, ssd_name in [
                        ("SystemStructure.ssd", ssp.DEFAULT_EXPERIMENT, None),
                        *((f"{name}.ssd", name, variant_name(name)) for name in parameter_sets)]}
            archives[plant] = write_archive(ssds, {**members, **ssvs}, out / archive_name(plant, native, fmi_version))
            for name, path in experiment_archives(archives[plant]).items():
                path.parent.mkdir(exist_ok=True)
                write_archive({"SystemStructure.ssd": ssds[f"{name}.ssd"]},
                              {**members, f"{name}.ssv": ssvs[f"{name}.ssv"]}, path)
            for name, path in experiment_archives(archives[plant], "me").items() if native else ():
                path.parent.mkdir(exist_ok=True)
                ssd = _continuous_time_ssd(ssds[f"{name}.ssd"], folder / f"{name}-me.ssd")
                write_archive({"SystemStructure.ssd": ssd}, {**members, f"{name}.ssv": ssvs[f"{name}.ssv"]}, path)
    with replacing(out / BUILT_HERE) as temporary:  # archives built here run without `TrustWarning`
        temporary.write_text("archives built by quadcosim on this machine\n")
    return archives


def _building(progress: bool | None) -> Iterable[str]:
    """The FMUs to build, as a progress bar where `progress` (by default: on a terminal) asks for one."""
    if not (on_a_terminal() if progress is None else progress):
        return FMUS
    from tqdm import tqdm

    return tqdm(FMUS, desc="building FMUs", unit="FMU", leave=False, file=sys.stderr)


def build_system(out: Path | str = DEFAULT_BUILD, progress: bool | None = False) -> dict[str, Path]:
    """Build the FMUs of `FMUS` into ``out`` and an archive per vehicle; return the archives by vehicle."""
    out = Path(out)
    return _write_archives(out, build_fmus(out, names=_building(progress)), native=False)


def build_native_system(out: Path | str = DEFAULT_NATIVE_BUILD, overrides: Mapping[str, object] | None = None,
                        progress: bool | None = False, fmi_version: int = 2,
                        host_only: bool = False) -> dict[str, Path]:
    """Build the native FMUs and an archive per vehicle; return the archives by vehicle.

    ``overrides`` (``{"component.parameter": value}``, strings allowed) become
    the FMUs' start values, in whichever vehicle is the plant; every parameter
    stays settable, as in the pythonfmu FMUs.  With ``fmi_version=3`` the FMUs
    are FMI 3.0's, in `fmu_folder`, and the archives are named so
    (`archive_name`), beside FMI 2.0's.  The FMUs carry a binary for every
    platform this machine builds for, or with ``host_only`` for the host's.
    """
    from ..fmus.declarations import parameter_kinds
    from ..fmus.interface import ParameterError
    from ..fmus.native import build as native  # with the FMUs' declarations, which only native builds need

    out = Path(out)
    by_component = names.resolve(overrides or {}, parameter_kinds(COMPONENTS))
    if shutil.which(native.COMPILER) is None:  # after the values are checked: those errors come first
        raise ConfigurationError(f"native FMUs are compiled with a C compiler, and {native.COMPILER!r} is not on "
                                 "PATH: install one (Debian or Ubuntu: apt install gcc; Fedora: dnf install gcc)")
    by_fmu = {**by_component, **{fmu: by_component.get("plant", {}) for fmu in PLANTS.values()}}
    try:
        fmus = native.build_native_fmus(fmu_folder(out, fmi_version), by_fmu, names=_building(progress),
                                        fmi_version=fmi_version, host_only=host_only)
    except (ParameterError, native.CompileError) as error:
        raise ConfigurationError(str(error)) from None
    return _write_archives(out, fmus, native=True, fmi_version=fmi_version)


def _digest(paths: list[Path], *also: str) -> str:
    """What a build is made from: the contents of ``paths``, and ``also``."""
    digest = hashlib.sha1()
    for path in sorted(paths):
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    for text in also:
        digest.update(text.encode() + b"\0")
    return digest.hexdigest()


def _build_once(out: Path, wanted: str, products: list[Path], build: Callable[[], object]) -> None:
    """Run ``build`` into ``out`` unless it was built there from ``wanted`` (its stamp says so).

    One process builds at a time (`locked`), so runs started together share one build.
    """
    stamp = out / "built-with.txt"
    with locked(out):
        if stamp.is_file() and stamp.read_text() == wanted and all(p.is_file() for p in products):
            return
        stamp.unlink(missing_ok=True)
        build()
        with replacing(stamp) as temporary:
            temporary.write_text(wanted)


def ensure_built(out: Path | str | None = None, plant: str = "linear", native: bool = False,
                 progress: bool | None = None, fmi_version: int = 2) -> Path:
    """The archive of vehicle ``plant`` (with ``native``, of the native FMUs, in FMI ``fmi_version``) in ``out``,
    by default in `cache_folder`, built if it is not there or was built from other sources.  The native FMUs carry
    the host's binary alone: what a run needs (``quadcosim build --native`` builds every platform's).

    A build says so in a line on stderr, and shows its progress on a terminal, unless ``progress`` is False.
    """
    kind = "native" if native else "pythonfmu"
    folder = "native" + ("-fmi3" if fmi_version == 3 else "") if native else "fmus"
    out = Path(out) if out is not None else cache_folder() / folder
    if native:
        sources = [*FMU_SOURCES.glob("*.py"), *(FMU_SOURCES / "native").glob("*.[chp]*"),
                   *(FMU_SOURCES / "include").glob("*.h"), *ssp.DIR.glob("*.ss[dv]")]
        wanted = _digest(sources, platform_tuple)

        def build_into(out: Path, progress: bool | None) -> object:
            return build_native_system(out, progress=progress, fmi_version=fmi_version, host_only=True)
    else:
        sources = [*FMU_SOURCES.glob("*.py"), shim.BINARY, *ssp.DIR.glob("*.ss[dv]")]
        wanted, build_into = _digest(sources, sys.version, shim.python_runtime()), build_system

    def build() -> None:
        if progress is not False:  # the first run waits for the build: say why
            print(f"quadcosim: building the {kind} FMUs and their archives into {out}, once for these sources",
                  file=sys.stderr, flush=True)
        build_into(out, progress=progress)

    archives = [out / archive_name(vehicle, native, fmi_version) for vehicle in PLANTS]
    interfaces = ("cs", "me") if native else ("cs",)
    _build_once(out, wanted, [*archives, *(p for a in archives for i in interfaces
                                           for p in experiment_archives(a, i).values())], build)
    return out / archive_name(plant, native, fmi_version)
