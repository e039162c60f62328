"""The Python API: results as a table, a structured array or a DataFrame; parameters; progress."""

from __future__ import annotations

import io

import numpy as np
import pytest

from orchestrator.master import simulate
from orchestrator.result import COMPILED_CSV, Result, format_csv


@pytest.fixture(scope="module")
def short_run(archive):
    return simulate(archive, "fig6-force-k0", stop_time=1.2, overrides={"plant.m": 2.1}, progress=False)


def test_result_as_table_structured_array_and_dataframe(short_run):
    r = short_run
    assert len(r) == 1201 and r.complete
    assert {"plant.x", "estimator.Fx", "admittance.xr", "controller.T", "human.Fx"} <= set(r.names)
    structured = r.to_structured()
    assert structured.dtype.names[0] == "time"
    np.testing.assert_array_equal(structured["plant.x"], r["plant.x"])
    pd = pytest.importorskip("pandas")
    frame = r.to_dataframe()
    assert isinstance(frame, pd.DataFrame) and list(frame.columns) == ["time", *r.names]
    np.testing.assert_array_equal(frame["estimator.Fx"].to_numpy(), r["estimator.Fx"])


def test_csv_round_trip(short_run, tmp_path):
    path = short_run.write_csv(tmp_path / "run.csv")
    data = np.genfromtxt(path, delimiter=",", names=True, deletechars="")
    np.testing.assert_array_equal(data["plant.y"], short_run["plant.y"])
    np.testing.assert_array_equal(data["time"], short_run.time)


@pytest.mark.parametrize("compiled", [
    pytest.param(True, marks=pytest.mark.skipif(not COMPILED_CSV, reason="the C formatter was not built")), False])
def test_csv_text_is_what_numpy_writes_with_the_same_format(compiled):
    """Each formatter against np.savetxt(fmt="%.17g"): extremes, signed zeros, NaN, infinities."""
    rng = np.random.default_rng(5)
    table = rng.normal(size=(3000, 9)) * 10.0 ** rng.integers(-320, 308, size=(3000, 9))
    table[0] = [0.0, -0.0, np.nan, -np.nan, np.inf, -np.inf, 5e-324, -2.2250738585072014e-308, 1.7976931348623157e308]
    table[1] = [0.1, 1 / 3, 1e16, 1e17, 123456789012345678.0, 1e-5, -1.5, 2.0**-1074, 1.0]
    written = io.BytesIO()
    np.savetxt(written, table, delimiter=",", fmt="%.17g")
    assert bytes(format_csv(table, compiled)) == written.getvalue()
    assert bytes(format_csv(table[:0], compiled)) == b""


def test_csv_of_many_blocks_reads_back_exactly(tmp_path):
    rng = np.random.default_rng(6)
    n = 20_001  # more than two blocks of the formatter
    result = Result(["a", "b"], np.arange(n) * 1e-3, rng.normal(size=(n, 2)), error="stopped")
    lines = result.write_csv(tmp_path / "r.csv").read_text().splitlines()
    assert lines[:2] == ["# incomplete run: stopped", "time,a,b"] and len(lines) == n + 2
    back = np.loadtxt(tmp_path / "r.csv", delimiter=",", skiprows=2)
    np.testing.assert_array_equal(back, np.column_stack([result.time, result.data]))


def test_overrides_reach_the_fmus(archive, short_run):
    default = simulate(archive, "fig6-force-k0", stop_time=1.2, progress=False)
    # the push starts at t = 1 s; a heavier vehicle accelerates less: x ~ F t^2 / (2 m)
    assert 0 < short_run["plant.x"][-1] < default["plant.x"][-1]
    with pytest.raises(KeyError, match="no signal 'plant.w'"):
        short_run["plant.w"]


def test_progress_bar_only_when_asked_or_on_a_terminal(archive, capsys):
    simulate(archive, "fig6-force-k0", stop_time=2.0, progress=True)
    assert "step" in capsys.readouterr().err
    simulate(archive, "fig6-force-k0", stop_time=2.0)  # stderr is not a terminal here
    assert capsys.readouterr().err == ""
