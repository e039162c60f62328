"""Every instruction of the README and docs/ runs as written, or says why not.

A fenced ``bash`` or ``python`` block is an instruction. It is run here, verbatim, in a folder that holds what
the pages say a reader has made (an SSV and an archive of their own, the native build), unless the comment on
the line before it says otherwise: ``<!-- tests: run by tests/FILE.py::TEST -->`` names the test that runs it,
and ``<!-- tests: not run, as REASON -->`` says why nothing does. A line that an earlier block runs is run once.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest
from handmade import with_default_signals

ROOT = Path(__file__).parents[1]
PAGES = (ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")))
MARK = re.compile(r"<!-- tests: (run by tests/(?P<file>\w+\.py)::(?P<test>\w+)"
                  r"|not run(?: verbatim)?, as (?P<why>.+)) -->")


@dataclass(frozen=True)
class Instruction:
    page: Path
    line: int
    language: str
    text: str
    mark: re.Match | None

    @property
    def name(self) -> str:
        return f"{self.page.relative_to(ROOT)}:{self.line}"

    @property
    def commands(self) -> list[str]:
        """Its lines that do something (a shell line continued by ``\\`` is one)."""
        if self.language == "python":
            return [self.text]
        joined = self.text.replace("\\\n", " ")
        lines = (re.sub(r"(^|\s+)#.*$", "", line).strip() for line in joined.splitlines())  # less its comment
        return [line for line in lines if line]


def instructions() -> list[Instruction]:
    found = []
    for page in PAGES:
        text = page.read_text()
        for block in re.finditer(r"^```(bash|python)\n(.*?)^```", text, re.M | re.S):
            before = text[:block.start()].rstrip("\n").rsplit("\n", 1)[-1]
            found.append(Instruction(page, text.count("\n", 0, block.start()) + 1, block.group(1), block.group(2),
                                     MARK.fullmatch(before.strip())))
    return found


def to_run() -> list[Instruction]:
    """The unmarked instructions, each with a line that no earlier one runs."""
    seen: set[str] = set()
    chosen = []
    for instruction in instructions():
        if instruction.mark is None and not set(instruction.commands) <= seen:
            chosen.append(instruction)
            seen.update(instruction.commands)
    return chosen


def test_every_instruction_is_run_here_or_elsewhere_or_says_why_not():
    found = instructions()
    assert len(found) >= 20
    for instruction in found:
        if instruction.mark is None:
            continue
        assert "<!-- tests:" not in instruction.text
        if instruction.mark["file"]:
            source = (ROOT / "tests" / instruction.mark["file"]).read_text()
            assert f"def {instruction.mark['test']}(" in source, instruction.name
        else:
            assert len(instruction.mark["why"]) > 10, instruction.name
    lines = [page.read_text().splitlines() for page in PAGES]
    marks = sum(1 for page in lines for line in page if line.startswith("<!-- tests:"))
    assert marks == sum(1 for i in found if i.mark), "a mark that stands before no instruction"
    assert len(to_run()) >= 10


def _needs_native(instruction: Instruction) -> bool:
    """Whether the instruction runs native FMUs, which need a C compiler (``quadcosim sweep`` runs them by
    default)."""
    return bool(re.search(r"--native|--interface me|native=True|quadcosim-build/native|setting=Setting"
                          r"|quadcosim sweep", instruction.text))


@pytest.fixture
def readers_folder(tmp_path: Path, cache: Path, archive: Path, request: pytest.FixtureRequest) -> Path:
    """What the pages assume a reader has: an SSV and an archive of their own, swapping.md's push source, and
    (for an instruction that uses it) the native build where ``quadcosim build --native`` writes it."""
    instruction = request.node.callspec.params["instruction"]
    shutil.copy(ROOT / "ssp" / "fig6-force-k0.ssv", tmp_path / "my-experiment.ssv")
    shutil.copy(archive, tmp_path / "my.ssp")
    swapping = (ROOT / "docs" / "swapping.md").read_text()
    push_source = re.search(r"Save this as\n`push_source.py`:\n\n(?:<!--.*?-->\n)?```python\n(.*?)```", swapping,
                            re.S)
    (tmp_path / "push_source.py").write_text(push_source.group(1))
    if _needs_native(instruction):
        if shutil.which("cc") is None:
            pytest.skip("the instruction uses the native FMUs, and there is no C compiler")
        shutil.copytree(request.getfixturevalue("native_archive").parent, tmp_path / "quadcosim-build" / "native")
    return tmp_path


@pytest.mark.slow
@pytest.mark.parametrize("instruction", to_run(), ids=lambda instruction: instruction.name)
def test_the_instruction_runs_as_written(instruction, readers_folder, cache):
    environment = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}",
                   "XDG_CACHE_HOME": str(cache.parent), "MPLBACKEND": "Agg"}
    command = ["bash", "-euo", "pipefail", "-c"] if instruction.language == "bash" else [sys.executable, "-c"]
    process = subprocess.run([*command, instruction.text], cwd=readers_folder, env=environment, capture_output=True,
                             text=True, timeout=1200, preexec_fn=with_default_signals)
    assert process.returncode == 0, process.stderr[-3000:]
    assert "Traceback" not in process.stderr
    for written in re.findall(r"--output-file (\S+)|--out (\S+)", instruction.text):
        assert (readers_folder / (written[0] or written[1])).exists(), written
