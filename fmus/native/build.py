"""Native FMUs: C FMUs that need no Python, compiled with ``cc``, and cross-compiled for win64
(with mingw-w64 where it is installed, else with zig) and darwin64 (with zig, both CPUs in one
universal binary) where zig's C compiler is installed (``pip install ziglang``, the extra ``[cross]``).

Each component's model is a C file of this folder (``plant.c``, ``estimator.c``,
...), beside the FMI plumbing they share (``runtime.c``) and the linear algebra
they compute their discretisation and Kalman gain with (``linalg.c``).  What
comes from the component's declared interface and from `quadcosim.fmus.model`
is generated into two headers (``generate.py``).  This module compiles and packs: the build of the
native FMUs.

The interface, the model description and the start values are those of the
component's declaration, as the pythonfmu build's are.  Every parameter is
settable until initialisation ends, and the FMUs take any communication step.
"""

from __future__ import annotations

import hashlib
import importlib.util
import shutil
import struct
import subprocess
import sys
import tempfile
import uuid
import warnings
import zipfile
from collections.abc import Iterable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING
from xml.dom.minidom import parseString
from xml.etree.ElementTree import Element, SubElement, tostring

import fmpy

from ...atomic import replacing
from .. import FMUS
from ..declarations import INTERFACES
from ..interface import Interface, ParameterError
from ..model_description import model_description

if TYPE_CHECKING:
    from .generate import NativeModel

