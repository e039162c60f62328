"""The Python API: results as a table, a structured array or a DataFrame; parameters; progress."""

from __future__ import annotations

import math
import struct
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from quadcosim.orchestrator.engine.errors import ConfigurationError
from quadcosim.orchestrator.engine.result import COMPILED_CSV, Result, format_csv
from quadcosim.orchestrator.experiments import simulate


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


def test_an_experiments_csv_holds_each_recorded_value_as_repr_writes_it(short_run, tmp_path):
    """Every value in repr's digits, which read back to the bit."""
    path = short_run.write_csv(tmp_path / "run.csv")
    lines = path.read_text().splitlines()
    assert lines[0].split(",") == ["time", *short_run.names]
    assert lines[1].startswith("# units: s,")
    table = np.column_stack([short_run.time, short_run.data])
    for line, values in zip(lines[2:], table.tolist(), strict=True):
        assert line.split(",") == list(map(repr, values))
    data = np.genfromtxt(path, delimiter=",", names=True, deletechars="")
    np.testing.assert_array_equal(data["plant.y"], short_run["plant.y"])


#: The boundary cases of shortest-digit formatting: signed zeros, NaN, infinities, the extremes, every power of
#: two (every binade's lower edge, where the gap below is half the gap above) and of ten, values whose shortest
#: form has 17 digits, and decimals near the doubles' range ends.
BOUNDARY_VALUES = ([0.0, -0.0, math.nan, -math.nan, math.inf, -math.inf, 5e-324, 1e-323, 2.2250738585072009e-308,
                    2.2250738585072014e-308, 1.7976931348623157e308, 0.1, 0.3, 1 / 3, 2 / 3, 1e16, 1e17, 1e23,
                    9007199254740993.0, 123456789012345678.0, 5.0e-324 * 12345, 0.009000000000000001, 1e-5, -1.5]
                   + [2.0 ** e for e in range(-1074, 1024)] + [10.0 ** e for e in range(-323, 309)]
                   + [float(f"{m}e{e}") for m in ("1.2345678901234567", "9.999999999999999", "2.718281828459045")
                      for e in range(-320, 306, 5)])
CSV_WRITERS = [pytest.param(True, marks=pytest.mark.skipif(not COMPILED_CSV, reason="the C formatter was not built")),
               False]


def _fields(values: np.ndarray, compiled: bool) -> list[str]:
    """Each value as the CSV writer writes it, in a table of 8 columns."""
    text = bytes(format_csv(values.reshape(-1, 8), compiled)).decode()
    return [field for line in text.splitlines() for field in line.split(",")]


@pytest.mark.parametrize("compiled", CSV_WRITERS)
def test_the_csv_writers_write_each_boundary_value_as_repr_does_and_it_reads_back_to_the_bit(compiled):
    values = np.array(BOUNDARY_VALUES + [-v for v in BOUNDARY_VALUES])
    values = np.concatenate([values, np.zeros(-len(values) % 8)])
    for field, value in zip(_fields(values, compiled), values.tolist()):
        assert field == repr(value), (field, value)
        assert math.isnan(value) or struct.pack("<d", float(field)) == struct.pack("<d", value)
    assert bytes(format_csv(values[:0].reshape(0, 8), compiled)) == b""


@pytest.mark.skipif(not COMPILED_CSV, reason="the C formatter was not built")
@pytest.mark.parametrize("millions", [1, pytest.param(10, marks=pytest.mark.slow)])
def test_the_c_writer_writes_millions_of_random_doubles_as_repr_does(millions):
    """Random bit patterns cover every exponent alike: subnormals, huge and tiny values, all as often."""
    rng = np.random.default_rng(46 + millions)
    for _ in range(millions):
        values = rng.integers(0, 2 ** 64, size=1_000_000, dtype=np.uint64).view(np.float64)
        assert _fields(values, compiled=True) == list(map(repr, values.tolist()))


def test_the_powers_of_ten_of_the_c_writer_are_those_the_generator_computes_from_exact_integers():
    """The generator checks its floor-logarithm formulas against exact integer comparisons as it writes."""
    from quadcosim.orchestrator.engine import generate_powers_of_ten

    assert generate_powers_of_ten.HEADER.read_text() == generate_powers_of_ten.header_text()


