"""Helpers of the tests that make systems of their own and run the command line: the shipped SSD as an archive's
copy of it declares, a system of FMUs beside it, and a command's clean failure."""

from __future__ import annotations

import shutil
import signal
import subprocess
import sys
import tempfile
from pathlib import Path
from xml.etree import ElementTree

from fmpy import read_model_description
from lxml import etree

from quadcosim import ssp
from quadcosim.fmus import COMPONENTS
from quadcosim.fmus.declarations import INTERFACES
from quadcosim.fmus.model_description import model_description
from quadcosim.orchestrator.engine.options import LOOPS
from quadcosim.orchestrator.engine.stepping import DEFAULT_LOOP
from quadcosim.orchestrator.engine.structure import NS, write_ssd

HERE = Path(__file__).parent
#: The master loops this installation has: both, or only the Python one where no compiler was found.
LOOPS_BUILT = [loop for loop in LOOPS if loop != "compiled" or DEFAULT_LOOP == "compiled"]

def shipped_ssd_text() -> str:
    """The shipped SSD with the input and output connectors that an archive's copy of it declares (from the FMUs'
    model descriptions, here written from the declared interfaces), binding no experiment.  Without parameter
    connectors, so that a test may swap an FMU for one with other parameters."""
    with tempfile.TemporaryDirectory() as folder:
        descriptions = {}
        for name in COMPONENTS:
            path = Path(folder) / f"{name}.xml"
            path.write_bytes(ElementTree.tostring(model_description(INTERFACES[name], guid="-", generation_tool="-",
                                                                    needs_execution_tool=False)))
            descriptions[name] = read_model_description(str(path))
        ssd = etree.parse(str(write_ssd(ssp.DIR / "SystemStructure.ssd", Path(folder) / "ssd", {}, descriptions)))
    for parameter in ssd.findall(".//ssd:Connector[@kind='parameter']", NS):
        parameter.getparent().remove(parameter)
    return etree.tostring(ssd, xml_declaration=True, encoding="UTF-8").decode()


SSD_TEXT = shipped_ssd_text()


def make_system(folder: Path, fmu_paths: dict[str, Path], ssd_text: str = SSD_TEXT,
                replace: dict[str, Path] | None = None) -> Path:
    """An SSD with its FMUs under resources/, as in the archive; some FMUs may be replaced."""
    (folder / "resources").mkdir(parents=True)
    for name, path in {**fmu_paths, **(replace or {})}.items():
        shutil.copy(path, folder / "resources" / f"{name}.fmu")
    ssd = folder / "SystemStructure.ssd"
    ssd.write_text(ssd_text)
    return ssd


def with_default_signals() -> None:
    """A preexec_fn: the child takes SIGINT and SIGTERM as a terminal's command does, even where this process
    ignores them (a test run in the background of a script ignores SIGINT)."""
    for number in (signal.SIGINT, signal.SIGTERM):
        signal.signal(number, signal.SIG_DFL)


def cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "quadcosim", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=300, preexec_fn=with_default_signals)


def assert_clean_failure(process: subprocess.CompletedProcess, *fragments: str) -> None:
    assert process.returncode != 0
    assert "Traceback" not in process.stderr
    last = process.stderr.strip().splitlines()[-1]
    assert last.startswith("quadcosim: error: ")
    for fragment in fragments:
        assert fragment in process.stderr, process.stderr
