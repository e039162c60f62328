"""The time grid's points are decimal: each the double nearest t0 + k·h in exact arithmetic, written as it reads,
and the very value the FMUs are given."""

from __future__ import annotations

import shutil
from decimal import Decimal
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from handmade import HERE, make_system

from quadcosim import ssp
from quadcosim.fmus.build import build_fmu
from quadcosim.orchestrator import catalogue
from quadcosim.orchestrator.cli import main
from quadcosim.orchestrator.engine.grid import communication_point, communication_points
from quadcosim.orchestrator.experiments import simulate


def nearest(start: str, step: str, k: int) -> float:
    """The double nearest the decimal start + k·step, by exact rational arithmetic (`float(Fraction)` rounds
    correctly)."""
    return float(Fraction(start) + k * Fraction(step))


@pytest.mark.parametrize(("start", "step", "n"), [("0.0", "0.001", 40_000), ("1.5", "0.002", 5_000),
                                                  ("-0.3", "0.0005", 3_000), ("1700000000.1", "0.001", 1_000),
                                                  ("0.0", "0.1", 1_000), ("2.0", "1e-05", 2_000)])
def test_each_point_is_the_double_nearest_its_decimal(start, step, n):
    points = communication_points(float(start), float(step), n)
    expected = np.array([nearest(start, step, k) for k in range(n + 1)])
    np.testing.assert_array_equal(points, expected)
    assert [communication_point(float(start), float(step), k) for k in (0, n // 3, n)] == list(expected[[0, n // 3, n]])
    if start == "0.0" and step == "0.001":
        assert repr(float(points[9])) == "0.009" and repr(float(points[-1])) == "40.0"


def test_a_step_without_a_short_decimal_is_the_plain_product():
    step = 1 / 3  # its shortest decimal has 16 digits: k·m passes 2**53 at once
    np.testing.assert_array_equal(communication_points(0.5, step, 100), 0.5 + step * np.arange(101))


@pytest.mark.slow
@pytest.mark.parametrize("experiment", catalogue.names())
def test_every_experiments_csv_time_reads_as_decimals(experiment, cache, tmp_path, monkeypatch):
    """The time column of the CSV that ``quadcosim run`` writes, as text: k/1000, as a person writes it."""
    native = ["--native"] if shutil.which("cc") else ["--stop-time", "2"]
    monkeypatch.chdir(tmp_path)
    assert main(["--quiet", "run", experiment, *native, "--no-figure", "--out", "out"]) == 0
    [csv] = (tmp_path / "out").glob("*.csv")
    lines = csv.read_text().splitlines()
    times = [line.split(",", 1)[0] for line in lines if not line.startswith(("#", "time"))]
    assert len(times) > 1000
    for k, text in enumerate(times):
        assert Decimal(text) == Decimal(k) / 1000, (k, text)


@pytest.fixture(scope="module")
def clock_human(tmp_path_factory) -> Path:
    return build_fmu(HERE / "fmus_for_tests" / "clock_human.py", tmp_path_factory.mktemp("clock") / "human.fmu")


@pytest.mark.parametrize("start", [0.0, 0.7])
def test_each_fmu_is_given_the_point_the_result_writes(fmu_paths, clock_human, tmp_path, start):
    """The push source outputs the communication point of its last doStep: at point k + 1 it is time[k]."""
    ssd = make_system(tmp_path / "system", fmu_paths, replace={"human": clock_human})
    run = simulate(ssd, str(ssp.DIR / "fig3-regulation.ssv"), start_time=start, stop_time=start + 1.0,
                   progress=False)
    told = run["human.Fx"][1:]
    np.testing.assert_array_equal(told, run.time[:-1])
    np.testing.assert_array_equal(run.time, [nearest(repr(start), "0.001", k) for k in range(len(run))])