def test_the_two_csv_writers_write_the_same_text_whatever_the_locale():
    """Under a locale whose decimal point is a comma, the C writer still writes points, as Python's does."""
    script = textwrap.dedent("""
        import locale, sys
        import numpy as np
        from quadcosim.orchestrator.engine.result import COMPILED_CSV, format_csv
        try:
            locale.setlocale(locale.LC_ALL, "de_DE.UTF-8")
        except locale.Error:
            sys.exit(3)
        assert locale.localeconv()["decimal_point"] == ","
        table = np.random.default_rng(7).normal(size=(500, 7)) * 1e3
        python = format_csv(table, compiled=False)
        assert not COMPILED_CSV or bytes(format_csv(table, compiled=True)) == python
        assert python.count(b",") == 500 * 6 and b"." in python
    """)
    process = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    if process.returncode == 3:
        pytest.skip("no de_DE.UTF-8 locale here (Debian: apt install locales; localedef -i de_DE -f UTF-8 "
                    "de_DE.UTF-8)")
    assert process.returncode == 0, process.stderr


def test_csv_of_many_blocks_reads_back_exactly(tmp_path):
    rng = np.random.default_rng(6)
    n = 20_001  # more than two blocks of the formatter
    result = Result(["a", "b"], np.arange(n) * 1e-3, rng.normal(size=(n, 2)), error="stopped")
    lines = result.write_csv(tmp_path / "r.csv").read_text().splitlines()
    assert lines[:3] == ["# incomplete run: stopped", "time,a,b", "# units: s,,"] and len(lines) == n + 3
    back = np.loadtxt(tmp_path / "r.csv", delimiter=",", skiprows=3)
    np.testing.assert_array_equal(back, np.column_stack([result.time, result.data]))


def test_overrides_reach_the_fmus(archive, short_run):
    default = simulate(archive, "fig6-force-k0", stop_time=1.2, progress=False)
    # the push starts at t = 1 s; a heavier vehicle accelerates less: x ~ F t^2 / (2 m)
    assert 0 < short_run["plant.x"][-1] < default["plant.x"][-1]
    with pytest.raises(KeyError, match="no signal 'plant.w'"):
        short_run["plant.w"]


@pytest.mark.slow
def test_an_experiments_name_runs_in_the_cached_build(cache, archive, native_archive):
    """Differential: simulate(NAME) is the run of that experiment in the archive the cache holds."""
    by_name = simulate("fig7-force-k09", stop_time=0.5, progress=False)
    np.testing.assert_array_equal(by_name.data, simulate(archive, "fig7-force-k09", stop_time=0.5,
                                                         progress=False).data)
    native = simulate("fig7-force-k09", stop_time=0.5, progress=False, native=True)
    np.testing.assert_array_equal(native.data, simulate(native_archive, "fig7-force-k09", stop_time=0.5,
                                                        progress=False).data)
    with pytest.raises(ConfigurationError, match="runs that experiment: give a parameter_set with an archive"):
        simulate("fig7-force-k09", parameter_set="fig6-force-k0")
    with pytest.raises(ConfigurationError, match="unknown vehicle 'flying'"):
        simulate("fig7-force-k09", plant="flying")
    with pytest.raises(ConfigurationError, match="native and plant choose the built archive"):
        simulate(archive, native=True)


def test_progress_bar_only_when_asked_or_on_a_terminal(archive, capsys):
    simulate(archive, "fig6-force-k0", stop_time=2.0, progress=True)
    assert "s simulated" in capsys.readouterr().err
    simulate(archive, "fig6-force-k0", stop_time=2.0)  # stderr is not a terminal here, and the run is short
    assert capsys.readouterr().err == ""


def test_off_a_terminal_a_long_run_prints_a_line_now_and_then(archive, capsys, monkeypatch):
    from quadcosim.orchestrator.engine import progress

    monkeypatch.setattr(progress, "PROGRESS_LINE_SECONDS", 0.0)  # a line at every chunk of 1000 steps
    simulate(archive, "fig6-force-k0", stop_time=3.0, label="fig6 ")
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 4  # after 1000, 2000, 3000 and 3001 points
    assert lines[0].startswith("quadcosim: fig6: 1 of 3 s simulated, 33 % after ")
    assert lines[-1].startswith("quadcosim: fig6: 3 of 3 s simulated, 100 %")
    simulate(archive, "fig6-force-k0", stop_time=3.0, progress=False)
    assert capsys.readouterr().err == ""


def test_a_build_says_in_a_line_that_it_builds_and_where(tmp_path, capsys, monkeypatch):
    """The first run waits for a build: a line before it says so (the build itself is stood in for here)."""
    from quadcosim.orchestrator import builds

    def write_archives(out, fmus, native):
        for path in builds._products(out, native):
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(b"")

    monkeypatch.setattr(builds, "build_fmus", lambda out, names: {})
    monkeypatch.setattr(builds, "_write_archives", write_archives)
    builds.ensure_built(tmp_path / "cache")
    assert capsys.readouterr().err == (f"quadcosim: building the pythonfmu FMUs and their archives into "
                                       f"{tmp_path / 'cache'}, once for these sources\n")
    builds.ensure_built(tmp_path / "cache")  # built: nothing to say
    builds.ensure_built(tmp_path / "quiet", progress=False)
    assert capsys.readouterr().err == ""


