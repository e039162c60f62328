"""Native FMUs: C FMUs that need no Python, compiled with ``cc``, and cross-compiled for win64
(with mingw-w64 where it is installed, else with zig) and darwin64 (with zig, both CPUs in one
universal binary) where zig's C compiler is installed (``pip install 'quadcosim[cross]'``).

Each component's model is a C file of this folder (``plant.c``, ``estimator.c``,
...), beside the FMI plumbing they share (``runtime.c``) and the linear algebra
they compute their discretisation and Kalman gain with (``linalg.c``).  What
comes from the component's declared interface and from `quadcosim.fmus.model`
is generated into two headers (``generate.py``).  This module compiles and packs.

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
import zipfile
from collections.abc import Iterable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING
from xml.dom.minidom import parseString
from xml.etree.ElementTree import tostring

import fmpy

from ...atomic import replacing
from .. import FMUS
from ..declarations import INTERFACES
from ..interface import Interface, ParameterError, model_description

if TYPE_CHECKING:
    from .generate import NativeModel

HERE = Path(__file__).resolve().parent
#: The C every native FMU is compiled from, beside its component's ``<component>.c``.
SHARED = ("runtime.c", "runtime.h", "saved_states.h", "linalg.c", "linalg.h", "vehicle.h", "no_derived.h")
FMI_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")


#: The C compiler that builds the native FMUs (any compiler that takes cc's options will do).
COMPILER = "cc"
#: The cross-compiler of the win64 binaries (Debian: gcc-mingw-w64-x86-64), taken before zig where installed.
WIN64_COMPILER = "x86_64-w64-mingw32-gcc"
#: zig's targets: the win64 binary where mingw-w64 is missing, and the two slices of the darwin64 binary.
ZIG_WIN64_TARGET = "x86_64-windows-gnu"
ZIG_DARWIN64_TARGETS = ("x86_64-macos", "aarch64-macos")
_FLAGS = ["-std=c99", "-O2", "-Wall", "-shared"]
# C99 printf (%zu) from mingw's own stdio, and libgcc linked in: the DLL needs only Windows' system DLLs.
_WIN64_FLAGS = [*_FLAGS, "-D__USE_MINGW_ANSI_STDIO=1", "-static", "-static-libgcc", "-s", "-lm"]
_ZIG_WIN64_FLAGS = [*_FLAGS, "-D__USE_MINGW_ANSI_STDIO=1", "-s", "-lm"]
_DARWIN64_FLAGS = [*_FLAGS, "-fPIC", "-lm"]


@dataclass(frozen=True)
class Platform:
    """An FMI 2.0 platform the native FMUs carry a binary for, and how it is compiled.

    ``slices`` holds one compiler command per CPU (more than one make a
    universal binary), each given the sources, the output and then ``flags``.
    ``how`` says which compiler, for the build's report.
    """

    name: str
    suffix: str
    slices: tuple[tuple[str, ...], ...]
    flags: tuple[str, ...]
    how: str


def zig_cc() -> tuple[str, ...] | None:
    """zig's C compiler from PyPI (``ziglang``), or None where it is not installed."""
    return (sys.executable, "-m", "ziglang", "cc") if importlib.util.find_spec("ziglang") else None


def platforms(compiler: str = COMPILER) -> tuple[list[Platform], dict[str, str]]:
    """The platforms this machine builds binaries for, and why it builds none for each other one."""
    built = [Platform("linux64", ".so", ((compiler,),), (*_FLAGS, "-fPIC", "-lm"), compiler)]
    missing = {}
    zig = zig_cc()
    if shutil.which(WIN64_COMPILER):
        built.append(Platform("win64", ".dll", ((WIN64_COMPILER,),), tuple(_WIN64_FLAGS), WIN64_COMPILER))
    elif zig:
        built.append(Platform("win64", ".dll", ((*zig, "-target", ZIG_WIN64_TARGET),), tuple(_ZIG_WIN64_FLAGS), "zig"))
    else:
        missing["win64"] = f"neither {WIN64_COMPILER} nor zig is installed"
    if zig:
        built.append(Platform("darwin64", ".dylib", tuple((*zig, "-target", target) for target in ZIG_DARWIN64_TARGETS),
                              tuple(_DARWIN64_FLAGS), "zig, x86_64 and arm64 in one universal binary"))
    else:
        missing["darwin64"] = "zig is not installed"
    return built, missing


def platform_line() -> str:
    """One line: the platforms a native build carries binaries for, and why any are missing."""
    built, missing = platforms()
    line = "quadcosim: binaries for " + ", ".join(f"{p.name} ({p.how})" for p in built)
    if missing:
        line += ("; none for " + ", ".join(f"{name} ({why})" for name, why in missing.items())
                 + ": pip install 'quadcosim[cross]' for zig's C compiler")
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


