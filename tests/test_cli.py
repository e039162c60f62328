"""The command line: bad input gets a clear, one-line error that names the thing; nothing computed is lost."""

from __future__ import annotations

import re
import shutil
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest
from handmade import LOOPS_BUILT, assert_clean_failure, cli

from quadcosim.orchestrator import catalogue
from quadcosim.orchestrator.cli import main
from quadcosim.orchestrator.engine.errors import ConfigurationError, SimulationError
from quadcosim.orchestrator.engine.stepping import DEFAULT_LOOP
from quadcosim.orchestrator.experiments import simulate


def test_unknown_experiment(archive, tmp_path):
    assert_clean_failure(cli("run", "fig9-nothing", "--system", str(archive), cwd=tmp_path),
                         "unknown experiment 'fig9-nothing'", "fig6-force-k0")


def test_a_misspelt_experiment_gets_the_closest_names(archive, tmp_path):
    assert_clean_failure(cli("run", "fig7-forc-k09", "--system", str(archive), cwd=tmp_path),
                         "unknown experiment 'fig7-forc-k09'; did you mean fig7-force-k09")


@pytest.mark.parametrize("command", [["run"], ["run", "--native"], ["sweep", "--vary", "admittance.Kx=0,1"],
                                     ["sweep", "--pythonfmu", "--vary", "admittance.Kx=0,1"]])
def test_a_misspelt_experiment_is_refused_before_any_build(command, tmp_path, monkeypatch):
    """With an empty cache, the name is checked first: no build of a minute ends in 'unknown experiment'.
    (`build --container` checks its names first too: test_container.py.)"""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "empty-cache"))
    process = cli(command[0], "fig7-force-k9", *command[1:], cwd=tmp_path)
    assert_clean_failure(process, "unknown experiment 'fig7-force-k9'; did you mean fig7-force-k09")
    assert "building" not in process.stderr
    assert not any((tmp_path / "empty-cache").rglob("*.fmu"))


def test_a_bad_boolean_is_refused_with_the_values_a_boolean_takes(archive, tmp_path):
    assert_clean_failure(cli("run", "fig7-force-k09", "--system", str(archive), "--set", "admittance.bypass=yes",
                             cwd=tmp_path), "admittance.bypass = 'yes' is not a Boolean: true, false, 1 or 0")


@pytest.mark.parametrize("where", ["before the command", "after it"])
def test_quiet_is_taken_before_or_after_the_command(where, capsys):
    assert main(["--quiet", "list"] if where == "before the command" else ["list", "--quiet"]) == 0
    assert "fig7-force-k09" in capsys.readouterr().out


def test_unknown_component_and_parameter(archive, tmp_path):
    assert_clean_failure(cli("run", "fig6-force-k0", "--system", str(archive), "--set", "drone.m=2",
                             cwd=tmp_path), "unknown component 'drone'")
    assert_clean_failure(cli("run", "fig6-force-k0", "--system", str(archive), "--set", "plant.mass=2",
                             cwd=tmp_path), "component plant has no parameter 'mass'")
    assert_clean_failure(cli("run", "fig6-force-k0", "--system", str(archive), "--set", "plant.seed=x",
                             cwd=tmp_path), "plant.seed = 'x'")


@pytest.mark.parametrize("assignment, fragment", [
    ("plant.seed=inf", "parameter plant.seed = 'inf' is not an Integer from -2147483648 to 2147483647"),
    ("plant.seed=4294967296", "plant.seed = '4294967296' is not an Integer"),
    ("trajectory.mode=0.5", "trajectory.mode = '0.5' is not an Integer"),
])
def test_integers_out_of_range_or_not_whole_are_refused(archive, tmp_path, assignment, fragment):
    assert_clean_failure(cli("run", "fig6-force-k0", "--system", str(archive), "--set", assignment, cwd=tmp_path),
                         fragment)


def test_refused_parameter_shows_the_fmus_message(archive, tmp_path):
    process = cli("run", "fig6-force-k0", "--system", str(archive), "--set", "plant.m=-2", cwd=tmp_path)
    # the FMU's reason first, then where it was found: at initialisation, not as a failed read
    assert_clean_failure(process, "component plant, at initialisation: parameter m = -2.0 is refused: it must be "
                         "> 0 (fmi2GetReal at t = 0 s returned fmi2Error)")
    assert len(process.stderr.strip().splitlines()) == 1  # the FMU's message is in the error, not repeated


