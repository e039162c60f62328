"""Bad input gets a clear, one-line error that names the thing; nothing computed is lost."""

from __future__ import annotations

import io
import os
import re
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import warnings
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest
from fmpy import read_model_description
from lxml import etree

from quadcosim import ssp
from quadcosim.fmus import COMPONENTS
from quadcosim.fmus.build import build_fmu
from quadcosim.fmus.declarations import INTERFACES
from quadcosim.fmus.model_description import model_description
from quadcosim.orchestrator import builds, catalogue
from quadcosim.orchestrator.cli import main
from quadcosim.orchestrator.engine.errors import ConfigurationError, SimulationError
from quadcosim.orchestrator.engine.options import LOOPS
from quadcosim.orchestrator.engine.stepping import DEFAULT_LOOP
from quadcosim.orchestrator.engine.structure import NS, StructureError, extract_archive, write_ssd
from quadcosim.orchestrator.engine.system import UnitWarning
from quadcosim.orchestrator.experiments import simulate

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


def cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "quadcosim", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=300)


def assert_clean_failure(process: subprocess.CompletedProcess, *fragments: str) -> None:
    assert process.returncode != 0
    assert "Traceback" not in process.stderr
    last = process.stderr.strip().splitlines()[-1]
    assert last.startswith("quadcosim: error: ")
    for fragment in fragments:
        assert fragment in process.stderr, process.stderr


# -- the command line -------------------------------------------------------------------

def test_unknown_experiment(archive, tmp_path):
    assert_clean_failure(cli("run", "fig9-nothing", "--system", str(archive), cwd=tmp_path),
                         "unknown experiment 'fig9-nothing'", "fig6-force-k0")


def test_a_misspelt_experiment_gets_the_closest_names(archive, tmp_path):
    assert_clean_failure(cli("run", "fig7-forc-k09", "--system", str(archive), cwd=tmp_path),
                         "unknown experiment 'fig7-forc-k09'; did you mean fig7-force-k09")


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
    assert 1.0 < last_time < 12.0 and len(lines) - 2 == round(last_time / 1e-3) + 1


@pytest.mark.parametrize("loop", LOOPS_BUILT)
def test_divergence_in_either_loop_keeps_every_point_up_to_the_first_one_out_of_bounds(archive, loop):
    with pytest.raises(SimulationError) as error:
        simulate(archive, "fig6-force-k0", stop_time=12.0, overrides={"controller.kxp": -20}, progress=False,
                 loop=loop)
    result = error.value.result
    assert "divergence: plant." in str(error.value)
    assert np.abs(result.data[:-1]).max() <= 1e6 and np.abs(result.data[-1]).max() > 1e6
    np.testing.assert_array_equal(result.time, 1e-3 * np.arange(len(result)))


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
        "installed), darwin64 (zig is not installed): pip install 'quadcosim[cross]' for zig's C compiler")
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


# -- the system structure ----------------------------------------------------------------------

