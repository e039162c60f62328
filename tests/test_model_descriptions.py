"""The model descriptions of both builds, held to copies committed when the interfaces were still written as
pythonfmu registrations (before the declarations of ``fmus/interface.py``).

A changed interface is a changed copy: regenerate them with
``python tests/test_model_descriptions.py`` and review the diff.  The copies are normalised: without the
generation metadata (GUID, date, tool), with attributes sorted and text stripped.  The pythonfmu
build's are also without the ``SourceFiles`` that pythonfmu before 0.7 lists (its own C++ sources,
which it ships), so that they hold at every pythonfmu version quadcosim takes.
"""

from __future__ import annotations

import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import pytest

from quadcosim.fmus import FMUS

COPIES = Path(__file__).parent / "model_descriptions"
GENERATION_METADATA = ("guid", "generationDateAndTime", "generationTool")


def normalised(xml: bytes, tools_sources: bool = False) -> str:
    """``xml`` without generation metadata (and, with ``tools_sources``, without the ``SourceFiles`` of
    pythonfmu's own C++), attributes in name order, indented."""
    root = ElementTree.fromstring(xml)
    for key in GENERATION_METADATA:
        root.attrib.pop(key, None)
    cosimulation = root.find("CoSimulation")
    if tools_sources and cosimulation.find("SourceFiles") is not None:
        cosimulation.remove(cosimulation.find("SourceFiles"))
    for element in root.iter():
        element.attrib = dict(sorted(element.attrib.items()))
        element.text = element.tail = None
    ElementTree.indent(root)
    return ElementTree.tostring(root, encoding="unicode") + "\n"


def description(fmu: Path, tools_sources: bool = False) -> str:
    with zipfile.ZipFile(fmu) as archive:
        return normalised(archive.read("modelDescription.xml"), tools_sources)


@pytest.mark.parametrize("fmu", sorted(FMUS))
def test_pythonfmu_model_description_is_unchanged(fmu_paths, fmu):
    assert description(fmu_paths[fmu], tools_sources=True) == (COPIES / "pythonfmu" / f"{fmu}.xml").read_text()


@pytest.mark.parametrize("fmu", sorted(FMUS))
def test_native_model_description_is_unchanged(native_builds, fmu):
    assert description(native_builds(fmu)) == (COPIES / "native" / f"{fmu}.xml").read_text()


if __name__ == "__main__":  # writes the copies from FMUs built by the current sources
    import tempfile

    from quadcosim.fmus.build import build_fmus
    from quadcosim.fmus.native.build import build_native_fmus

    with tempfile.TemporaryDirectory() as folder:
        for build, built in (("pythonfmu", build_fmus(Path(folder) / "pythonfmu")),
                             ("native", build_native_fmus(Path(folder) / "native"))):
            (COPIES / build).mkdir(parents=True, exist_ok=True)
            for name, fmu in built.items():
                (COPIES / build / f"{name}.xml").write_text(description(fmu, tools_sources=build == "pythonfmu"))
    sys.exit(0)