HERE = Path(__file__).resolve().parent
#: The C every native FMU is compiled from, beside its component's ``<component>.c`` and its FMI version's entry
#: points (`ENTRY_POINTS`).
SHARED = ("runtime.c", "runtime.h", "model.h", "linalg.c", "linalg.h", "vehicle.h", "no_derived.h")
#: The C that both builds share (``fmus/include/``), which every native FMU's sources hold too.
COMMON = HERE.parent / "include"
COMMON_HEADERS = ("saved_states.h", "fmi_states.h")
#: Beside them, each FMU's sources hold the header of its model's discrete state (`NativeModel.model_data`).
#: By FMI version: the C file of its entry points, and the standard's headers it includes.
ENTRY_POINTS = {2: "fmi2.c", 3: "fmi3.c"}
FMI_HEADERS = {2: ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"),
               3: ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")}
#: The FMI versions a native build can write.
FMI_VERSIONS = tuple(ENTRY_POINTS)
#: The generationTool of the native FMUs' model descriptions, by which `component_of` knows them.
GENERATION_TOOL = "quadcosim native build"


#: The C compiler that builds the host's own binary (any compiler that takes cc's options will do).
COMPILER = "cc"
#: The cross-compiler of the Windows binaries (Debian: gcc-mingw-w64-x86-64), taken before zig where installed.
WIN64_COMPILER = "x86_64-w64-mingw32-gcc"
#: The CPUs and systems the native FMUs are built for, as FMI 3.0 platform tuples, and zig's name of each target.
ZIG_TARGETS = {"x86_64-linux": "x86_64-linux-gnu", "aarch64-linux": "aarch64-linux-gnu",
               "x86_64-windows": "x86_64-windows-gnu", "x86_64-darwin": "x86_64-macos",
               "aarch64-darwin": "aarch64-macos"}
#: FMI 2.0's platforms, each with the targets in its binary (darwin64's: one universal binary of both CPUs).
#: FMI 2.0 names no platform for Linux on arm64: that binary is FMI 3.0's alone.
FMI2_PLATFORMS = {"linux64": ("x86_64-linux",), "win64": ("x86_64-windows",),
                  "darwin64": ("x86_64-darwin", "aarch64-darwin")}
_SUFFIXES = {"linux": ".so", "windows": ".dll", "darwin": ".dylib"}
_FLAGS = ["-std=c99", "-O2", "-Wall", "-shared", "-ffp-contract=off"]
# C99 printf (%zu) from mingw's own stdio, and libgcc linked in: the DLL needs only Windows' system DLLs.
_WIN64_FLAGS = [*_FLAGS, "-D__USE_MINGW_ANSI_STDIO=1", "-static", "-static-libgcc", "-s", "-lm"]
_ZIG_WIN64_FLAGS = [*_FLAGS, "-D__USE_MINGW_ANSI_STDIO=1", "-s", "-lm"]
_UNIX_FLAGS = [*_FLAGS, "-fPIC", "-lm"]


@dataclass(frozen=True)
class Target:
    """One CPU and system (an FMI 3.0 platform tuple) and the compiler command and flags of its binary.

    The command is given the sources, the output and then ``flags``; ``how``
    says which compiler, for the build's report.
    """

    name: str
    command: tuple[str, ...]
    flags: tuple[str, ...]
    how: str


@dataclass(frozen=True)
class Platform:
    """A folder of ``binaries/`` and its targets: more than one make a universal binary."""

    name: str
    suffix: str
    targets: tuple[Target, ...]

    @property
    def how(self) -> str:
        hows = dict.fromkeys(t.how for t in self.targets)
        text = ", ".join(hows)
        return text + (", x86_64 and arm64 in one universal binary" if len(self.targets) > 1 else "")


def zig_cc() -> tuple[str, ...] | None:
    """zig's C compiler from PyPI (``ziglang``), or None where it is not installed."""
    return (sys.executable, "-m", "ziglang", "cc") if importlib.util.find_spec("ziglang") else None


def _target(name: str, compiler: str) -> Target | str:
    """How this machine compiles for the target ``name``, or why it cannot."""
    system = name.split("-")[1]
    if name == fmpy.platform_tuple:
        return Target(name, (compiler,), tuple(_UNIX_FLAGS), compiler)
    if system == "windows" and shutil.which(WIN64_COMPILER):
        return Target(name, (WIN64_COMPILER,), tuple(_WIN64_FLAGS), WIN64_COMPILER)
    zig = zig_cc()
    if zig is None:
        return f"neither {WIN64_COMPILER} nor zig is installed" if system == "windows" else "zig is not installed"
    flags = _ZIG_WIN64_FLAGS if system == "windows" else _UNIX_FLAGS
    return Target(name, (*zig, "-target", ZIG_TARGETS[name]), tuple(flags), "zig")


def platforms(compiler: str = COMPILER, fmi_version: int = 2,
              host_only: bool = False) -> tuple[list[Platform], dict[str, str]]:
    """The platforms (folders of ``binaries/``) this machine builds binaries for in FMI ``fmi_version``, and why
    it builds none for each other one; with ``host_only``, the host's platform alone (and no reasons)."""
    folders = FMI2_PLATFORMS if fmi_version == 2 else {name: (name,) for name in ZIG_TARGETS}
    if host_only:
        folders = {folder: names for folder, names in folders.items() if fmpy.platform_tuple in names}
    built, missing = [], {}
    for folder, names in folders.items():
        targets = [_target(name, compiler) for name in names]
        reasons = [t for t in targets if isinstance(t, str)]
        if reasons:
            missing[folder] = reasons[0]
        else:
            built.append(Platform(folder, _SUFFIXES[names[0].split("-")[1]], tuple(targets)))
    return built, missing


def platform_line(fmi_version: int = 2) -> str:
    """One line: the platforms a native build carries binaries for, and why any are missing."""
    built, missing = platforms(fmi_version=fmi_version)
    failed = {name: f"{compiler} failed" for (version, name), compiler in FAILED_PLATFORMS.items()
              if version == fmi_version}
    built = [p for p in built if p.name not in failed]
    line = f"quadcosim: FMI {fmi_version}.0 binaries for " + ", ".join(f"{p.name} ({p.how})" for p in built)
    if missing or failed:
        line += "; none for " + ", ".join(f"{name} ({why})" for name, why in {**missing, **failed}.items())
    if missing:
        line += ": pip install ziglang for zig's C compiler (the extra [cross] of quadcosim)"
    return line


#: A universal binary's alignment of its slices, as a power of two: 16 kB, arm64's page size.
_SLICE_ALIGNMENT = 14


def universal_binary(slices: Sequence[bytes]) -> bytes:
    """One universal ("fat") Mach-O file of the 64-bit Mach-O ``slices``, as Apple's ``lipo`` makes one.

    A big-endian header (magic 0xcafebabe and the number of slices), one
    record per slice (its CPU type and subtype, read from the slice's own
    header, its offset, size and alignment), then each slice at an offset
    aligned to 2^14 bytes.
    """
    alignment = 1 << _SLICE_ALIGNMENT
    offset = 8 + 20 * len(slices)
    records, body = [], b""
    for data in slices:
        magic, cpu_type, cpu_subtype = struct.unpack_from("<III", data)
        if magic != 0xFEEDFACF:
            raise ValueError("a slice of a universal binary must be a 64-bit little-endian Mach-O file")
        start = -(-offset // alignment) * alignment
        body += bytes(start - offset) + data
        records.append(struct.pack(">IIIII", cpu_type, cpu_subtype, start, len(data), _SLICE_ALIGNMENT))
        offset = start + len(data)
    return struct.pack(">II", 0xCAFEBABE, len(slices)) + b"".join(records) + body


class CompileError(RuntimeError):
    """A compiler that failed: its message names the compiler, the target and the platform, in one line."""

    def __init__(self, platform: Platform, target: Target, why: str) -> None:
        super().__init__(f"{target.how} failed to compile the {platform.name} binary (target {target.name}): "
                         f"{why}")
        self.platform, self.compiler = platform, target.how


class PlatformWarning(UserWarning):
    """A cross-compiler failed: the FMUs are built without that platform's binary."""


#: The platforms whose compiler failed in this process, by (FMI version, platform), and that compiler: their
#: builds lack them (`platform_line` says so), and the first failure is the one warned of.
FAILED_PLATFORMS: dict[tuple[int, str], str] = {}


def _compile(platform: Platform, sources: Path, compiled: Sequence[str], binary: Path) -> None:
    """Compile ``platform``'s binary, each target on a thread of its own; `CompileError` if a compiler fails."""
    outputs = [binary.with_name(f"{binary.stem}.{k}{binary.suffix}") for k in range(len(platform.targets))]

    def compile_target(target: Target, output: Path) -> None:
        try:
            process = subprocess.run([*target.command, f"-I{sources}", *(str(sources / name) for name in compiled),
                                      "-o", str(output), *target.flags], capture_output=True, text=True)
        except OSError as error:  # it cannot even be started
            raise CompileError(platform, target, error.strerror or str(error)) from None
        if process.returncode != 0:
            said = [line for line in process.stderr.splitlines() if line.strip()]
            first = next((line for line in said if "error" in line.lower()), said[0] if said else "")
            raise CompileError(platform, target, f"exit status {process.returncode}"
                               + (f": {first.strip()}" if first else ""))

    with ThreadPoolExecutor(len(outputs)) as pool:
        list(pool.map(compile_target, platform.targets, outputs))
    data = [output.read_bytes() for output in outputs]
    binary.write_bytes(data[0] if len(data) == 1 else universal_binary(data))
    for output in outputs:
        output.unlink()


def build_native_fmu(component: str, fmu: Path, parameters: Mapping[str, object] | None = None,
                     compiler: str = COMPILER, fmi_version: int = 2, host_only: bool = False) -> Path:
    """Compile and pack the native FMU of ``component`` (of `quadcosim.fmus.FMUS`); see `build_native`."""
    from .generate import NATIVE_MODELS

    try:
        return build_native(INTERFACES[component], NATIVE_MODELS[component], fmu, parameters, compiler, fmi_version,
                            host_only)
    except ParameterError as error:
        raise ParameterError(f"{component}.{error.name}", error.value, error.rule) from None


def component_of(description: object) -> str | None:
    """The component (of `quadcosim.fmus.FMUS`) of a native FMU built here, from its model description (fmpy's
    ``ModelDescription``); None for any other FMU."""
    if description.generationTool != GENERATION_TOOL:
        return None
    return next((name for name in FMUS if INTERFACES[name].model_name == description.modelName), None)


def build_description(model_identifier: str, source_files: Sequence[str]) -> bytes:
    """FMI 3.0's ``sources/buildDescription.xml``: the C99 files that build the binary."""
    root = Element("fmiBuildDescription", fmiVersion="3.0")
    files = SubElement(SubElement(root, "BuildConfiguration", modelIdentifier=model_identifier), "SourceFileSet",
                       language="C99")
    for name in source_files:
        SubElement(files, "SourceFile", name=name)
    return parseString(tostring(root, "UTF-8")).toprettyxml(encoding="UTF-8")


def build_native(interface: Interface, native: NativeModel, fmu: Path, parameters: Mapping[str, object] | None = None,
                 compiler: str = COMPILER, fmi_version: int = 2, host_only: bool = False) -> Path:
    """Generate the headers of a component, compile and pack its native FMU of FMI ``fmi_version`` (2 or 3).

    ``parameters`` are start values other than the declared ones.  Raises
    `KeyError` for a name the interface does not have and `ParameterError`
    for an inadmissible value.  The FMU carries a binary for each of the
    `platforms` this machine can build, or with ``host_only`` for the host's alone.
    """
    from .generate import config_h, model_equations_h  # sympy: imported by builds alone

    if fmi_version not in FMI_VERSIONS:
        raise ValueError(f"FMI version {fmi_version!r} is not one of {FMI_VERSIONS}")
    starts = {**interface.start_values(), **(parameters or {})}
    for name in parameters or {}:
        if interface[name].causality != "parameter":
            raise KeyError(f"{name!r} is not a parameter of {interface.model_name}")
    interface.validate(starts)
    equations_h = model_equations_h(interface, native, starts)
    shared = (*SHARED, native.model_data, ENTRY_POINTS[fmi_version])
    compiled = [*(name for name in shared if name.endswith(".c")), native.source.name]
    copied = (*(HERE / name for name in shared), *(COMMON / name for name in COMMON_HEADERS), native.source)
    # a serialised state restores only into an FMU built from the same sources
    digest = hashlib.sha1((config_h(interface, native, "0") + equations_h).encode()
                          + b"".join(path.read_bytes() for path in copied))
    identifier = interface.model_name
    fmu.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="quadcosim_native_") as staging:
        root = Path(staging)
        sources = root / "sources"
        sources.mkdir()
        for path in copied:
            shutil.copy2(path, sources / path.name)
        for name in FMI_HEADERS[fmi_version]:
            shutil.copy2(Path(fmpy.__file__).parent / "c-code" / name, sources / name)
        # the same sources give the same GUID (instantiation token), which instantiation checks
        guid = str(uuid.UUID(digest.hexdigest()[:32]))
        (sources / "config.h").write_text(config_h(interface, native, f"0x{digest.hexdigest()[:16]}ULL", guid))
        (sources / "model_equations.h").write_text(equations_h)
        if fmi_version == 3:
            (sources / "buildDescription.xml").write_bytes(build_description(identifier, compiled))
        description = model_description(interface, guid=guid, generation_tool=GENERATION_TOOL,
                                         needs_execution_tool=False, source_files=compiled, starts=starts,
                                         fmi_version=fmi_version, states=native.state_outputs(interface),
                                         model_exchange=True, event_indicators=native.event_indicators,
                                         directional_derivatives=native.linear)
        (root / "modelDescription.xml").write_bytes(parseString(tostring(description, "UTF-8"))
                                                    .toprettyxml(encoding="UTF-8"))
        built = platforms(compiler, fmi_version, host_only)[0]
        binaries = [root / "binaries" / p.name / f"{identifier}{p.suffix}" for p in built]
        for binary in binaries:
            binary.parent.mkdir(parents=True)

        def compile_platform(platform: Platform, binary: Path) -> CompileError | None:
            try:
                _compile(platform, sources, compiled, binary)
            except CompileError as failure:
                return failure
            return None
        with ThreadPoolExecutor(len(built)) as pool:
            failures = [f for f in pool.map(compile_platform, built, binaries) if f is not None]
        for failure in failures:  # the host's binary is what a run needs; another platform's is left out
            if any(t.name == fmpy.platform_tuple for t in failure.platform.targets):
                raise failure
            shutil.rmtree(root / "binaries" / failure.platform.name)
            if (fmi_version, failure.platform.name) not in FAILED_PLATFORMS:  # said once, not once an FMU
                FAILED_PLATFORMS[fmi_version, failure.platform.name] = failure.compiler
                warnings.warn(f"{failure}; the FMUs carry no {failure.platform.name} binary", PlatformWarning,
                              stacklevel=2)
        with replacing(fmu) as temporary, zipfile.ZipFile(temporary, "w", zipfile.ZIP_DEFLATED) as zf:
            for path in sorted(root.rglob("*")):
                if path.is_file():
                    zf.write(path, path.relative_to(root).as_posix())
    return fmu


def build_native_fmus(out: Path | str, parameters: Mapping[str, Mapping[str, object]] | None = None,
                      names: Iterable[str] = FMUS, fmi_version: int = 2, host_only: bool = False) -> dict[str, Path]:
    """Build the FMUs ``names`` (by default all of `FMUS`) natively into ``out/<name>.fmu``, with ``host_only``
    for the host's platform alone.

    ``parameters`` are start values by FMU name; ``names`` may be a progress bar over them.
    """
    parameters = parameters or {}
    return {name: build_native_fmu(name, Path(out) / f"{name}.fmu", parameters.get(name, {}),
                                   fmi_version=fmi_version, host_only=host_only)
            for name in names}