def _compile(platform: Platform, sources: Path, compiled: Sequence[str], binary: Path) -> None:
    """Compile ``platform``'s binary, each slice on a thread of its own."""
    outputs = [binary.with_name(f"{binary.stem}.{k}{binary.suffix}") for k in range(len(platform.slices))]

    def compile_slice(command: tuple[str, ...], output: Path) -> None:
        subprocess.run([*command, f"-I{sources}", *(str(sources / name) for name in compiled), "-o", str(output),
                        *platform.flags], check=True)

    with ThreadPoolExecutor(len(outputs)) as pool:
        list(pool.map(compile_slice, platform.slices, outputs))
    data = [output.read_bytes() for output in outputs]
    binary.write_bytes(data[0] if len(data) == 1 else universal_binary(data))
    for output in outputs:
        output.unlink()


def build_native_fmu(component: str, fmu: Path, parameters: Mapping[str, object] | None = None,
                     compiler: str = COMPILER) -> Path:
    """Compile and pack the native FMU of ``component`` (of `quadcosim.fmus.FMUS`); see `build_native`."""
    from .generate import NATIVE_MODELS

    try:
        return build_native(INTERFACES[component], NATIVE_MODELS[component], fmu, parameters, compiler)
    except ParameterError as error:
        raise ParameterError(f"{component}.{error.name}", error.value, error.rule) from None


def build_native(interface: Interface, native: NativeModel, fmu: Path, parameters: Mapping[str, object] | None = None,
                 compiler: str = COMPILER) -> Path:
    """Generate the headers of a component, compile and pack its native FMU.

    ``parameters`` are start values other than the declared ones.  Raises
    `KeyError` for a name the interface does not have and `ParameterError`
    for an inadmissible value.  The FMU carries a binary for each of the
    `platforms` this machine can build.
    """
    from .generate import model_equations_h, model_h  # sympy: imported by builds alone

    starts = {**interface.start_values(), **(parameters or {})}
    for name in parameters or {}:
        if interface[name].causality != "parameter":
            raise KeyError(f"{name!r} is not a parameter of {interface.model_name}")
    interface.validate(starts)
    equations_h = model_equations_h(interface, native, starts)
    compiled = [*(name for name in SHARED if name.endswith(".c")), native.source.name]
    # a serialised state restores only into an FMU built from the same sources
    digest = hashlib.sha1((model_h(interface, native, "0") + equations_h).encode()
                          + b"".join((HERE / name).read_bytes() for name in SHARED) + native.source.read_bytes())
    identifier = interface.model_name
    fmu.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="quadcosim_native_") as staging:
        root = Path(staging)
        sources = root / "sources"
        sources.mkdir()
        for path in (*(HERE / name for name in SHARED), native.source):
            shutil.copy2(path, sources / path.name)
        for name in FMI_HEADERS:
            shutil.copy2(Path(fmpy.__file__).parent / "c-code" / name, sources / name)
        # the same sources give the same GUID, which fmi2Instantiate checks
        guid = str(uuid.UUID(digest.hexdigest()[:32]))
        (sources / "model.h").write_text(model_h(interface, native, f"0x{digest.hexdigest()[:16]}ULL", guid))
        (sources / "model_equations.h").write_text(equations_h)
        description = model_description(interface, guid=guid, generation_tool="quadcosim native build",
                                         needs_execution_tool=False, source_files=compiled, starts=starts)
        (root / "modelDescription.xml").write_bytes(parseString(tostring(description, "UTF-8"))
                                                    .toprettyxml(encoding="UTF-8"))
        built = platforms(compiler)[0]
        binaries = [root / "binaries" / p.name / f"{identifier}{p.suffix}" for p in built]
        for binary in binaries:
            binary.parent.mkdir(parents=True)
        with ThreadPoolExecutor(len(built)) as pool:
            list(pool.map(_compile, built, [sources] * len(built), [compiled] * len(built), binaries))
        with replacing(fmu) as temporary, zipfile.ZipFile(temporary, "w", zipfile.ZIP_DEFLATED) as zf:
            for path in sorted(root.rglob("*")):
                if path.is_file():
                    zf.write(path, path.relative_to(root).as_posix())
    return fmu


def build_native_fmus(out: Path | str, parameters: Mapping[str, Mapping[str, object]] | None = None,
                      names: Iterable[str] = FMUS) -> dict[str, Path]:
    """Build the FMUs ``names`` (by default all of `FMUS`) natively into ``out/<name>.fmu``.

    ``parameters`` are start values by FMU name; ``names`` may be a progress bar over them.
    """
    parameters = parameters or {}
    return {name: build_native_fmu(name, Path(out) / f"{name}.fmu", parameters.get(name, {}))
            for name in names}
