"""The FMI status shim that is the binary of every pythonfmu FMU (see ``status_shim.c``).

It returns fmi2Error where the Python side refused a call, starts the
building Python in hosts that lack one (configured by the FMU, not by the
host's environment), and once stepping serves every variable from buffers it
shares with the Python instance, so a step costs one or two calls into
Python.

``python -m quadcosim.fmus.shim`` recompiles the committed ``linux64/status_shim.so``
from the source with the system C compiler.
"""

from __future__ import annotations

import hashlib
import os
import site
import subprocess
import sys
import sysconfig
from pathlib import Path

import fmpy

from ..protocol import INNER_NAME, PYTHON_RUNTIME, definitions

__all__ = ["BINARY", "INNER_NAME", "PYTHON_RUNTIME", "compile_shim", "python_runtime", "source_digest"]

HERE = Path(__file__).resolve().parent
BINARY = HERE / "linux64" / "status_shim.so"
#: The shim's pieces, one job each (``shim.h`` says which), compiled into one library.
PIECES = tuple(HERE / name for name in ("status_shim.c", "python.c", "pythonfmu.c", "fast_path.c", "states.c"))
#: Where the C the shim shares with the native FMUs is (``saved_states.h``).
COMMON = HERE.parent / "include"
#: What the shim is compiled from, beside fmpy's FMI headers.
SOURCES = (*PIECES, HERE / "shim.h", COMMON / "saved_states.h", HERE.parent / "protocol.py")


def shared_libpython() -> str | None:
    """The running interpreter's shared libpython, if it has one.

    Some builds (Debian's, for one) link the interpreter statically but still
    ship the shared library; it is looked for where such builds put it.
    """
    get = sysconfig.get_config_var
    name = get("INSTSONAME") if get("Py_ENABLE_SHARED") else f"libpython{get('LDVERSION')}.so.1.0"
    folders = [get("LIBDIR"), os.path.join(get("LIBDIR") or "", get("MULTIARCH") or ""), get("LIBPL")]
    return next((os.path.join(f, name) for f in folders if f and os.path.isfile(os.path.join(f, name))), None)


def python_runtime() -> str:
    """The text of `PYTHON_RUNTIME` for the running interpreter: one ``key value`` per line.

    ``library``: its shared libpython (empty if it has none); ``executable``:
    the program, which fixes the embedded interpreter's prefix and standard
    library as it fixed the build's; ``site``: each of its site-packages
    folders, where numpy and scipy are.
    """
    folders = [p for p in [*site.getsitepackages(), site.getusersitepackages()] if os.path.isdir(p)]
    lines = [f"library {shared_libpython() or ''}", f"executable {sys.executable}", *(f"site {p}" for p in folders)]
    return "\n".join(lines) + "\n"


def source_digest() -> str:
    """The digest of `SOURCES`, which the compiled shim carries (``SHIM_SOURCE_DIGEST``)."""
    return hashlib.sha1(b"".join(path.read_bytes() for path in SOURCES)).hexdigest()


def compile_shim(out: Path = BINARY, compiler: str | None = None) -> Path:
    """Compile the shim with ``cc`` (or ``$CC``) against fmpy's FMI 2.0 headers, with the values of
    `quadcosim.fmus.protocol` and the digest of its sources."""
    headers = Path(fmpy.__file__).parent / "c-code"
    out.parent.mkdir(parents=True, exist_ok=True)
    # every symbol but the FMI functions (FMI2_Export) stays inside the library
    subprocess.run([compiler or os.environ.get("CC", "cc"), "-std=c99", "-O2", "-Wall", "-shared", "-fPIC",
                    "-fvisibility=hidden", f"-I{headers}", f"-I{HERE}", f"-I{COMMON}", *definitions(),
                    f'-DSHIM_SOURCE_DIGEST="{source_digest()}"', *map(str, PIECES), "-o", str(out), "-ldl"],
                   check=True)
    return out
