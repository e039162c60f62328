"""The orchestrator's C parts (``_stepping.c``, ``_csv.c``), loaded with ctypes.

pip compiles each into an extension module that carries no Python functions;
its C functions are called through ctypes.
"""

from __future__ import annotations

import ctypes
import importlib


def library(module: str, keep_gil: bool = False) -> ctypes.CDLL:
    """The library of the extension module ``orchestrator.<module>``.

    With ``keep_gil`` its functions are called holding the GIL (`ctypes.PyDLL`).
    """
    try:
        extension = importlib.import_module(f"orchestrator.{module}")
    except ImportError:  # a source tree that pip has not built
        raise ImportError(f"orchestrator.{module} is not compiled: install quadcosim with pip "
                          "(pip install . or pip install -e .), which builds it") from None
    return (ctypes.PyDLL if keep_gil else ctypes.CDLL)(extension.__file__)
