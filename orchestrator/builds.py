"""The builds: the FMUs of both builds and the archives of every vehicle, and the cache that builds them once.

`build_system` and `build_native_system` build into a folder; `ensure_built`
keeps a build in the user's cache (`loading.cache_folder`) and rebuilds it only
when its sources change.
"""

from __future__ import annotations

import fcntl
import hashlib
import os
import shutil
import sys
import tempfile
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path

from fmpy import read_model_description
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


def _digest(paths: Iterable[Path], *also: object) -> str:
    """What a build is made from: the contents of ``paths``, and ``also``."""
    digest = hashlib.sha1()
    for path in sorted(paths):
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    for value in also:
        digest.update(repr(value).encode() + b"\0")
    return digest.hexdigest()


def _sources(native: bool) -> list[Path]:
    """The files a build is made from: the FMUs' sources, and the system structure and its parameter sets."""
    own = [*(FMU_SOURCES / "native").glob("*.[chp]*"), *(FMU_SOURCES / "include").glob("*.h")] if native \
        else [shim.BINARY]
    return [*FMU_SOURCES.glob("*.py"), *own, *ssp.DIR.glob("*.ss[dv]")]


def _products(out: Path, native: bool, fmi_version: int = 2) -> list[Path]:
    """What a build writes into ``out``: the FMUs, the archive of each vehicle and their experiments' archives."""
    archives = [out / archive_name(vehicle, native, fmi_version) for vehicle in PLANTS]
    fmus = [fmu_folder(out, fmi_version) / f"{name}.fmu" for name in FMUS]
    return [*fmus, *archives, *(p for a in archives for i in (("cs", "me") if native else ("cs",))
                                for p in experiment_archives(a, i).values())]


def _is_built(stamp_file: Path, wanted: str, products: list[Path]) -> bool:
    """Whether a build from ``wanted`` is whole where ``stamp_file`` is."""
    return stamp_file.is_file() and stamp_file.read_text() == wanted and all(p.is_file() for p in products)


def _stamp(native: bool, fmi_version: int = 2) -> str:
    """The name of the file that records what a build was made from (`_build_once`)."""
    return f"built-with-{'native' if native else 'pythonfmu'}{'-fmi3' if fmi_version == 3 else ''}.txt"


def _build_once(out: Path, stamp: str, wanted: str, products: list[Path], build: Callable[[], bool]) -> bool:
    """Run ``build`` into ``out`` unless it was built there from ``wanted``: its stamp file ``stamp`` says so
    and its ``products`` are there.  Whether it built.

    One process builds a folder at a time (`locked`), so runs started together share one build.  ``build``
    returns whether its build is whole (False: a platform's compiler failed), and only a whole one is stamped.
    """
    stamp_file = out / stamp
    with locked(out):
        if _is_built(stamp_file, wanted, products):
            os.utime(stamp_file)  # used: `_prune` keeps it
            return False
        stamp_file.unlink(missing_ok=True)
        if build():
            with replacing(stamp_file) as temporary:
                temporary.write_text(wanted)
        return True


def _pythonfmu_wanted(shared: bool) -> str:
    """The pythonfmu build's digest: its sources, and the Python and pythonfmu it runs in, and unless ``shared``
    this environment, which an FMU starts in a host without Python (`shim.python_runtime`)."""
    import pythonfmu

    return _digest(_sources(native=False), sys.version, pythonfmu.__version__,
                   "" if shared else shim.python_runtime())


def _native_wanted(overrides: Mapping[str, Mapping[str, object]], fmi_version: int, host_only: bool) -> str:
    """The native build's digest: its sources and start values, and the platforms and compilers it builds for."""
    from ..fmus.native import build as native

    built, _ = native.platforms(fmi_version=fmi_version, host_only=host_only)
    return _digest(_sources(native=True), fmi_version, sorted((fmu, sorted(values.items(), key=str))
                                                              for fmu, values in overrides.items() if values),
                   [(t.name, t.how, t.flags) for p in built for t in p.targets])


def _start_values(overrides: Mapping[str, object] | None) -> dict[str, dict[str, object]]:
    """``{"component.parameter": value}`` as start values by native FMU: the plant's in each vehicle."""
    from ..fmus.declarations import parameter_kinds

    by_component = names.resolve(overrides or {}, parameter_kinds(COMPONENTS))
    return {**by_component, **{fmu: by_component.get("plant", {}) for fmu in PLANTS.values()}}


def up_to_date(out: Path | str, native: bool = False, overrides: Mapping[str, object] | None = None,
               fmi_version: int = 2, host_only: bool = False, shared: bool = False) -> bool:
    """Whether ``out`` holds a whole build of these sources, as `build_native_system` (with ``native``) or
    `build_system` would make it with these arguments: they reuse such a build."""
    out = Path(out)
    wanted = _native_wanted(_start_values(overrides), fmi_version, host_only) if native \
        else _pythonfmu_wanted(shared)
    return _is_built(out / _stamp(native, fmi_version), wanted, _products(out, native, fmi_version))


