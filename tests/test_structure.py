"""Reading a system structure: a malformed or inconsistent SSD, SSV or archive is refused in one line naming it."""

from __future__ import annotations

import io
import os
import re
import shutil
import subprocess
import sys
import tempfile
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest
from handmade import SSD_TEXT, assert_clean_failure, cli, make_system

from quadcosim import ssp
from quadcosim.orchestrator.cli import main
from quadcosim.orchestrator.engine.errors import ConfigurationError
from quadcosim.orchestrator.engine.structure import StructureError, extract_archive
from quadcosim.orchestrator.engine.system import UnitWarning
from quadcosim.orchestrator.experiments import simulate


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
    source = re.search(r"Save this as\n`push_source.py`:\n\n(?:<!--.*?-->\n)?```python\n(.*?)```", text, re.S).group(1)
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
    source = re.search(r"Save this as\n`push_source.py`:\n\n(?:<!--.*?-->\n)?```python\n(.*?)```", text, re.S).group(1)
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
