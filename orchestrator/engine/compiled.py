"""The orchestrator's optional C parts (``_stepping.c``, ``_csv_writer.c``), loaded with ctypes.

pip compiles each into an extension module that carries no Python functions;
its C functions are called through ctypes.  Both are optional: where pip
found no C compiler they are absent, and the master and the CSV writer use
their plain-Python versions, with the same results.
"""

from __future__ import annotations

import ctypes
import importlib

#: What the C extensions add, for the messages that say they are missing.
WITHOUT_THEM = ("the plain-Python master loop is the slower one (docs/performance.md measures by how much); "
                "reinstall with a C compiler to get the compiled loop")


def library(module: str, keep_gil: bool = False) -> ctypes.CDLL | None:
    """The library of the extension module ``quadcosim.orchestrator.<module>``, or None if it was not built.

    With ``keep_gil`` its functions are called holding the GIL (`ctypes.PyDLL`).
    """
    try:
        extension = importlib.import_module(f".{module}", __package__)
    except ImportError:  # installed without a C compiler, or a source tree pip has not built
        return None
    return (ctypes.PyDLL if keep_gil else ctypes.CDLL)(extension.__file__)
