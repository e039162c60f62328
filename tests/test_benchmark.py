"""The benchmark runs and prints its figures (it is never a timed assertion)."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from quadcosim.orchestrator.engine.stepping import DEFAULT_LOOP

BENCH = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_cosim.py"


@pytest.mark.slow
def test_benchmark_runs_briefly_and_prints_its_figures(cache):
    """Everything but the other engines, which the next test runs (both on the session's builds, in ``cache``)."""
    process = subprocess.run([sys.executable, str(BENCH), "--stop-time", "0.2", "--repeat", "1", "--no-engines"],
                             capture_output=True, text=True, timeout=600)
    assert process.returncode == 0, process.stderr
    out = process.stdout
    headings = ["orchestrator, pythonfmu SSP, python loop", "monolithic reference (loop)",
                "quadcosim run, whole process, pythonfmu", "where the time goes, pythonfmu SSP", "master",
                "how cost grows"]
    if shutil.which("cc"):
        headings += ["orchestrator, native SSP, python loop", "where the time goes, native SSP"]
    if DEFAULT_LOOP == "compiled":
        headings += ["orchestrator, pythonfmu SSP, compiled loop", "the plain-Python master loop against"]
    for heading in headings:
        assert heading in out
    assert "     0.5" in out  # the finest step of the sweep
    assert "other engines" not in out


@pytest.mark.slow
def test_benchmark_runs_the_other_engines_alone(cache):
    process = subprocess.run([sys.executable, str(BENCH), "--engines-only", "--stop-time", "0.2", "--repeat", "1"],
                             capture_output=True, text=True, timeout=600)
    assert process.returncode == 0, process.stderr
    assert "other engines" in process.stdout and "quadcosim, ordered" in process.stdout
    assert "monolithic reference" not in process.stdout
    if shutil.which("cc") and "ecos: not measured" not in process.stdout:
        assert "floor of the pythonfmu archive in ecos" in process.stdout


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("cc") is None, reason="the native FMUs and the thread host need a C compiler")
def test_memory_benchmark_runs_briefly_and_prints_its_figures(cache):
    process = subprocess.run([sys.executable, str(BENCH.with_name("bench_memory.py")), "--cycles", "3",
                              "--threads", "20"], capture_output=True, text=True, timeout=600)
    assert process.returncode == 0, process.stderr
    lines = process.stdout.splitlines()
    assert [line.split()[0] for line in lines if "pythonfmu" in line] == ["plant", "estimator", "human", "plant"]
    assert "left behind by one host thread" in process.stdout
