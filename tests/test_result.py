"""Results on disk: complete, or saying that they are not; and what a run computed is never lost."""

from __future__ import annotations

import os
import resource
import shutil
import signal
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from handmade import HERE, assert_clean_failure, cli, make_system

from quadcosim import ssp
from quadcosim.fmus.build import build_fmu
from quadcosim.orchestrator import builds


@pytest.fixture(scope="module")
def signalling_human(tmp_path_factory) -> Path:
    return build_fmu(HERE / "fmus_for_tests" / "signalling_human.py",
                     tmp_path_factory.mktemp("signalling") / "human.fmu")


def _fmus_of(archive: Path, folder: Path) -> dict[str, Path]:
    with zipfile.ZipFile(archive) as zf:
        zf.extractall(folder)
    return {path.stem: path for path in (folder / "resources").glob("*.fmu")}


@pytest.mark.slow
@pytest.mark.parametrize("build", ["pythonfmu", "native"])
@pytest.mark.parametrize("number", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_stops_the_run_and_keeps_the_points_computed(fmu_paths, signalling_human, tmp_path, build,
                                                              number):
    if build == "native":
        if shutil.which("cc") is None:
            pytest.skip("no C compiler for the native build")
        fmu_paths = _fmus_of(builds.ensure_built(native=True), tmp_path / "native")
    ssd = make_system(tmp_path / "system", fmu_paths, replace={"human": signalling_human})
    process = cli("run", str(ssp.DIR / "fig3-regulation.ssv"), "--system", str(ssd), "--set", "human.signal_time=1.2",
                  "--set",
                  f"human.signal={int(number)}", "--out", "out", cwd=tmp_path)
    assert process.returncode == 128 + number
    assert "Traceback" not in process.stderr and "fmi2Fatal" not in process.stderr
    assert process.stderr.strip().splitlines()[-1].startswith(f"quadcosim: interrupted by {number.name} at t = ")
    [csv] = (tmp_path / "out").glob("fig3-regulation--*.csv")  # named after the --set values
    lines = csv.read_text().splitlines()
    assert lines[0].startswith(f"# incomplete run: interrupted by {number.name}")
    times = np.array([float(line.split(",")[0]) for line in lines[3:]])
    np.testing.assert_allclose(times, 1e-3 * np.arange(len(times)), rtol=0, atol=1e-12)
    assert 1.2 <= times[-1] < 3.0  # up to the end of the chunk the signal came in
    assert not list((tmp_path / "out").glob(".*part*"))


def test_two_runs_into_one_folder_each_leave_a_whole_csv(archive, tmp_path):
    # the output interval is not part of a run's name: the two write one file, with 3001 or 1501 rows
    runs = [subprocess.Popen([sys.executable, "-m", "quadcosim", "run", "fig7-force-k09", "--system",
                              str(archive), "--stop-time", "3", "--output-interval", interval, "--out", "out"],
                             cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
            for interval in ("0.001", "0.002")]
    assert [run.wait(timeout=300) for run in runs] == [0, 0]
    [csv] = (tmp_path / "out").glob("*.csv")
    assert csv.name == "fig7-force-k09--stop=3.0,system=quadcopter.csv"
    lines = csv.read_text().splitlines()
    assert len(lines) - 2 in (3001, 1501)  # one run's CSV, whole: not a splice of both
    interval = 3.0 / (len(lines) - 3)
    assert abs(float(lines[-1].split(",")[0]) - 3.0) < 1e-9 and abs(float(lines[3].split(",")[0]) - interval) < 1e-9
    assert not list((tmp_path / "out").glob(".*part*"))


def test_first_runs_started_together_share_one_whole_build(tmp_path):
    environment = {**os.environ, "XDG_CACHE_HOME": str(tmp_path / "cache")}
    runs = [subprocess.Popen([sys.executable, "-m", "quadcosim", "run", "fig7-force-k09", "--stop-time", "0.5",
                              "--out", f"out{i}"], cwd=tmp_path, env=environment, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE) for i in range(2)]
    assert [run.wait(timeout=600) for run in runs] == [0, 0], [run.stderr.read() for run in runs]
    folders = list((tmp_path / "cache" / "quadcosim" / "builds").glob("fmus-*"))
    assert len(folders) == 1  # one build
    archives = list(folders[0].glob("*.ssp"))
    assert len(archives) == 2  # one per vehicle
    for archive in archives:
        with zipfile.ZipFile(archive) as zf:
            assert zf.testzip() is None
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cache", "out0", "out1"]  # nothing else in the folder


def test_a_build_is_judged_by_what_it_was_built_from_not_by_file_times(build_dir, tmp_path):
    out = tmp_path / "build"
    shutil.copytree(build_dir, out)
    archive = builds.ensure_built(out)
    os.utime(archive, (0, 0))  # older than every source
    assert builds.ensure_built(out).stat().st_mtime == 0  # not rebuilt: the same sources
    (out / "built-with-pythonfmu.txt").write_text("other sources\n")
    assert builds.ensure_built(out).stat().st_mtime > 0  # rebuilt


def test_a_full_disk_leaves_no_cut_csv_and_no_empty_figure(archive, tmp_path):
    """RLIMIT_FSIZE stands in for a full disk: writing beyond it fails with EFBIG."""
    (tmp_path / "out").mkdir()
    name = "fig7-force-k09--stop=5.0,system=quadcopter"
    (tmp_path / "out" / f"{name}.csv").write_text("an earlier run's CSV\n")

    def small_files() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (200_000, 200_000))

    process = subprocess.run([sys.executable, "-m", "quadcosim", "run", "fig7-force-k09", "--system",
                              str(archive), "--stop-time", "5", "--out", "out"], cwd=tmp_path,
                             capture_output=True, text=True, timeout=300, preexec_fn=small_files)
    assert_clean_failure(process, "File too large")
    assert (tmp_path / "out" / f"{name}.csv").read_text() == "an earlier run's CSV\n"
    assert not (tmp_path / "out" / f"{name}.png").exists()
    assert not list((tmp_path / "out").glob(".*part*"))


def test_a_diverging_run_replaces_an_earlier_figure_with_its_own(archive, tmp_path):
    out, diverging = tmp_path / "out", ["--set", "controller.kxp=-20"]
    assert cli("run", "fig6-force-k0", "--system", str(archive), *diverging, "--stop-time", "0.5", "--out", "out",
               cwd=tmp_path).returncode == 0  # not diverged yet
    figure = out / "fig6-force-k0--controller.kxp=-20,stop=12.0,system=quadcopter.png"
    figure.write_bytes((out / "fig6-force-k0--controller.kxp=-20,stop=0.5,system=quadcopter.png").read_bytes())
    earlier = figure.read_bytes()  # an earlier figure under the name of the run to come
    process = cli("run", "fig6-force-k0", "--system", str(archive), *diverging, "--stop-time", "12", "--out", "out",
                  cwd=tmp_path)
    assert_clean_failure(process, "divergence")
    assert figure.read_bytes() != earlier


@pytest.mark.parametrize("case", ["--out is a file", "--out is read-only", "the CSV is a folder"])
def test_outputs_that_cannot_be_written_are_one_line_errors(archive, tmp_path, case):
    out = tmp_path / "out"
    if case == "--out is a file":
        out.write_text("")
    elif case == "--out is read-only":
        out.mkdir()
        out.chmod(0o500)
        if os.access(out, os.W_OK):  # root writes into it anyway, but not into /proc
            out = Path("/proc/quadcosim-results")
    else:
        (out / "fig7-force-k09--stop=0.5,system=quadcopter.csv").mkdir(parents=True)
    process = cli("run", "fig7-force-k09", "--system", str(archive), "--stop-time", "0.5", "--out", str(out),
                  cwd=tmp_path)
    assert_clean_failure(process, str(out.name), "cannot write or read")
    assert "[Errno" not in process.stderr  # the path and the reason, in words
    if case == "--out is a file":
        assert "a file stands where a folder is wanted" in process.stderr