@pytest.mark.parametrize("args, fragment", [
    (["--step", "0"], "step size 0.0 is refused"),
    (["--step", "-0.001"], "step size -0.001 is refused"),
    (["--stop-time", "0"], "stop time 0.0 is refused"),
    (["--stop-time", "-1"], "stop time -1.0 is refused"),
    (["--stop-time", "0.0005"], "stop time 0.0005 is refused: it is less than one step (0.001 s) after the start"),
    (["--step", "1e9"], "stop time 20.0 is refused: it is less than one step (1000000000.0 s)"),
    (["--step", "1e-12"], "the run would record 20000000000001 points of 68 signals"),
    (["--stop-time", "nan"], "stop time nan is refused"),
])
def test_bad_step_or_stop_time(archive, tmp_path, args, fragment):
    assert_clean_failure(cli("run", "fig6-force-k0", "--system", str(archive), *args, cwd=tmp_path), fragment)


def test_a_stop_time_off_the_step_grid_ends_at_the_last_point_before_it_with_a_warning(archive, tmp_path):
    process = cli("run", "fig7-force-k09", "--system", str(archive), "--stop-time", "1.0005", "--out", "out",
                  cwd=tmp_path)
    assert process.returncode == 0
    assert process.stderr.strip() == ("quadcosim: warning: stop time 1.0005 is not a whole number of steps of "
                                      "0.001 s after the start: the run ends at t = 1.0")
    last = (tmp_path / "out" / "fig7-force-k09--stop=1.0005,system=quadcopter.csv").read_text().splitlines()[-1]
    assert float(last.split(",")[0]) == 1.0


@pytest.mark.parametrize("assignment, fragment", [
    ("plant.seed=inf", "plant.seed = 'inf' is not an Integer"),
    ("trajectory.mode=0.5", "trajectory.mode = '0.5' is not an Integer"),
    ("plant.mass=2", "component plant has no parameter 'mass'"),
])
def test_native_build_with_a_bad_set_is_a_one_line_error(tmp_path, assignment, fragment):
    assert_clean_failure(cli("build", "--native", "--out", "native", "--set", assignment, cwd=tmp_path), fragment)


def test_divergence_stops_the_run_and_keeps_what_was_computed(archive, tmp_path):
    process = cli("run", "fig6-force-k0", "--system", str(archive), "--set", "controller.kxp=-20",
                  "--stop-time", "12", "--out", "out", cwd=tmp_path)
    assert_clean_failure(process, "divergence: plant.", "exceeds the bound 1e+06")
    lines = (tmp_path / "out" / "fig6-force-k0--controller.kxp=-20,stop=12.0,system=quadcopter.csv").read_text() \
        .splitlines()
    assert lines[0].startswith("# incomplete run: divergence")
    assert lines[1].startswith("time,")
    last_time = float(lines[-1].split(",")[0])
    assert 1.0 < last_time < 12.0 and len(lines) - 3 == round(last_time / 1e-3) + 1


@pytest.mark.parametrize("loop", LOOPS_BUILT)
def test_divergence_in_either_loop_keeps_every_point_up_to_the_first_one_out_of_bounds(archive, loop):
    with pytest.raises(SimulationError) as error:
        simulate(archive, "fig6-force-k0", stop_time=12.0, overrides={"controller.kxp": -20}, progress=False,
                 loop=loop)
    result = error.value.result
    assert "divergence: plant." in str(error.value)
    assert np.abs(result.data[:-1]).max() <= 1e6 and np.abs(result.data[-1]).max() > 1e6
    np.testing.assert_array_equal(result.time, np.arange(len(result)) / 1000)  # the decimal k/1000


def test_unknown_loop_is_refused(archive):
    with pytest.raises(ConfigurationError, match="unknown loop 'fast'; the loops are compiled, python"):
        simulate(archive, "fig6-force-k0", stop_time=0.1, loop="fast")


def test_unknown_algorithm_is_refused_before_anything_is_loaded(archive, tmp_path):
    with pytest.raises(ConfigurationError, match="unknown algorithm 'gauss-seidel'; the algorithms are ordered, "
                                                 "jacobi"):
        simulate(tmp_path / "no-such.ssp", "fig6-force-k0", algorithm="gauss-seidel")
    process = cli("run", "fig6-force-k0", "--system", str(archive), "--algorithm", "gauss-seidel", cwd=tmp_path)
    assert process.returncode == 2 and "Traceback" not in process.stderr
    assert "argument --algorithm: invalid choice: 'gauss-seidel' (choose from" in process.stderr


def test_version_says_which_loop_runs(capsys):
    with pytest.raises(SystemExit) as leaving:
        main(["--version"])
    assert leaving.value.code == 0
    assert f"master loop: {DEFAULT_LOOP}" in capsys.readouterr().out


