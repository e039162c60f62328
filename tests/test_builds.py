"""Builds are reused while what they are made from is unchanged, and shared by the environments that agree on it."""

from __future__ import annotations

import os
import shutil
import site
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from handmade import with_default_signals

from quadcosim.fmus import FMUS
from quadcosim.orchestrator import builds
from quadcosim.orchestrator.cli import main

needs_cc = pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler for the native build")


def _ages(folder: Path) -> dict[str, float]:
    return {path.name: path.stat().st_mtime for path in folder.glob("*.fmu")}


def _aged(folder: Path) -> Path:
    """``folder`` with every FMU dated 1970: a rebuilt one is newer."""
    for fmu in folder.glob("*.fmu"):
        os.utime(fmu, (0, 0))
    return folder


@needs_cc
def test_a_native_build_of_unchanged_sources_is_reused_and_a_changed_value_rebuilds_it(native_build_dir, tmp_path):
    out = _aged(Path(shutil.copytree(native_build_dir, tmp_path / "native")))
    assert builds.up_to_date(out, native=True, host_only=True)
    builds.build_native_system(out, host_only=True)
    assert set(_ages(out).values()) == {0}
    assert not builds.up_to_date(out, native=True, overrides={"admittance.Kx": "0.5"}, host_only=True)
    builds.build_native_system(out, {"admittance.Kx": "0.5"}, host_only=True)
    assert len(_ages(out)) == len(FMUS) and 0 not in _ages(out).values()
    assert builds.up_to_date(out, native=True, overrides={"admittance.Kx": 0.5}, host_only=True)
    assert not builds.up_to_date(out, native=True, host_only=True)


@needs_cc
def test_a_second_build_from_the_command_line_reuses_the_first_and_says_so(native_build_dir, tmp_path, monkeypatch,
                                                                          capsys):
    from quadcosim.fmus.native import build as native

    monkeypatch.setattr(native, "WIN64_COMPILER", "no-such-mingw-gcc")  # the host's platform is all it can build
    monkeypatch.setattr(native, "zig_cc", lambda: None)
    out = _aged(Path(shutil.copytree(native_build_dir, tmp_path / "native")))
    started = time.perf_counter()
    assert main(["build", "--native", "--out", str(out)]) == 0
    seconds = time.perf_counter() - started
    assert f"quadcosim: {out} was built from these sources already: nothing rebuilt" in capsys.readouterr().err
    assert set(_ages(out).values()) == {0}, f"rebuilt in {seconds:.1f} s"


def test_a_changed_source_is_a_new_folder_of_the_cache(cache, monkeypatch, tmp_path):
    before = builds.cached_build()
    changed = tmp_path / "ssp"
    shutil.copytree(builds.ssp.DIR, changed)
    (changed / "fig3-regulation.ssv").write_text((changed / "fig3-regulation.ssv").read_text() + "\n")
    monkeypatch.setattr(builds.ssp, "DIR", changed)
    assert builds.cached_build().parent == before.parent and builds.cached_build() != before


def test_the_cache_keeps_the_most_recently_used_builds(cache):
    root = builds.cached_build().parent
    old = []
    for k in range(builds.KEPT_BUILDS):
        folder = root / f"fmus-old{k}"
        folder.mkdir()
        (folder / "built-with-pythonfmu.txt").write_text("older sources\n")
        os.utime(folder / "built-with-pythonfmu.txt", (1000 + k, 1000 + k))
        old.append(folder)
    gone = len(list(root.glob("*/built-with-*.txt"))) - builds.KEPT_BUILDS  # the session's builds are newer
    builds.ensure_built(progress=False)
    kept = {p.parent.name for p in root.glob("*/built-with-*.txt")}
    assert len(kept) == builds.KEPT_BUILDS and builds.cached_build().name in kept
    assert [folder.exists() for folder in old] == [False] * gone + [True] * (len(old) - gone)  # the oldest go


def _second_environment(tmp_path: Path) -> Path:
    """A new virtual environment that imports this one's packages (a line of its ``.pth``): another interpreter
    path and other site folders, the same Python and pythonfmu."""
    folder = tmp_path / "second-env"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(folder)], check=True, timeout=120)
    python = folder / "bin" / "python"
    ours = [p for p in site.getsitepackages() if os.path.isdir(p)]
    theirs = subprocess.run([python, "-c", "import site; print(site.getsitepackages()[0])"], check=True,
                            capture_output=True, text=True, timeout=60).stdout.strip()
    Path(theirs, "first-env.pth").write_text("".join(f"import site; site.addsitedir({p!r})\n" for p in ours))
    return python


@pytest.mark.slow
@needs_cc
@pytest.mark.parametrize("kind", ["pythonfmu", "native"])
def test_a_second_environment_runs_from_the_first_ones_build(cache, tmp_path, kind):
    python = _second_environment(tmp_path)
    code = textwrap.dedent("""
        import sys
        from quadcosim.orchestrator.builds import cached_build
        print(sys.prefix, cached_build(native=sys.argv[1] == "native"))
    """)
    prefixes = {}
    for interpreter in (sys.executable, python):
        prefix, folder = subprocess.run([interpreter, "-c", code, kind], check=True, capture_output=True, text=True,
                                        timeout=120).stdout.split()
        prefixes[prefix] = folder
    assert len(prefixes) == 2 and len(set(prefixes.values())) == 1, prefixes
    run = subprocess.run([python, "-m", "quadcosim", "run", "fig7-force-k09", "--stop-time", "1", "--no-figure",
                          "--out", str(tmp_path / "results"), *(["--native"] if kind == "native" else [])],
                         capture_output=True, text=True, timeout=300, preexec_fn=with_default_signals,
                         env={**os.environ, "XDG_CACHE_HOME": str(cache.parent)})
    assert run.returncode == 0, run.stderr
    assert "building" not in run.stderr
    assert len(list((tmp_path / "results").glob("*.csv"))) == 1
