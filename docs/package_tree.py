"""mkdocs hook: the API reference reads the package as it is installed, laid out from the repository's folders.

The import package ``quadcosim`` is the folder ``quadcosim/`` with the repository's top-level folders
``fmus/``, ``orchestrator/`` and ``ssp/`` as its subpackages (setuptools' package-dir).  An editable
install joins them only at import time, which mkdocstrings (griffe) does not follow.  So before a build
this hook lays the package out as a tree of symbolic links, ``.package-tree/quadcosim/``, where
mkdocs.yml tells mkdocstrings to look: one layout for every kind of install, or none.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TREE = ROOT / ".package-tree"
#: The subpackages that live in top-level folders of the repository (pyproject.toml's package-dir).
SUBPACKAGES = ("fmus", "orchestrator", "ssp")


def on_startup(command: str, dirty: bool) -> None:
    """Lay out ``.package-tree/quadcosim`` anew: the files of ``quadcosim/`` and the subpackages' folders."""
    shutil.rmtree(TREE, ignore_errors=True)
    package = TREE / "quadcosim"
    package.mkdir(parents=True)
    for source in [*(ROOT / "quadcosim").glob("*.py"), *(ROOT / name for name in SUBPACKAGES)]:
        os.symlink(source, package / source.name)
