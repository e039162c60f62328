"""Native FMUs: C FMUs that need no Python, compiled with ``cc`` (and cross-compiled for win64
where mingw-w64 is installed).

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
import shutil
import subprocess
import tempfile
import uuid
import zipfile
from collections.abc import Iterable, Mapping
from pathlib import Path
from xml.dom.minidom import parseString
from xml.etree.ElementTree import tostring

import fmpy

from ...atomic import replacing
from .. import FMUS
from ..declarations import INTERFACES
from ..interface import Interface, ParameterError, model_description
from .generate import NATIVE_MODELS, NativeModel, model_equations_h, model_h

HERE = Path(__file__).resolve().parent
#: The C every native FMU is compiled from, beside its component's ``<component>.c``.
SHARED = ("runtime.c", "runtime.h", "saved_states.h", "linalg.c", "linalg.h", "vehicle.h", "no_derived.h")
FMI_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")


#: The C compiler that builds the native FMUs (any compiler that takes cc's options will do).
COMPILER = "cc"
#: The cross-compiler of the win64 binaries (Debian: gcc-mingw-w64-x86-64); without it, linux64 only.
WIN64_COMPILER = "x86_64-w64-mingw32-gcc"
_FLAGS = ["-std=c99", "-O2", "-Wall", "-shared"]
# C99 printf (%zu) from mingw's own stdio, and libgcc linked in: the DLL needs only Windows' system DLLs.
_WIN64_FLAGS = [*_FLAGS, "-D__USE_MINGW_ANSI_STDIO=1", "-static", "-static-libgcc", "-s", "-lm"]


def build_native_fmu(component: str, fmu: Path, parameters: Mapping[str, object] | None = None,
                     compiler: str = COMPILER) -> Path:
    """Compile and pack the native FMU of ``component`` (of `quadcosim.fmus.FMUS`); see `build_native`."""
    try:
        return build_native(INTERFACES[component], NATIVE_MODELS[component], fmu, parameters, compiler)
    except ParameterError as error:
        raise ParameterError(f"{component}.{error.name}", error.value, error.rule) from None


def build_native(interface: Interface, native: NativeModel, fmu: Path, parameters: Mapping[str, object] | None = None,
                 compiler: str = COMPILER) -> Path:
    """Generate the headers of a component, compile and pack its native FMU.

    ``parameters`` are start values other than the declared ones.  Raises
    `KeyError` for a name the interface does not have and `ParameterError`
    for an inadmissible value.  The FMU carries a linux64 binary and, where
    `WIN64_COMPILER` is installed, a win64 DLL.
    """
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
        platforms = {"linux64": (compiler, [*_FLAGS, "-fPIC", "-lm"], ".so")}
        if shutil.which(WIN64_COMPILER):
            platforms["win64"] = (WIN64_COMPILER, _WIN64_FLAGS, ".dll")
        for platform, (cc, flags, suffix) in platforms.items():
            binary = root / "binaries" / platform / f"{identifier}{suffix}"
            binary.parent.mkdir(parents=True)
            subprocess.run([cc, f"-I{sources}", *(str(sources / name) for name in compiled), "-o", str(binary),
                            *flags], check=True)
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
