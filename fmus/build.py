"""Build the six FMUs from the sources in this folder with pythonfmu."""

from __future__ import annotations

import shutil
import tempfile
import zipfile
from pathlib import Path

from pythonfmu import FmuBuilder

from fmus import COMPONENTS, shim

HERE = Path(__file__).resolve().parent
#: Modules every FMU carries in its resources, as the package ``fmus``.
SUPPORT_MODULES = ("__init__.py", "model.py", "slave.py")


def build_fmus(out: Path | str = Path("build/fmus"), shim_binary: Path = shim.BINARY) -> dict[str, Path]:
    """Build every component of `COMPONENTS` into ``out/<name>.fmu``.

    Returns the path of each FMU by instance name.
    """
    return {name: build_fmu(HERE / f"{module}.py", Path(out) / f"{name}.fmu", shim_binary)
            for name, module in COMPONENTS.items()}


def build_fmu(source: Path, fmu: Path, shim_binary: Path = shim.BINARY) -> Path:
    """Build one FMU from a pythonfmu slave module that imports ``fmus``.

    The FMU holds the module and the shared modules `SUPPORT_MODULES` under
    ``resources/``, and for linux64 the status shim as its binary, with
    pythonfmu's library beside it.
    """
    fmu.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="quadcosim_") as staging:
        support = Path(staging) / "fmus"
        support.mkdir()
        for name in SUPPORT_MODULES:
            shutil.copy2(HERE / name, support / name)
        FmuBuilder.build_FMU(source, dest=fmu, project_files=[support],
                             canGetAndSetFMUstate=True, canSerializeFMUstate=True)
    _install_shim(fmu, shim_binary)
    return fmu


def _install_shim(fmu: Path, shim_binary: Path) -> None:
    """Make the shim the linux64 binary; pythonfmu's library moves beside it.

    Only linux64 is shimmed, so the other platforms' binaries are left out.
    """
    with zipfile.ZipFile(fmu) as archive:
        entries = {info.filename: archive.read(info) for info in archive.infolist()}
    binaries = [n for n in entries if n.startswith("binaries/")]
    binary = next(n for n in binaries if n.startswith("binaries/linux64/"))
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, data in entries.items():
            if name not in binaries:
                archive.writestr(name, data)
        archive.writestr(f"binaries/linux64/{shim.INNER_NAME}", entries[binary])
        archive.write(shim_binary, binary)