def test_malformed_ssd(fmu_paths, tmp_path):
    broken = make_system(tmp_path / "a", fmu_paths, SSD_TEXT[: len(SSD_TEXT) // 2])
    with pytest.raises(StructureError, match="malformed SSD"):
        simulate(broken, stop_time=1.0)
    invalid = make_system(tmp_path / "b", fmu_paths, SSD_TEXT.replace('version="1.0" name="quadcopter"',
                                                                      'name="quadcopter"'))
    with pytest.raises(StructureError, match="malformed SSD .*line 2.*version"):
        simulate(invalid, stop_time=1.0)


def test_malformed_ssv(archive, tmp_path):
    bad = tmp_path / "bad.ssv"
    bad.write_text((ssp.DIR / "fig6-force-k0.ssv").read_text().replace("<ssv:Real value=\"3.0\"/>",
                                                                      "<ssv:Real val=\"3.0\"/>"))
    with pytest.raises(StructureError, match="malformed SSV .*bad.ssv"):
        simulate(archive, bad)
    assert main(["run", str(bad), "--system", str(archive)]) == 1


def test_connection_to_a_missing_connector(fmu_paths, tmp_path):
    ssd = make_system(tmp_path / "a", fmu_paths, SSD_TEXT.replace('endConnector="psir"',
                                                                  'endConnector="psi_ref"'))
    with pytest.raises(StructureError, match=r"trajectory.psid -> controller.psi_ref: component controller "
                                             r"has no connector 'psi_ref'"):
        simulate(ssd, stop_time=1.0)
    renamed = SSD_TEXT.replace('endConnector="psir"', 'endConnector="psi_ref"').replace(
        'name="psir"', 'name="psi_ref"')
    ssd = make_system(tmp_path / "b", fmu_paths, renamed)
    with pytest.raises(StructureError, match="connector 'psi_ref' is not a variable of its FMU"):
        simulate(ssd, stop_time=1.0)


def test_unit_mismatch_on_a_connection(fmu_paths, tmp_path):
    text = SSD_TEXT.replace('<ssd:Connector name="psir" kind="input" description="Yaw reference psi_r">\n'
                            '            <ssc:Real unit="rad"/>',
                            '<ssd:Connector name="psir" kind="input" description="Yaw reference psi_r">\n'
                            '            <ssc:Real unit="m"/>')
    assert text != SSD_TEXT
    ssd = make_system(tmp_path / "a", fmu_paths, text)
    with pytest.raises(StructureError, match=r"unit mismatch on connection trajectory.psid -> controller.psir: "
                                             r"rad -> m"):
        simulate(ssd, stop_time=1.0)


def test_every_connector_mismatch_is_reported_at_once(fmu_paths, tmp_path):
    renamed = SSD_TEXT.replace('name="psir"', 'name="psi_ref"').replace('endConnector="psir"',
                                                                        'endConnector="psi_ref"')
    renamed = renamed.replace('name="T" kind="output"', 'name="thrust" kind="output"').replace(
        'startConnector="T"', 'startConnector="thrust"')
    ssd = make_system(tmp_path / "a", fmu_paths, renamed)
    with pytest.raises(StructureError) as error:
        simulate(ssd, stop_time=0.01)
    assert "connector 'psi_ref' is not a variable" in str(error.value)
    assert "connector 'thrust' is not a variable" in str(error.value)
    assert "; did you mean " in str(error.value)


def test_the_swapping_pages_stock_pythonfmu_push_source_swaps_in_for_the_human(archive, tmp_path):
    """docs/swapping.md's example, as written there: built with stock pythonfmu (no units, no shim)."""
    text = (Path(__file__).parents[1] / "docs" / "swapping.md").read_text()
    source = re.search(r"Save this as\n`push_source.py`:\n\n```python\n(.*?)```", text, re.S).group(1)
    (tmp_path / "push_source.py").write_text(source)
    subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", "push_source.py"], cwd=tmp_path, check=True,
                   capture_output=True)
    with zipfile.ZipFile(archive) as zf:
        zf.extractall(tmp_path / "my")
    shutil.copy(tmp_path / "PushSource.fmu", tmp_path / "my" / "resources" / "human.fmu")
    eight = "human.Fx, human.Fy, human.Fz, human.amplitude_x, human.amplitude_y, human.amplitude_z, human.t_start, " \
            "human.t_end: the SSD's units are assumed"
    with pytest.warns(UnitWarning, match=re.escape(f"declare no unit for {eight}")):
        swapped = simulate(tmp_path / "my" / "SystemStructure.ssd", "fig7-force-k09", stop_time=3.0, progress=False)
    built_in = simulate(archive, "fig7-force-k09", stop_time=3.0, progress=False)
    assert swapped.names == built_in.names
    np.testing.assert_array_equal(swapped.data, built_in.data)
    assert np.abs(swapped["human.Fx"]).max() > 0  # the push did happen


def test_duplicate_component_names_are_refused(fmu_paths, tmp_path):
    ssd = make_system(tmp_path / "a", fmu_paths, SSD_TEXT.replace('<ssd:Component name="human"',
                                                                  '<ssd:Component name="plant"'))
    with pytest.raises(StructureError, match="two components are named 'plant'"):
        simulate(ssd, stop_time=1.0)


def test_an_input_connected_twice_is_refused(fmu_paths, tmp_path):
    first = '<ssd:Connection startElement="trajectory" startConnector="xd" endElement="admittance" endConnector="xd"/>'
    second = '<ssd:Connection startElement="trajectory" startConnector="yd" endElement="admittance" endConnector="xd"/>'
    ssd = make_system(tmp_path / "a", fmu_paths, SSD_TEXT.replace(first, first + "\n      " + second))
    with pytest.raises(StructureError, match=r"input admittance.xd is connected twice: trajectory.xd -> "
                                             r"admittance.xd and trajectory.yd -> admittance.xd"):
        simulate(ssd, stop_time=1.0)


def test_units_are_checked_against_the_fmus_where_the_ssd_declares_none(fmu_paths, tmp_path):
    text = re.sub(r'<ssc:Real unit="[^"]*"/>', "<ssc:Real/>", SSD_TEXT).replace(
        'startElement="trajectory" startConnector="xd" endElement="admittance"',
        'startElement="human" startConnector="Fx" endElement="admittance"')
    ssd = make_system(tmp_path / "a", fmu_paths, text)
    with pytest.raises(StructureError, match=r"unit mismatch on connection human.Fx -> admittance.xd: the FMUs "
                                             r"declare N -> m"):
        simulate(ssd, stop_time=1.0)


def test_an_archive_component_outside_the_archive_needs_a_flag(fmu_paths, tmp_path):
    archive = tmp_path / "outside.ssp"
    text = SSD_TEXT.replace('source="resources/human.fmu"', f'source="{fmu_paths["human"]}"')
    with zipfile.ZipFile(archive, "w") as zf:
        zf.writestr("SystemStructure.ssd", text)
        for name, path in fmu_paths.items():
            if name != "human":
                zf.write(path, f"resources/{name}.fmu")
    with pytest.raises(StructureError, match="component human: its source .*human.fmu is outside the archive; "
                                             "pass --allow-external-fmus"):
        simulate(archive, stop_time=0.01)
    assert len(simulate(archive, stop_time=0.01, allow_external_fmus=True)) == 11


def test_an_archive_that_would_unpack_to_far_more_than_its_size_is_refused(tmp_path):
    bomb = tmp_path / "bomb.ssp"
    with zipfile.ZipFile(bomb, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("SystemStructure.ssd", SSD_TEXT)
        zf.writestr("resources/zeros.bin", bytes(64 << 20))
    with pytest.raises(StructureError, match="bomb.ssp would unpack to 64.0 MiB from 0.1 MiB"):
        simulate(bomb, stop_time=0.01)


@pytest.mark.parametrize("case, fragment", [
    ("not a zip", "component human: FMU human.fmu is not a zip file"),
    ("no model description", "human.fmu cannot be loaded"),
    ("no binary", "human.fmu cannot be loaded"),
])
def test_a_broken_fmu_is_a_one_line_error(fmu_paths, tmp_path, case, fragment):
    broken = tmp_path / "human.fmu"
    if case == "not a zip":
        broken.write_text("not an FMU")
    else:
        with zipfile.ZipFile(fmu_paths["human"]) as source, zipfile.ZipFile(broken, "w") as zf:
            for entry in source.infolist():
                drop = "modelDescription.xml" if case == "no model description" else "binaries/"
                if not entry.filename.startswith(drop):
                    zf.writestr(entry, source.read(entry))
    ssd = make_system(tmp_path / "system", fmu_paths, replace={"human": broken})
    assert_clean_failure(cli("run", str(ssp.DIR / "fig3-regulation.ssv"), "--system", str(ssd), "--stop-time",
                             "0.1", cwd=tmp_path), fragment)


def test_algebraic_loop_names_its_components(fmu_paths, tmp_path):
    text = SSD_TEXT.replace('startElement="estimator" startConnector="Fx" endElement="admittance"',
                            'startElement="controller" startConnector="T" endElement="admittance"')
    ssd = make_system(tmp_path / "a", fmu_paths, text)
    with pytest.raises(StructureError, match="algebraic loop: .* components admittance, controller "):
        simulate(ssd, stop_time=1.0)


def test_a_self_loop_names_its_component_alone(fmu_paths, tmp_path):
    """admittance.Fx_applied -> admittance.Fx: the controller downstream of it is no part of the loop."""
    text = SSD_TEXT.replace('startElement="estimator" startConnector="Fx" endElement="admittance"',
                            'startElement="admittance" startConnector="Fx_applied" endElement="admittance"')
    ssd = make_system(tmp_path / "a", fmu_paths, text)
    with pytest.raises(StructureError, match="algebraic loop: .* of component admittance depend on its own inputs"):
        simulate(ssd, stop_time=1.0)


def test_fmu_missing_from_the_archive(fmu_paths, tmp_path):
    archive = tmp_path / "partial.ssp"
    with zipfile.ZipFile(archive, "w") as zf:
        zf.writestr("SystemStructure.ssd", SSD_TEXT)
        for name, path in fmu_paths.items():
            if name != "controller":
                zf.write(path, f"resources/{name}.fmu")
    with pytest.raises(StructureError, match="component controller: FMU .*controller.fmu is missing"):
        simulate(archive, stop_time=1.0)


@pytest.mark.parametrize("entry", ["../escaped.txt", "resources/../../escaped.txt", "/tmp/quadcosim-escaped.txt"])
def test_archive_entries_that_escape_are_refused_before_extraction(tmp_path, entry):
    archive = tmp_path / "evil.ssp"
    with zipfile.ZipFile(archive, "w") as zf:
        zf.writestr("SystemStructure.ssd", SSD_TEXT)
        zf.writestr("resources/harmless.txt", "x")
        zf.writestr(entry, "escaped")
    destination = tmp_path / "unpacked" / "here"
    destination.mkdir(parents=True)
    with pytest.raises(StructureError, match="escapes the archive"):
        extract_archive(archive, destination)
    assert list(destination.iterdir()) == []
    assert not (tmp_path / "unpacked" / "escaped.txt").exists()
    assert not Path("/tmp/quadcosim-escaped.txt").exists()


def test_bad_step_and_stop_time_in_the_api(archive):
    with pytest.raises(ConfigurationError, match="step size 0 is refused"):
        simulate(archive, "fig6-force-k0", step_size=0)
    with pytest.raises(ConfigurationError, match="stop time 0.0 is refused"):
        simulate(archive, "fig6-force-k0", stop_time=0.0)


# -- results on disk: complete, or saying that they are not ----------------------------------------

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
    times = np.array([float(line.split(",")[0]) for line in lines[2:]])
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
    assert len(lines) - 1 in (3001, 1501)  # one run's CSV, whole: not a splice of both
    interval = 3.0 / (len(lines) - 2)
    assert abs(float(lines[-1].split(",")[0]) - 3.0) < 1e-9 and abs(float(lines[2].split(",")[0]) - interval) < 1e-9
    assert not list((tmp_path / "out").glob(".*part*"))


def test_first_runs_started_together_share_one_whole_build(tmp_path):
    environment = {**os.environ, "XDG_CACHE_HOME": str(tmp_path / "cache")}
    runs = [subprocess.Popen([sys.executable, "-m", "quadcosim", "run", "fig7-force-k09", "--stop-time", "0.5",
                              "--out", f"out{i}"], cwd=tmp_path, env=environment, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE) for i in range(2)]
    assert [run.wait(timeout=600) for run in runs] == [0, 0], [run.stderr.read() for run in runs]
    archives = list((tmp_path / "cache" / "quadcosim" / "fmus").glob("*.ssp"))
    assert len(archives) == 2  # one per vehicle
    for archive in archives:
        with zipfile.ZipFile(archive) as zf:
            assert zf.testzip() is None
    assert not (tmp_path / "build").exists()  # nothing in the working folder


def test_a_build_is_judged_by_what_it_was_built_from_not_by_file_times(build_dir, tmp_path):
    out = tmp_path / "build"
    shutil.copytree(build_dir, out)
    archive = builds.ensure_built(out)
    os.utime(archive, (0, 0))  # older than every source
    assert builds.ensure_built(out).stat().st_mtime == 0  # not rebuilt: the same sources
    (out / "built-with.txt").write_text("other sources\n")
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


# -- an FMU that fails mid-run, swapped in for the human ----------------------------------------

# 1.0 s is the first point of the loop's second chunk of 1000 points.
@pytest.mark.parametrize("loop", LOOPS_BUILT)
@pytest.mark.parametrize("fail_time", [0.5, 1.0])
def test_fmu_error_mid_run_names_component_time_status_and_keeps_results(fmu_paths, tmp_path, fail_time, loop):
    faulty = build_fmu(HERE / "fmus_for_tests" / "faulty_human.py", tmp_path / "faulty" / "human.fmu")
    ssd = make_system(tmp_path / "system", fmu_paths, replace={"human": faulty})
    messages = []
    with pytest.raises(SimulationError) as error:
        simulate(ssd, stop_time=fail_time + 0.5, overrides={"human.fail_time": fail_time},
                 log=lambda c, s, m: messages.append((c, m)), loop=loop)
    text = str(error.value)
    assert f"component human: fmi2DoStep at t = {fail_time:g} s returned fmi2Error: simulated failure" in text
    assert ("human", f"simulated failure at t = {fail_time!r}") in messages
    result = error.value.result
    assert not result.complete and result.error == text
    # t = 0 … fail_time were computed
    np.testing.assert_array_equal(result.time, 1e-3 * np.arange(round(fail_time / 1e-3) + 1))
    assert np.isfinite(result.data).all()


# -- what an SSD binds and declares is checked as an SSV is ---------------------------------------------------

KX_BINDING = '<ssv:Parameter name="Kx">\n                    <ssv:Real value="0.9"/>'


def _edited_archive_ssd(archive: Path, folder: Path, old: str, new: str, count: int = 1) -> Path:
    """The archive unpacked into ``folder``, its SystemStructure.ssd with ``old`` replaced by ``new``."""
    with zipfile.ZipFile(archive) as zf:
        zf.extractall(folder)
    ssd = folder / "SystemStructure.ssd"
    text = ssd.read_text()
    assert old in text, old
    ssd.write_text(text.replace(old, new, count))
    return ssd


@pytest.mark.parametrize("new, fragment", [
    ('<ssv:Parameter name="Kx">\n                    <ssv:Real value="abc"/>', "parameter Kx = 'abc' is not a number"),
    ('<ssv:Parameter name="Kx">\n                    <ssv:Real value=""/>', "parameter Kx = '' is not a number"),
    ('<ssv:Parameter name="Kx">\n                    <ssv:Boolean value="true"/>',
     "parameter admittance.Kx = True is a Boolean, and the parameter is Real"),
    ('<ssv:Parameter name="track_desired_motion">\n                    <ssv:Boolean value="yes"/>',
     "parameter track_desired_motion = 'yes' is not true, false, 1 or 0"),
    (f'{KX_BINDING}\n                  </ssv:Parameter>\n                  {KX_BINDING}',
     "parameter Kx is given twice"),
])
def test_inline_bindings_are_checked_as_an_ssv_is(native_archive, tmp_path, new, fragment):
    """The SSD's own binding of fig. 7 (named so) is run, as an SSP tool would read it."""
    ssd = _edited_archive_ssd(native_archive, tmp_path / "unpacked", KX_BINDING, new)
    assert_clean_failure(cli("run", "fig7-force-k09", "--system", str(ssd), "--stop-time", "0.1", cwd=tmp_path),
                         fragment)


def test_a_connector_of_another_type_than_its_variable_is_refused(native_archive, tmp_path):
    mass = '<ssd:Connector name="m" kind="parameter" description="Vehicle mass m (must be &gt; 0)">\n            '
    ssd = _edited_archive_ssd(native_archive, tmp_path / "unpacked", mass + '<ssc:Real unit="kg"/>',
                              mass + "<ssc:Boolean/>")
    assert_clean_failure(cli("run", "fig7-force-k09", "--system", str(ssd), "--stop-time", "0.1", cwd=tmp_path),
                         "connector m (parameter, Boolean, None) does not match the FMU's variable (parameter, Real, "
                         "kg)")


def test_a_binding_source_outside_the_archive_is_refused_as_an_fmu_there_is(native_archive, tmp_path):
    outside = tmp_path / "elsewhere.ssv"
    shutil.copy(ssp.DIR / "fig7-force-k09.ssv", outside)
    folder = tmp_path / "unpacked"
    _edited_archive_ssd(native_archive, folder, "<ssd:ParameterBinding>\n            <ssd:ParameterValues>",
                        f'<ssd:ParameterBinding source="{outside}">\n            <ssd:ParameterValues>')
    text = (folder / "SystemStructure.ssd").read_text()
    start = text.index(f'<ssd:ParameterBinding source="{outside}">')
    end = text.index("</ssd:ParameterBinding>", start)
    (folder / "SystemStructure.ssd").write_text(text[:start] + f'<ssd:ParameterBinding source="{outside}">'
                                               + text[end:])
    archive = shutil.make_archive(str(tmp_path / "hostile"), "zip", folder)
    hostile = Path(archive).rename(tmp_path / "hostile.ssp")
    assert_clean_failure(cli("run", "fig7-force-k09", "--system", str(hostile), "--stop-time", "0.1", cwd=tmp_path),
                         f"its source {outside} is outside the archive")


@pytest.mark.parametrize("old, new, fragment", [
    ('stepSize="0.001"', 'stepSize="0"', "communication step 0.0 is refused: it must be > 0"),
    ('stepSize="0.001"', 'stepSize="fast"', "stepSize 'fast' is not a number"),
])
def test_an_ssds_step_of_zero_or_no_number_is_refused_not_replaced(native_archive, tmp_path, old, new, fragment):
    ssd = _edited_archive_ssd(native_archive, tmp_path / "unpacked", old, new)
    assert_clean_failure(cli("run", "fig7-force-k09", "--system", str(ssd), "--stop-time", "0.1", cwd=tmp_path),
                         fragment)


def test_an_ssvs_stop_time_of_zero_is_refused_not_replaced(native_archive, tmp_path):
    ssv = tmp_path / "zero.ssv"
    ssv.write_text((ssp.DIR / "fig7-force-k09.ssv").read_text().replace('stopTime="20"', 'stopTime="0"'))
    assert_clean_failure(cli("run", str(ssv), "--system", str(native_archive), cwd=tmp_path),
                         "stop time 0.0 is refused: it must be after the start time 0.0")


@pytest.mark.parametrize("args, fragment", [
    (["--bound", "nan"], "bound nan is refused: it must be finite and > 0"),
    (["--bound", "-1"], "bound -1.0 is refused: it must be finite and > 0"),
    (["--step", "5e-324"], "step size 5e-324 is refused: from 0.0 to 20.0 s it makes inf steps"),
])
def test_run_options_that_no_run_could_honour_are_refused_in_one_line(native_archive, tmp_path, args, fragment):
    assert_clean_failure(cli("run", "fig7-force-k09", "--system", str(native_archive), *args, cwd=tmp_path),
                         fragment)


def _hostile_archive(archive: Path, folder: Path, human: bytes) -> Path:
    """A copy of ``archive`` whose human.fmu is ``human``."""
    hostile = folder / "hostile.ssp"
    with zipfile.ZipFile(archive) as source, zipfile.ZipFile(hostile, "w", zipfile.ZIP_DEFLATED) as zf:
        for entry in source.infolist():
            zf.writestr(entry, human if entry.filename == "resources/human.fmu" else source.read(entry))
    return hostile


def _bomb() -> bytes:
    """An FMU whose model description unpacks to 30 MiB from about 30 kB."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("modelDescription.xml", b"<fmiModelDescription>" + b" " * (30 * 2**20))
    return buffer.getvalue()


@pytest.mark.parametrize("human, refusal", [
    (_bomb, r"component human: FMU human\.fmu would unpack to 30\.0 MiB from 0\.0 MiB: more than 1024 MiB or 200 "
            r"times its size is refused"),
    (lambda: b"not a zip", r"component human: FMU human\.fmu is not a zip file"),
])
def test_every_entry_point_refuses_the_same_hostile_archive_in_the_same_line(native_archive, tmp_path, monkeypatch,
                                                                             capsys, human, refusal):
    """run, describe and sweep on the command line, paper (given the archive as its build) and the API."""
    from quadcosim.orchestrator import experiments

    hostile = _hostile_archive(native_archive, tmp_path, human())
    lines = {}
    for command in (["run", "fig7-force-k09", "--out", "out"], ["describe"],
                    ["sweep", "fig7-force-k09", "--seeds", "2", "--out", "out"]):
        process = cli(*command, "--system", str(hostile), cwd=tmp_path)
        assert process.returncode == 1 and "Traceback" not in process.stderr, process.stderr
        lines[command[0]] = process.stderr.strip().splitlines()[-1]
    monkeypatch.setattr(experiments, "ensure_built", lambda **_: hostile)
    monkeypatch.chdir(tmp_path)
    assert main(["paper", "--out", "paper"]) == 1
    lines["paper"] = capsys.readouterr().err.strip().splitlines()[-1]
    with pytest.raises(StructureError) as error:
        simulate(hostile, "fig7-force-k09")
    lines["api"] = f"quadcosim: error: {error.value}"
    for entry, line in lines.items():
        assert re.fullmatch(f"quadcosim: error: {refusal}", line), (entry, line)


def test_a_system_of_other_names_writes_a_quoted_header_and_skips_the_figure_with_a_line(fmu_paths, tmp_path):
    """Components named "vehicle" and "tra,jectory" (legal in an SSD): the CSV's header quotes the name with a
    comma, as RFC 4180 says, and the figure, which draws the components of Fig. 2 by name, is left out in a line."""
    import csv

    text = SSD_TEXT.replace('"plant"', '"vehicle"').replace('"trajectory"', '"tra,jectory"')
    ssd = make_system(tmp_path / "renamed", fmu_paths, text)  # the sources keep their file names
    process = cli("run", str(ssp.DIR / "fig6-force-k0.ssv"), "--system", str(ssd), "--stop-time", "2", "--out", "out",
                  cwd=tmp_path)
    assert process.returncode == 0 and "Traceback" not in process.stderr, process.stderr
    assert "quadcosim: warning: no figure: it draws the components of Fig. 2 by their names" in process.stderr
    [written] = process.stdout.split()
    with open(tmp_path / written, newline="") as file:
        header = next(csv.reader(file))
    assert "tra,jectory.xd" in header and "vehicle.x" in header and len(header) == len(set(header))


def test_a_swapped_fmu_with_an_integer_output_runs_and_says_it_is_not_recorded(archive, tmp_path):
    """docs/swapping.md's push source with one more output, an Integer: the master reads Real outputs alone (it
    read every output with fmi2GetReal), and says which it leaves out."""
    text = (Path(__file__).parents[1] / "docs" / "swapping.md").read_text()
    source = re.search(r"Save this as\n`push_source.py`:\n\n```python\n(.*?)```", text, re.S).group(1)
    source = source.replace("from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real",
                            "from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real")
    source = source.replace("        for name in (\"Fx\", \"Fy\", \"Fz\"):",
                            "        self.pushes = 0\n        self.register_variable(Integer(\"pushes\", "
                            "causality=Fmi2Causality.output, variability=Fmi2Variability.discrete))\n"
                            "        for name in (\"Fx\", \"Fy\", \"Fz\"):")
    # a module and class of their own: a process keeps the first module of a name (the swapping page's test's)
    source = source.replace("class PushSource(", "class PushCounter(")
    (tmp_path / "push_counter.py").write_text(source)
    subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", "push_counter.py"], cwd=tmp_path, check=True,
                   capture_output=True)
    with zipfile.ZipFile(archive) as zf:
        zf.extractall(tmp_path / "my")
    shutil.copy(tmp_path / "PushCounter.fmu", tmp_path / "my" / "resources" / "human.fmu")
    with pytest.warns(UserWarning, match=r"the outputs human\.pushes are not Real: the master neither records nor "
                                         "exchanges them"):
        swapped = simulate(tmp_path / "my" / "SystemStructure.ssd", "fig7-force-k09", stop_time=2.0, progress=False)
    assert "human.pushes" not in swapped.names and np.abs(swapped["human.Fx"]).max() > 0


def test_the_memory_check_counts_the_record_twice_against_the_address_space_limit(monkeypatch):
    """The file and the figure take about as much again as the record; under ``ulimit -v`` that limit counts."""
    from quadcosim.orchestrator.engine import system as master

    points, signals = 1_000_000, 99  # a record of 0.8 GB
    record = points * (signals + 1) * 8
    monkeypatch.setattr(master.resource, "getrlimit", lambda _: (int(1.5 * record), master.resource.RLIM_INFINITY))
    with pytest.raises(ConfigurationError, match=r"need 1\.49 GiB, more than the 1\.12 GiB this process may use"):
        master.check_memory(points, signals)
    monkeypatch.setattr(master.resource, "getrlimit", lambda _: (3 * record, master.resource.RLIM_INFINITY))
    master.check_memory(points, signals)  # twice the record fits


def test_an_archive_from_elsewhere_with_pythonfmu_fmus_is_run_with_a_line_that_says_so(archive, native_archive,
                                                                                       tmp_path):
    """Its FMUs run the Python they carry: a run says so in one line, unless quadcosim built the archive here."""
    from quadcosim.orchestrator.engine.loading import TrustWarning

    received = tmp_path / "received.ssp"
    shutil.copy(archive, received)
    with pytest.warns(TrustWarning, match=r"received\.ssp was not built by quadcosim here, and its FMUs "
                                          r"trajectory, human, admittance, controller, plant, estimator are pythonfmu"):
        simulate(received, "fig7-force-k09", stop_time=0.01, progress=False)
    shutil.copy(native_archive, received)  # native FMUs: machine code, which the README's warning covers
    with warnings.catch_warnings():
        warnings.simplefilter("error", TrustWarning)
        simulate(received, "fig7-force-k09", stop_time=0.01, progress=False)
        simulate(archive, "fig7-force-k09", stop_time=0.01, progress=False)  # built here


def test_what_a_killed_process_left_in_the_temporary_folder_is_removed_by_the_next(archive, tmp_path, monkeypatch):
    """SIGKILL removes nothing: the unpacked FMUs (and a sweep worker's archive) of a process that is gone are
    removed when the next process makes its own; a running process's are left alone."""
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    gone = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    dead = int(gone.stdout)
    left = [tmp_path / f"quadcosim-fmu-{dead}-abc", tmp_path / f"quadcosim-sweep-{dead}-def"]
    for folder in left:
        (folder / "binaries").mkdir(parents=True)
    running = tmp_path / f"quadcosim-fmu-{os.getppid()}-ghi"
    running.mkdir()
    simulate(archive, "fig7-force-k09", stop_time=0.01, progress=False)
    from quadcosim.atomic import scratch_folder

    scratch_folder("quadcosim-sweep")
    assert not any(folder.exists() for folder in left) and running.is_dir()