def build_system(out: Path | str = DEFAULT_BUILD, progress: bool | None = False,
                 shared: bool = False) -> dict[str, Path]:
    """Build the FMUs of `FMUS` into ``out`` and an archive per vehicle; return the archives by vehicle.

    A build from the same sources in the same environment is reused: `_build_once`.  With ``shared``, the
    build is for Python processes alone, and reused by any environment of the same Python and pythonfmu
    (the cache's, `ensure_built`); by default a host without Python starts this environment's Python.
    """
    out = Path(out)

    def build() -> bool:
        _write_archives(out, build_fmus(out, names=_building(progress)), native=False)
        return True

    _build_once(out, _stamp(native=False), _pythonfmu_wanted(shared), _products(out, native=False), build)
    return {plant: out / archive_name(plant) for plant in PLANTS}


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
    A build of the same sources, values and platforms is reused (`_build_once`).
    """
    from ..fmus.interface import ParameterError
    from ..fmus.native import build as native  # with the FMUs' declarations, which only native builds need

    out = Path(out)
    by_fmu = _start_values(overrides)
    if shutil.which(native.COMPILER) is None:  # after the values are checked: those errors come first
        raise ConfigurationError(f"native FMUs are compiled with a C compiler, and {native.COMPILER!r} is not on "
                                 "PATH: install one (Debian or Ubuntu: apt install gcc; Fedora: dnf install gcc)")

    def build() -> bool:
        failed_before = len(native.FAILED_PLATFORMS)
        try:
            fmus = native.build_native_fmus(fmu_folder(out, fmi_version), by_fmu, names=_building(progress),
                                            fmi_version=fmi_version, host_only=host_only)
        except (ParameterError, native.CompileError) as error:
            raise ConfigurationError(str(error)) from None
        _write_archives(out, fmus, native=True, fmi_version=fmi_version)
        return len(native.FAILED_PLATFORMS) == failed_before

    _build_once(out, _stamp(True, fmi_version), _native_wanted(by_fmu, fmi_version, host_only),
                _products(out, native=True, fmi_version=fmi_version), build)
    return {plant: out / archive_name(plant, True, fmi_version) for plant in PLANTS}


#: How many builds the cache keeps: the most recently used (a build per version of the sources and environment).
KEPT_BUILDS = 6


def cached_build(native: bool = False, fmi_version: int = 2) -> Path:
    """The folder of the cache (`cache_folder`) that holds `ensure_built`'s build for these sources: one folder
    per digest, so that the builds of several environments and versions stay side by side: the host's native
    binaries, or the pythonfmu FMUs ``shared``."""
    name = "native" + ("-fmi3" if fmi_version == 3 else "") if native else "fmus"
    wanted = _native_wanted({}, fmi_version, host_only=True) if native else _pythonfmu_wanted(shared=True)
    return cache_folder() / "builds" / f"{name}-{wanted[:16]}"


def _prune(root: Path) -> None:
    """Remove the builds in ``root`` beyond the `KEPT_BUILDS` most recently used, but none that a process is
    building (its lock is held)."""
    stamps = sorted(root.glob("*/built-with-*.txt"), key=lambda stamp: stamp.stat().st_mtime, reverse=True)
    for folder in dict.fromkeys(stamp.parent for stamp in stamps[KEPT_BUILDS:]):
        with open(folder / ".lock", "w") as lock:
            try:
                fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                continue
            shutil.rmtree(folder, ignore_errors=True)


def ensure_built(out: Path | str | None = None, plant: str = "linear", native: bool = False,
                 progress: bool | None = None, fmi_version: int = 2) -> Path:
    """The archive of vehicle ``plant`` (with ``native``, of the native FMUs, in FMI ``fmi_version``) in ``out``,
    by default in `cached_build`, built if it is not there or was built from other sources.  The native FMUs carry
    the host's binary alone: what a run needs (``quadcosim build --native`` builds every platform's).  The
    pythonfmu FMUs are `build_system`'s ``shared`` build.

    A build says so in a line on stderr, and shows its progress on a terminal, unless ``progress`` is False.
    """
    kind = "native" if native else "pythonfmu"
    out = Path(out) if out is not None else cached_build(native, fmi_version)
    if progress is not False and not up_to_date(out, native, fmi_version=fmi_version, host_only=native,
                                                shared=not native):
        print(f"quadcosim: building the {kind} FMUs and their archives into {out}, once for these sources",
              file=sys.stderr, flush=True)  # the first run waits for the build: say why
    if native:
        build_native_system(out, progress=progress, fmi_version=fmi_version, host_only=True)
    else:
        build_system(out, progress=progress, shared=True)
    if out.parent == cache_folder() / "builds":
        _prune(out.parent)
    return out / archive_name(plant, native, fmi_version)