def test_describe_lists_every_variable_as_the_model_descriptions_declare_it(archive, tmp_path):
    import json
    import zipfile

    from fmpy import read_model_description

    process = subprocess.run([sys.executable, "-m", "quadcosim", "describe", "--system", str(archive),
                              "--format", "json"], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert process.returncode == 0, process.stderr
    described = json.loads(process.stdout)
    with zipfile.ZipFile(archive) as zf:
        zf.extractall(tmp_path / "unpacked")
    for component, entry in described.items():
        md = read_model_description(str(tmp_path / "unpacked" / "resources" / f"{component}.fmu"))
        declared = {v.name for v in md.modelVariables if v.causality in ("parameter", "input", "output")}
        assert {v["name"] for v in entry["variables"]} == declared
    mass = next(v for v in described["plant"]["variables"] if v["name"] == "m")
    assert mass == {"name": "m", "causality": "parameter", "type": "Real", "unit": "kg", "start": 2.0, "min": 0.0,
                    "max": None, "variability": "fixed", "description": "Vehicle mass m (must be > 0)"}
    mode = next(v for v in described["admittance"]["variables"] if v["name"] == "switch_mode")
    assert (mode["type"], mode["min"], mode["max"]) == ("Integer", 0, 2)
    text = subprocess.run([sys.executable, "-m", "quadcosim", "describe", "controller", "--system",
                           str(archive)], capture_output=True, text=True, timeout=120, cwd=tmp_path).stdout
    assert text.startswith("controller (Controller)") and "kxp" in text and "plant" not in text.split("\n")[0]
    plant = subprocess.run([sys.executable, "-m", "quadcosim", "describe", "plant", "--system", str(archive)],
                           capture_output=True, text=True, timeout=120, cwd=tmp_path).stdout
    mass_line = next(line for line in plant.splitlines() if line.split()[0] == "m")
    # FMI's inclusive min, named as such, beside the FMU's stricter rule: no ">= 0.0" next to "must be > 0"
    assert "min 0.0" in mass_line and "(must be > 0)" in mass_line and ">=" not in mass_line


def test_a_reader_that_stops_early_ends_describe_quietly(archive, tmp_path):
    """stdout's reader is gone before describe writes (as with ``| head``): no error message, SIGPIPE's status."""
    process = subprocess.Popen([sys.executable, "-m", "quadcosim", "describe", "--system", str(archive)],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=tmp_path)
    process.stdout.close()
    error = process.stderr.read()
    assert process.wait(timeout=120) == 141
    assert error == b""


def test_unknown_names_get_the_closest_ones(archive):
    with pytest.raises(ConfigurationError, match=r"component admittance has no parameter 'K'; did you mean "
                                                 r"Kx, Ky, Kz\? \('quadcosim describe admittance'"):  # declared order
        simulate(archive, "fig7-force-k09", stop_time=0.01, overrides={"admittance.K": 2})
    with pytest.raises(ConfigurationError, match="unknown component 'admitance' .*did you mean admittance\\?"):
        simulate(archive, "fig7-force-k09", stop_time=0.01, overrides={"admitance.Kx": 2})


def _under_a_terminal(args: list[str], cwd) -> str:
    """Run the CLI with stdout and stderr on a pseudo-terminal; return what it wrote there."""
    import fcntl
    import os
    import pty
    import struct
    import termios

    main_fd, terminal = pty.openpty()
    fcntl.ioctl(terminal, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 120, 0, 0))  # rows, columns, as a terminal has
    process = subprocess.Popen([sys.executable, "-m", "quadcosim", *args], stdout=terminal, stderr=terminal,
                               cwd=cwd)
    os.close(terminal)
    chunks = []
    while True:
        try:
            chunk = os.read(main_fd, 4096)
        except OSError:  # the terminal closed: the process is done
            break
        if not chunk:
            break
        chunks.append(chunk)
    process.wait(timeout=120)
    os.close(main_fd)
    assert process.returncode == 0
    return b"".join(chunks).decode("utf-8", "replace")


def test_progress_on_a_terminal_shows_simulated_time_speed_and_time_left_and_quiet_hides_it(archive, tmp_path):
    run = ["run", "fig7-force-k09", "--system", str(archive), "--stop-time", "10", "--out", "out"]
    shown = _under_a_terminal(run, tmp_path)
    assert "fig7-force-k09" in shown and "/10.0 s simulated" in shown and "× real time" in shown
    assert "<" in shown  # tqdm's [elapsed<remaining]
    assert "s simulated" not in _under_a_terminal(["--quiet", *run], tmp_path)
    assert "building FMUs" in _under_a_terminal(["build", "--out", "built"], tmp_path)
    assert "building FMUs" not in _under_a_terminal(["--quiet", "build", "--out", "built"], tmp_path)


