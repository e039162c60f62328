"""Shared fixtures: the FMUs are built once per test session.

`open_fmu` runs a test over both builds of each component: the pythonfmu FMU
and the native FMU.  Beside quadcosim's FMUs there is one declared for the
tests alone, `DECLARED_FOR_TESTS` (``fmus_for_tests/first_order_lag.py``), which
the generic FMU tests run too.
"""

from __future__ import annotations

import ctypes
import functools
import importlib.util
import os
import shlex
import shutil
import subprocess
import sys
import zipfile
from collections.abc import Iterator, Mapping
from pathlib import Path

import fmpy
import pytest

from quadcosim.fmus import FMUS
from quadcosim.fmus.build import build_fmu
from quadcosim.fmus.native.build import build_native, build_native_fmu
from quadcosim.fmus.native.generate import NativeModel
from quadcosim.orchestrator.builds import archive_name, cached_build, ensure_built
from quadcosim.orchestrator.engine.component import Component
from quadcosim.orchestrator.engine.loading import cache_folder, open_component

BUILDS = ("pythonfmu", "native")
FOR_TESTS = Path(__file__).parent / "fmus_for_tests"
#: The FMUs declared for the tests alone: their native model, whose C has the pythonfmu source beside it.
DECLARED_FOR_TESTS = {"first_order_lag": NativeModel(FOR_TESTS / "first_order_lag.c", n_states=1)}
#: Every FMU that the generic FMU tests run: quadcosim's and those of `DECLARED_FOR_TESTS`.
UNDER_TEST = [*FMUS, *DECLARED_FOR_TESTS]
#: The plant's parameters that turn its measurement noise off, for runs compared with a noiseless truth.
QUIET = {"noise_variance_position": 0.0, "noise_variance_attitude": 0.0}
#: `QUIET` as names of the system, and as ``--set`` arguments.
QUIET_PLANT = {f"plant.{name}": value for name, value in QUIET.items()}
QUIET_SET = [arg for name in QUIET_PLANT for arg in ("--set", f"{name}=0")]


#: oneTBB, which ecos needs, as pip's ``tbb`` wheel (the test extra) installs it: in the environment's ``lib/``.
TBB = Path(sys.prefix) / "lib" / "libtbb.so.12"


def import_engine(name: str) -> object:
    """The third-party engine's module ``name`` (ecospy, libcosimpy), with pip's oneTBB loaded first, which
    ecospy's library needs, so that no system package is; or a skip that says why it cannot be loaded."""
    if TBB.is_file():
        ctypes.CDLL(str(TBB), mode=ctypes.RTLD_GLOBAL)  # a library that needs libtbb.so.12 then finds it loaded
    try:
        return importlib.import_module(name)
    except (ImportError, OSError) as error:  # not installed, or a library it needs is missing
        pytest.skip(f"{name} cannot be loaded: {error} (pip install '.[test]')", allow_module_level=True)


def python_source(component: str) -> Path:
    return DECLARED_FOR_TESTS[component].source.with_suffix(".py")


@functools.cache
def declared_interface(component: str) -> object:
    """The `Interface` of a component of `DECLARED_FOR_TESTS`, from its source's ``INTERFACE``."""
    spec = importlib.util.spec_from_file_location(f"for_tests_{component}", python_source(component))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.INTERFACE


@pytest.fixture(scope="session", autouse=True)
def _session_cache(tmp_path_factory: pytest.TempPathFactory) -> Iterator[None]:
    """The builds that runs make for themselves go to a cache of this session, not the user's."""
    saved = os.environ.get("XDG_CACHE_HOME")
    os.environ["XDG_CACHE_HOME"] = str(tmp_path_factory.mktemp("user-cache"))
    yield
    if saved is None:
        os.environ.pop("XDG_CACHE_HOME")
    else:
        os.environ["XDG_CACHE_HOME"] = saved


def shared_build(tmp_path_factory: pytest.TempPathFactory, name: str, native: bool = False,
                 fmi_version: int = 2) -> Path:
    """The folder `name` of this session's builds (`ensure_built`'s), built once for all the test workers: they
    share the folder, and `ensure_built` locks it while one of them builds."""
    if native and shutil.which("cc") is None:
        pytest.skip("no C compiler for the native build")
    base = tmp_path_factory.getbasetemp()
    out = (base.parent if "PYTEST_XDIST_WORKER" in os.environ else base) / name
    ensure_built(out, native=native, fmi_version=fmi_version, progress=False)
    return out


@pytest.fixture(scope="session")
def build_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The FMUs and an archive per vehicle."""
    return shared_build(tmp_path_factory, "build")


@pytest.fixture
def cache(build_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, request: pytest.FixtureRequest) -> Path:
    """A user cache for the test, already holding the session's builds (the native one where a C compiler is),
    so that a run finds them up to date."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    shutil.copytree(build_dir, cached_build())
    if shutil.which("cc") is not None:
        shutil.copytree(request.getfixturevalue("native_build_dir"), cached_build(native=True))
    return cache_folder()


