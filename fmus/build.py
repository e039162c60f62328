"""Build the FMUs from the sources in this folder with pythonfmu."""

from __future__ import annotations

import ast
import hashlib
import re
import shutil
import tempfile
import zipfile
from collections.abc import Iterable
from pathlib import Path

from pythonfmu import FmuBuilder

from ..atomic import replacing
from . import FMUS, shim

HERE = Path(__file__).resolve().parent
#: Modules every FMU carries in its resources, as a private copy of the package ``fmus``.
SUPPORT_MODULES = ("__init__.py", "model.py", "interface.py", "model_description.py", "declarations.py",
                   "protocol.py", "state.py", "slave.py", "plant.py")
#: An import of the package, relative (``from . import``, ``from .slave import``) or absolute (``from
#: quadcosim.fmus.slave import``), in a module that the FMU runs as a script, outside the package.
_PACKAGE_IMPORT = re.compile(r"^(\s*from\s+)(?:\.|quadcosim\.fmus\b\.?)(\w*)", re.MULTILINE)


def vendored_package() -> str:
    """The name of the FMUs' private copy of ``fmus``, unique to the sources of all FMUs.

    An FMU loaded into a Python process that already imported another ``fmus``
    (another version of quadcosim, or an unrelated package) still runs its own code.
    """
    modules = sorted({*SUPPORT_MODULES, *(f"{module}.py" for module in FMUS.values())})
    digest = hashlib.sha1(b"".join((HERE / name).read_bytes() for name in modules))
    return f"quadcosim_fmus_{digest.hexdigest()[:12]}"


def build_fmus(out: Path | str, shim_binary: Path = shim.BINARY,
               names: Iterable[str] = FMUS) -> dict[str, Path]:
    """Build the FMUs ``names`` (by default every one of `FMUS`) into ``out/<name>.fmu``.

    Returns the path of each FMU by name.  ``names`` may be a progress bar over them.
    """
    return {name: build_fmu(HERE / f"{FMUS[name]}.py", Path(out) / f"{name}.fmu", shim_binary) for name in names}


def build_fmu(source: Path, fmu: Path, shim_binary: Path = shim.BINARY) -> Path:
    """Build one FMU from a pythonfmu slave module of ``fmus``.

    The FMU holds the module (named after it and its digest, its imports of
    ``fmus`` made imports of `vendored_package`), the `entry_script` that
    pythonfmu loads it by, and, under ``resources/``, the shared modules
    `SUPPORT_MODULES` as that package, and for linux64 the status shim as its
    binary, with pythonfmu's library beside it.
    The file appears whole, or not at all (`replacing`).
    """
    fmu.parent.mkdir(parents=True, exist_ok=True)
    package = vendored_package()
    with tempfile.TemporaryDirectory(prefix="quadcosim_") as staging:
        support = Path(staging) / package
        support.mkdir()
        for name in SUPPORT_MODULES:
            shutil.copy2(HERE / name, support / name)
        # Import every module with the package: a process caches it from the first FMU it loads (or
        # builds), whose resources may be gone when a later FMU imports from it.
        modules = ", ".join(Path(name).stem for name in SUPPORT_MODULES if name != "__init__.py")
        with open(support / "__init__.py", "a") as init:
            init.write(f"\nfrom . import {modules}  # noqa: E402\n")
        # A process keeps the first module of a name it imports: the name carries a digest of the module, so
        # another build's module is never taken for it.
        text = _PACKAGE_IMPORT.sub(lambda m: m[1] + package + (f".{m[2]}" if m[2] else ""), source.read_text())
        module = Path(staging) / f"{source.stem}_{hashlib.sha1(text.encode()).hexdigest()[:12]}.py"
        module.write_text(text)
        script = module.with_name(f"{module.stem}_entry.py")
        script.write_text(entry_script(module.stem, slave_class_name(source), package))
        folder = Path(staging) / "built"  # a folder: pythonfmu names the FMU after the model
        FmuBuilder.build_FMU(script, dest=folder, project_files=[support, module],
                             canGetAndSetFMUstate=True, canSerializeFMUstate=True)
        built = next(folder.glob("*.fmu"))
        with replacing(fmu) as temporary:
            _install_shim(built, shim_binary, temporary)
    return fmu


def slave_class_name(source: Path) -> str:
    """The name of the one class that the FMU source ``source`` defines: its pythonfmu slave."""
    classes = [node.name for node in ast.parse(source.read_text()).body if isinstance(node, ast.ClassDef)]
    if len(classes) != 1:
        raise ValueError(f"{source} defines {len(classes)} classes ({', '.join(classes) or 'none'}): an FMU "
                         "source defines its slave class alone")
    return classes[0]


def entry_script(module: str, class_name: str, package: str) -> str:
    """The script that pythonfmu names in ``slavemodule.txt``: it imports ``class_name`` from ``module``.

    pythonfmu (0.6.5 to 0.7) imports this script, then executes it again on
    every fmi2Instantiate, in a fresh namespace, to find the slave class in
    it.  So the class is defined once, in ``module``: a script that defined
    it would make a new class, with new functions, on every instantiation, and
    pythonfmu keeps each of them for good.  The execution then releases a
    reference to the script's globals that it never took, which the script
    gives back (`slave.give_back_reference`).
    """
    return ('"""The FMU\'s entry for pythonfmu, which executes it on every fmi2Instantiate (build.entry_script)."""\n'
            f"from {module} import {class_name}  # noqa: F401\n"
            f"from {package}.slave import give_back_reference\n\n"
            "give_back_reference(globals())\n")


def _install_shim(built: Path, shim_binary: Path, fmu: Path) -> None:
    """Write ``built`` to ``fmu`` with the shim as the linux64 binary; pythonfmu's library moves beside it.

    Only linux64 is shimmed, so the other platforms' binaries are left out.
    The resources get the `shim.PYTHON_RUNTIME` of the building interpreter.
    """
    with zipfile.ZipFile(built) as archive:
        entries = {info.filename: archive.read(info) for info in archive.infolist()}
    binaries = [n for n in entries if n.startswith("binaries/")]
    binary = next(n for n in binaries if n.startswith("binaries/linux64/"))
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, data in entries.items():
            if name not in binaries:
                archive.writestr(name, data)
        archive.writestr(f"binaries/linux64/{shim.INNER_NAME}", entries[binary])
        archive.writestr(f"resources/{shim.PYTHON_RUNTIME}", shim.python_runtime())
        archive.write(shim_binary, binary)