@pytest.mark.parametrize("file_format", ["csv", "csv.gz", "parquet"])
def test_output_interval_outputs_and_format_of_a_run(archive, tmp_path, file_format):
    if file_format == "parquet":
        pytest.importorskip("pyarrow")
    from quadcosim.orchestrator.engine.options import RunOptions
    from quadcosim.orchestrator.experiments import Setting, run_experiment

    options = RunOptions(stop_time=2.0, progress=False, output_interval=0.01, outputs=["plant.*", "estimator.F?"],
                         file_format=file_format)
    result, (written, _) = run_experiment("fig7-force-k09", Setting(options, system=archive), tmp_path)
    assert written == tmp_path / f"fig7-force-k09--stop=2.0,system=quadcopter.{file_format}"
    if file_format == "parquet":
        import pandas as pd
        table = pd.read_parquet(written)
        names, time, x = list(table.columns), table["time"].to_numpy(), table["plant.x"].to_numpy()
    else:
        table = np.genfromtxt(written, delimiter=",", names=True, deletechars="")
        names, time, x = list(table.dtype.names), table["time"], table["plant.x"]
    assert len(time) == 201  # 0, 0.01, ... 2.0: every 10th of 2001 points
    np.testing.assert_array_equal(time, result.time[::10])
    np.testing.assert_array_equal(x, result["plant.x"][::10])
    plant = [n for n in result.names if n.startswith("plant.")]
    assert names == ["time", *plant, "estimator.Fx", "estimator.Fy", "estimator.Fz"]


def test_output_interval_off_the_step_and_unknown_outputs_are_refused(archive, tmp_path):
    from quadcosim.orchestrator.engine.options import RunOptions
    from quadcosim.orchestrator.experiments import Setting, run_experiment

    off_the_step = RunOptions(stop_time=0.1, step_size=1e-3, output_interval=0.0015)
    with pytest.raises(ConfigurationError, match="output interval 0.0015 is refused: it must be a whole number"):
        run_experiment("fig7-force-k09", Setting(off_the_step, system=archive), tmp_path)
    with pytest.raises(ConfigurationError, match="no output matches 'plant.xx'; did you mean"):
        run_experiment("fig7-force-k09", Setting(RunOptions(stop_time=0.1, outputs=["plant.xx"]), system=archive),
                       tmp_path)


def test_tab_completion_finds_the_api_before_it_is_imported():
    """dir(quadcosim) is what an interpreter completes from: the lazily imported names are in it."""
    import ast
    import subprocess
    import sys

    listed = subprocess.run([sys.executable, "-c", "import quadcosim, sys; print(dir(quadcosim)); "
                             "print('quadcosim.orchestrator' in sys.modules)"], capture_output=True, text=True,
                            check=True).stdout.splitlines()
    assert {"simulate", "sweep", "Result", "RunOptions", "SimulationError"} <= set(ast.literal_eval(listed[0]))
    assert listed[1] == "False"  # listing them imported nothing


def test_everything_installs_under_the_one_name_quadcosim(tmp_path):
    script = (
        "import importlib.metadata, importlib.util, quadcosim\n"
        "assert [importlib.util.find_spec(name) for name in ('fmus', 'orchestrator', 'ssp')] == [None] * 3\n"
        "files = importlib.metadata.files('quadcosim')\n"
        "tops = {f.parts[0] for f in files if f.parts[0] != '..' and not f.parts[0].endswith('.dist-info')\n"
        "        and not f.parts[0].startswith(('__editable__', '__pycache__'))}\n"
        "print(sorted(tops), quadcosim.simulate.__module__)\n")
    process = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert process.returncode == 0, process.stderr
    tops, module = process.stdout.rsplit(maxsplit=1)
    assert tops in ("['quadcosim']", "[]")  # an editable install records no package files, only its finder
    assert module == "quadcosim.orchestrator.experiments"


def test_the_package_imports_from_the_repository_root_too(archive):
    root = Path(__file__).resolve().parents[1]
    script = ("import quadcosim, sys\n"
              "r = quadcosim.simulate(sys.argv[1], 'fig7-force-k09', stop_time=0.01, progress=False)\n"
              "print(len(r))\n")
    process = subprocess.run([sys.executable, "-c", script, str(archive)], capture_output=True, text=True,
                             timeout=60, cwd=root)
    assert process.returncode == 0, process.stderr
    assert process.stdout.split() == ["11"]