@pytest.fixture(scope="session")
def ecos_cli(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The ecos command line that ships in the ecospy wheel (which installs it without its execute bit).

    ecos unpacks each SSP into ``$TMPDIR`` and leaves it there: the command is a script that points ``TMPDIR`` into
    the tests' folder, whatever environment a test gives it, and finds oneTBB where pip's ``tbb`` wheel put it.
    """
    spec = importlib.util.find_spec("ecospy")  # found, not imported: its library needs oneTBB loaded first
    if spec is None:
        pytest.skip("ecospy is not installed (pip install '.[test]')")
    folder = tmp_path_factory.mktemp("ecos")
    binary, command = folder / "ecos-binary", folder / "ecos"
    shutil.copy(Path(spec.origin).parent / "binaries" / "ecos", binary)
    (folder / "tmp").mkdir()
    unpacked, libraries = shlex.quote(str(folder / "tmp")), shlex.quote(str(TBB.parent))
    command.write_text(f'#!/bin/sh\nexport TMPDIR={unpacked}\n'
                       f'export LD_LIBRARY_PATH={libraries}${{LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}}\n'
                       f'exec {shlex.quote(str(binary))} "$@"\n')
    for path in (binary, command):
        path.chmod(0o755)
    return command


@pytest.fixture(scope="session")
def fmu_paths(build_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The pythonfmu FMU of every component of `UNDER_TEST`."""
    folder = tmp_path_factory.mktemp("declared-for-tests")
    return {**{name: build_dir / f"{name}.fmu" for name in FMUS},
            **{name: build_fmu(python_source(name), folder / f"{name}.fmu") for name in DECLARED_FOR_TESTS}}


@pytest.fixture(scope="session")
def archive(build_dir: Path) -> Path:
    return build_dir / archive_name()


@pytest.fixture(scope="session")
def native_build_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The native FMUs and an archive per vehicle."""
    return shared_build(tmp_path_factory, "native-system", native=True)


@pytest.fixture(scope="session")
def native_archive(native_build_dir: Path) -> Path:
    """The native system (quadcopter-native.ssp), one for every experiment."""
    return native_build_dir / archive_name(native=True)


class NativeBuilds:
    """Native FMUs built on demand, one per (component, start values other than the defaults, FMI version), with
    the host's binary alone unless ``every_platform`` (the tests of the other platforms' binaries): a cross build
    takes seconds an FMU."""

    def __init__(self, folder: Path) -> None:
        self.folder, self.built = folder, {}

    def __call__(self, component: str, parameters: Mapping[str, object] | None = None, fmi_version: int = 2,
                 every_platform: bool = False) -> Path:
        key = (component, tuple(sorted((parameters or {}).items())), fmi_version, every_platform)
        if key not in self.built:
            if shutil.which("cc") is None:
                pytest.skip("no C compiler for the native build")
            fmu = self.folder / f"{len(self.built)}" / f"{component}.fmu"
            if component in DECLARED_FOR_TESTS:
                self.built[key] = build_native(declared_interface(component), DECLARED_FOR_TESTS[component], fmu,
                                               parameters, fmi_version=fmi_version, host_only=not every_platform)
            else:
                self.built[key] = build_native_fmu(component, fmu, parameters, fmi_version=fmi_version,
                                                   host_only=not every_platform)
        return self.built[key]


@pytest.fixture(scope="session")
def native_builds(tmp_path_factory: pytest.TempPathFactory) -> NativeBuilds:
    return NativeBuilds(tmp_path_factory.mktemp("native"))


@pytest.fixture(scope="session")
def native3_build_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The FMI 3.0 native FMUs and archives."""
    return shared_build(tmp_path_factory, "native-fmi3-system", native=True, fmi_version=3)


@pytest.fixture(scope="session")
def fmi3_fmus(native_builds: NativeBuilds) -> dict[str, Path]:
    """The FMI 3.0 FMU of every component under test, with every platform's binary (the session's archives carry
    the host's alone, as a run's do)."""
    return {name: native_builds(name, fmi_version=3, every_platform=True) for name in UNDER_TEST}


def extract_member(fmu: Path, member: str, folder: Path) -> Path:
    """One file of ``fmu`` (``binaries/...``), written into ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(fmu) as zf:
        path = folder / Path(member).name
        path.write_bytes(zf.read(member))
    return path


def linux_exports(fmu: Path, folder: Path) -> set[str]:
    """The FMI functions (fmi2... or fmi3...) that ``fmu``'s Linux x86_64 binary exports: what every other
    platform's binary must export."""
    md = fmpy.read_model_description(str(fmu))
    platform = "x86_64-linux" if md.fmiVersion.startswith("3") else "linux64"
    binary = extract_member(fmu, f"binaries/{platform}/{md.coSimulation.modelIdentifier}.so", folder)
    names = subprocess.run(["nm", "-D", "--defined-only", str(binary)], capture_output=True, text=True,
                           check=True).stdout.split()
    return {name for name in names if name.startswith(f"fmi{md.fmiVersion[0]}")}


class Opener:
    """Opens components of one build; they are closed at the end of the test."""

    def __init__(self, build: str, paths: Mapping[str, Path], native: NativeBuilds) -> None:
        self.build, self.paths, self.native, self.opened = build, paths, native, []

    def __call__(self, component: str, parameters: Mapping[str, float] | None = None,
                 inputs: Mapping[str, float] | None = None, name: str | None = None,
                 start_time: float = 0.0, initialize: bool = True, logging: bool = True) -> Component:
        """Instantiate (with ``loggingOn`` = ``logging``), set up and (unless told not to) initialise."""
        fmu = self.native(component) if self.build == "native" else self.paths[component]
        c = open_component(fmu, name or component, logging=logging)
        self.opened.append(c)
        c.setup(start_time, parameters=parameters)
        if inputs:
            c.set(inputs)
        if initialize:
            c.exit_initialization()
        return c


@pytest.fixture(params=BUILDS)
def open_fmu(request: pytest.FixtureRequest, fmu_paths: dict[str, Path],
             native_builds: NativeBuilds) -> Iterator[Opener]:
    opener = Opener(request.param, fmu_paths, native_builds)
    yield opener
    for c in opener.opened:
        c.close()
