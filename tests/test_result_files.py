"""Result files carry their units, in every format, read by the readers their users have (numpy, pandas, pyarrow,
DyMat for the MAT files of Dymola and OpenModelica); ``quadcosim plot`` draws chosen signals from any of them."""

from __future__ import annotations

import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from handmade import assert_clean_failure, cli

from quadcosim.orchestrator import figures
from quadcosim.orchestrator.cli import main
from quadcosim.orchestrator.engine.result import read_result
from quadcosim.orchestrator.experiments import simulate

FORMATS = ["csv", "csv.gz", "parquet", "mat"]


@pytest.fixture(scope="module")
def run(archive):
    return simulate(archive, "fig7-force-k09", stop_time=1.5, progress=False)


@pytest.fixture(scope="module")
def declared(archive, tmp_path_factory) -> dict[str, tuple[str, str]]:
    """Each output's unit and description, as the model descriptions inside the archive declare them."""
    folder = tmp_path_factory.mktemp("unpacked")
    with zipfile.ZipFile(archive) as zf:
        zf.extractall(folder)
    found = {}
    for fmu in (folder / "resources").glob("*.fmu"):
        for v in fmpy.read_model_description(str(fmu)).modelVariables:
            if v.causality == "output":
                unit = v.unit or (v.declaredType.unit if v.declaredType is not None else None) or ""
                found[f"{fmu.stem}.{v.name}"] = (unit, v.description or "")
    return found


def test_a_run_carries_each_columns_unit_and_description_from_the_model_descriptions(run, declared):
    assert run.units == {name: declared[name][0] for name in run.names}
    assert run.descriptions == {name: declared[name][1] for name in run.names}
    assert run.units["plant.x"] == "m" and run.units["estimator.Fx"] == "N"


def test_the_csv_names_each_columns_unit_on_its_second_line(run, declared, tmp_path):
    pd = pytest.importorskip("pandas")
    path = run.write(tmp_path / "run.csv")
    header, units = path.read_text().splitlines()[:2]
    assert units == "# units: " + ",".join(["s", *(declared[n][0] for n in header.split(",")[1:])])
    exact = {"float_precision": "round_trip"} if int(pd.__version__.split(".")[0]) < 3 else {}  # 3.0: the default
    frame = pd.read_csv(path, comment="#", **exact)
    np.testing.assert_array_equal(frame["plant.x"].to_numpy(), run["plant.x"])
    table = np.genfromtxt(path, delimiter=",", names=True, deletechars="")
    np.testing.assert_array_equal(table["estimator.Fx"], run["estimator.Fx"])


def test_the_parquet_schema_holds_each_fields_unit(run, declared, tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    schema = pq.read_schema(run.write(tmp_path / "run.parquet"))
    units = {f.name: (f.metadata or {}).get(b"unit", b"").decode() for f in schema}
    assert units == {"time": "s", **{n: declared[n][0] for n in run.names}}


def test_the_mat_file_reads_in_dymat_as_a_dymola_result(run, declared, tmp_path):
    dymat = pytest.importorskip("DyMat")
    mat = dymat.DyMatFile(str(run.write(tmp_path / "run.mat")))
    assert set(mat.names()) == set(run.names)
    for name in run.names:
        np.testing.assert_array_equal(mat.data(name), run[name])
        unit, description = declared[name]
        assert mat.description(name) == " ".join(filter(None, [description, f"[{unit}]" if unit else ""]))
    np.testing.assert_array_equal(mat.abscissa(2, valuesOnly=True), run.time)


@pytest.mark.parametrize("file_format", FORMATS)
def test_every_format_reads_back_to_the_same_result(run, tmp_path, file_format):
    back = read_result(run.write(tmp_path / f"run.{file_format}"))
    assert back.names == run.names and back.units == run.units and back.complete
    np.testing.assert_array_equal(back.time, run.time)
    np.testing.assert_array_equal(back.data, run.data)


@pytest.mark.parametrize("file_format", FORMATS)
def test_an_incomplete_run_says_so_in_every_format(archive, tmp_path, file_format):
    from quadcosim.orchestrator.engine.errors import SimulationError

    with pytest.raises(SimulationError) as stopped:
        simulate(archive, "fig6-force-k0", stop_time=12.0, overrides={"controller.kxp": -20}, progress=False)
    partial = stopped.value.result
    back = read_result(partial.write(tmp_path / f"partial.{file_format}"))
    assert back.error == partial.error and "divergence" in back.error
    np.testing.assert_array_equal(back.data, partial.data)


def test_run_writes_a_mat_file_from_the_command_line(cache, tmp_path):
    process = cli("run", "fig7-force-k09", "--stop-time", "0.5", "--format", "mat", "--no-figure", "--out", "out",
                  cwd=tmp_path)
    assert process.returncode == 0, process.stderr
    [mat] = (tmp_path / "out").glob("*.mat")
    assert read_result(mat).units["plant.x"] == "m"


def test_plot_draws_the_chosen_signals_a_panel_per_unit(run, tmp_path, monkeypatch, capsys):
    drawn = []
    save = figures._save
    monkeypatch.setattr(figures, "_save", lambda fig, out, **kw: drawn.append(fig) or save(fig, out, **kw))
    csv = run.write(tmp_path / "run.csv")
    assert main(["plot", str(csv), "plant.x", "estimator.F?", "admittance.xr"]) == 0
    assert capsys.readouterr().out.strip() == str(tmp_path / "run-plot.png")
    assert (tmp_path / "run-plot.png").stat().st_size > 10_000
    table = np.genfromtxt(csv, delimiter=",", names=True, deletechars="")  # the file, read independently
    [fig] = drawn
    panels = {ax.get_ylabel(): {line.get_label(): line for line in ax.get_lines()} for ax in fig.axes}
    assert list(panels) == ["[m]", "[N]"]  # in the order the signals ask for them
    assert list(panels["[m]"]) == ["plant.x", "admittance.xr"]
    assert list(panels["[N]"]) == ["estimator.Fx", "estimator.Fy", "estimator.Fz"]
    for lines in panels.values():
        for name, line in lines.items():
            np.testing.assert_array_equal(line.get_ydata(orig=True), table[name])


def test_plot_refuses_a_signal_the_result_lacks_and_a_file_it_cannot_read(run, tmp_path):
    csv = run.write(tmp_path / "run.csv")
    assert_clean_failure(cli("plant", cwd=tmp_path), "invalid choice")
    assert_clean_failure(cli("plot", str(csv), "plant.xx", cwd=tmp_path), "'plant.xx'", "did you mean plant.x")
    assert_clean_failure(cli("plot", str(tmp_path / "missing.csv"), "plant.x", cwd=tmp_path),
                         "cannot read the result file", "missing.csv")
    (tmp_path / "bad.csv").write_text("not,a,result\n1,2\n")
    assert_clean_failure(cli("plot", str(tmp_path / "bad.csv"), "plant.x", cwd=tmp_path),
                         "cannot read the result file", "bad.csv")
    assert not list(Path(tmp_path).glob("*-plot.png"))