def test_the_command_line_prints_warnings_to_the_user_in_one_line_and_no_librarys_deprecations(monkeypatch,
                                                                                                capsys):
    def listing_that_warns():
        warnings.warn("a library's notice to its programmers", DeprecationWarning, stacklevel=1)
        warnings.warn("stop time 1.5 is not a whole number of steps", UserWarning, stacklevel=1)
        return {}
    monkeypatch.setattr(catalogue, "experiments", listing_that_warns)
    with warnings.catch_warnings():
        warnings.simplefilter("always")  # as a user's PYTHONWARNINGS=always would
        assert main(["list"]) == 0
    error = capsys.readouterr().err
    assert "quadcosim: warning: stop time 1.5 is not a whole number of steps\n" in error
    assert "quadcosim: warning: a library's" not in error


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler for the native build")
def test_native_build_says_which_platforms_it_built_for(tmp_path, monkeypatch, capsys):
    from quadcosim.fmus.native import build as native

    assert main(["build", "--native", "--out", str(tmp_path / "all")]) == 0
    line = capsys.readouterr().err.strip()
    named = re.findall(r"(linux64|win64|darwin64) \(", line.split("; none for")[0])
    with zipfile.ZipFile(tmp_path / "all" / "plant.fmu") as zf:
        folders = sorted({n.split("/")[1] for n in zf.namelist() if n.startswith("binaries/")})
    assert named[0] == "linux64" and sorted(named) == folders
    monkeypatch.setattr(native, "WIN64_COMPILER", "no-such-mingw-gcc")
    monkeypatch.setattr(native, "zig_cc", lambda: None)
    assert main(["build", "--native", "--out", str(tmp_path / "linux")]) == 0
    assert capsys.readouterr().err.strip() == (
        "quadcosim: FMI 2.0 binaries for linux64 (cc); none for win64 (neither no-such-mingw-gcc nor zig is "
        "installed), darwin64 (zig is not installed): pip install ziglang for zig's C compiler (the extra [cross] of "
        "quadcosim)")
    with zipfile.ZipFile(tmp_path / "linux" / "plant.fmu") as zf:
        assert {n.split("/")[1] for n in zf.namelist() if n.startswith("binaries/")} == {"linux64"}


def test_set_on_a_build_needs_native(tmp_path):
    assert_clean_failure(cli("build", "--out", "b", "--set", "plant.m=2", cwd=tmp_path),
                         "--set applies to native builds only: add --native")


def test_native_build_without_a_compiler_says_so_in_one_line(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("PATH", str(tmp_path / "no-compiler-here"))
    assert main(["build", "--native", "--out", str(tmp_path / "native")]) == 1
    error = capsys.readouterr().err.strip().splitlines()
    assert len(error) == 1 and error[0].startswith("quadcosim: error: native FMUs are compiled with a C compiler")
    assert "'cc' is not on PATH" in error[0] and "apt install gcc" in error[0]


@pytest.mark.slow
def test_a_changed_run_is_written_beside_the_published_one_not_over_it(cache, archive, tmp_path):
    """Every change of what runs names the run: the values set, the step, the stop time, the native FMUs, the
    vehicle, the system."""
    assert cli("run", "fig7-force-k09", "--out", "out", cwd=tmp_path).returncode == 0
    published = (tmp_path / "out" / "fig7-force-k09.csv").read_bytes()
    for changed, name in [
            (["--set", "admittance.Kx=2", "--step", "0.002"], "fig7-force-k09--admittance.Kx=2,step=0.002"),
            (["--stop-time", "0.5"], "fig7-force-k09--stop=0.5"),
            (["--stop-time", "0.5", "--plant", "nonlinear"], "fig7-force-k09--stop=0.5,plant=nonlinear"),
            (["--stop-time", "0.5", "--system", str(archive)], "fig7-force-k09--stop=0.5,system=quadcopter"),
            *([(["--stop-time", "0.5", "--native"], "fig7-force-k09--stop=0.5,native")]
              if shutil.which("cc") else [])]:  # the native FMUs are built with a C compiler
        run = cli("run", "fig7-force-k09", "--out", "out", *changed, cwd=tmp_path)
        assert run.returncode == 0, run.stderr
        assert run.stdout.split() == [str(Path("out") / f"{name}.csv"), str(Path("out") / f"{name}.png")]
    assert (tmp_path / "out" / "fig7-force-k09.csv").read_bytes() == published


def test_run_writes_csv_and_figure_and_is_quiet(archive, tmp_path):
    process = cli("run", "fig7-force-k09", "--system", str(archive), "--stop-time", "1.5", "--out", "out",
                  cwd=tmp_path)
    assert process.returncode == 0, process.stderr
    assert process.stderr == ""  # no progress bar when not on a terminal
    name = "fig7-force-k09--stop=1.5,system=quadcopter"
    header = (tmp_path / "out" / f"{name}.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "time" and {"plant.x", "estimator.Fx", "admittance.xr"} <= set(header)
    assert (tmp_path / "out" / f"{name}.png").stat().st_size > 10_000


def test_list_names_every_experiment(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in out] == ["fig3-regulation", "fig4-spiral", "fig6-force-k0",
                                                 "fig7-force-k09", "fig8-circle-force"]
