"""The archives in two third-party SSP engines: ecos (its C++ command line, and ecospy) and libcosim
(libcosimpy).

Each experiment is run from the archives' own parameter bindings: in ecos from the
experiment's own archive (``quadcopter/EXPERIMENT.ssp``) with ``--parameterSet
EXPERIMENT``, in libcosim from ``EXPERIMENT.ssd`` in the archive; and the archive's
default experiment from its ``SystemStructure.ssd`` in each.  OMSimulator, where it
is installed (``QUADCOSIM_OMSIMULATOR`` names its installation folder), runs the
default and each experiment too, by its command line and its Python API.

ecos and libcosim step Jacobi-style (every input from the outputs read
after the previous step), so they are held to quadcosim's ``jacobi`` algorithm,
noise on (the same seeded streams): to 1e-9 through their APIs, and to the six
decimals of ecos's CSV.  (quadcosim's default ordered algorithm differs from
Jacobi stepping by O(h): see test_system.py.)  The pythonfmu runs stop at 5 s to
keep the suite short; the native ones run each experiment's full length.
"""

from __future__ import annotations

import csv
import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from conftest import import_engine

from quadcosim import ssp
from quadcosim.orchestrator import catalogue
from quadcosim.orchestrator.builds import archive_name, experiment_archives, variant_name
from quadcosim.orchestrator.engine.structure import read_ssv
from quadcosim.orchestrator.experiments import simulate

ecospy = import_engine("ecospy")
libcosimpy = import_engine("libcosimpy")

EXPERIMENTS = catalogue.names()
SIGNALS = [("plant", "x"), ("plant", "y"), ("admittance", "xr"), ("admittance", "yr"), ("estimator", "Fx"),
           ("estimator", "Fy")]
STEP = 1e-3
PYTHONFMU_STOP = 5.0


@pytest.fixture(params=["pythonfmu", "native", pytest.param("native-fmi3", marks=pytest.mark.slow)])
def build(request: pytest.FixtureRequest) -> tuple[str, Path]:
    """(build, archive): the pythonfmu archive, the native one, or the native one in FMI 3.0."""
    if request.param == "native-fmi3":
        return request.param, request.getfixturevalue("native3_build_dir") / archive_name(native=True, fmi_version=3)
    name = "archive" if request.param == "pythonfmu" else "native_archive"
    return request.param, request.getfixturevalue(name)


def stop_time(build: str, experiment: str) -> float:
    full = read_ssv(ssp.DIR / f"{experiment}.ssv").stop_time
    return min(full, PYTHONFMU_STOP) if build == "pythonfmu" else full


def quadcosim(archive: Path, experiment: str | None, stop: float, as_ecos_records: bool = False) -> np.ndarray:
    """`SIGNALS` from quadcosim's Jacobi run.

    Each point's outputs are read after the step, before the next inputs are
    set, as libcosim records them; ecos records them after.  The two differ
    only for an output that feeds an input through: here the admittance's
    X_r, which with ``bypass`` is X_d itself.  ``as_ecos_records`` gives it as
    ecos records it, X_d of the point.
    """
    result = simulate(archive, experiment, stop_time=stop, progress=False, algorithm="jacobi")
    pset = read_ssv(ssp.DIR / f"{experiment or ssp.DEFAULT_EXPERIMENT}.ssv")
    bypassed = as_ecos_records and pset.values.get("admittance.bypass", False)
    fed_through = {("admittance", "xr"): "trajectory.xd", ("admittance", "yr"): "trajectory.yd"}
    return np.column_stack([result[fed_through[signal] if bypassed and signal in fed_through else ".".join(signal)]
                            for signal in SIGNALS])


def ecos_command_line(ecos_cli: Path, archive: Path, parameter_set: str, stop: float, folder: Path) -> np.ndarray:
    """`SIGNALS` at t = 0 .. stop − h from the CSV (six decimals) of ecos's run of an archive."""
    process = subprocess.run([str(ecos_cli), "simulate", "--path", str(archive), "--stepSize", repr(STEP),
                              "--stopTime", repr(stop), "--parameterSet", parameter_set, "--logLevel", "warn"],
                             cwd=folder, capture_output=True, text=True, timeout=600)
    assert process.returncode == 0, process.stderr[-2000:] + process.stdout[-2000:]
    with open(folder / f"{archive.stem}.csv") as file:
        rows = list(csv.reader(file))
    header = [name.strip() for name in rows[0]]
    columns = [header.index(f"{c}::{v}[REAL]") for c, v in SIGNALS]
    # the CSV holds t = 0 .. stop - h, and one point more where ecos's time, a sum of steps, falls short of stop
    steps = round(stop / STEP)
    assert len(rows) - 1 in (steps, steps + 1)
    times = np.array([float(row[header.index("time")]) for row in rows[1:steps + 1]])
    np.testing.assert_allclose(times, STEP * np.arange(steps), rtol=0, atol=1e-6)
    return np.array([[float(row[i]) for i in columns] for row in rows[1:steps + 1]])


#: The agreement of ecos's CSV: its rounding to six decimals, on the API's agreement.
ECOS_CSV = 5e-7 + 1e-9


@pytest.mark.parametrize("experiment", EXPERIMENTS)
def test_ecos_command_line_runs_each_experiment_as_quadcosim_does(build, ecos_cli, tmp_path, experiment):
    """A C++ process as the host, on the experiment's own archive."""
    kind, archive = build
    stop = stop_time(kind, experiment)
    ecos = ecos_command_line(ecos_cli, experiment_archives(archive)[experiment], experiment, stop, tmp_path)
    np.testing.assert_allclose(ecos, quadcosim(archive, experiment, stop, as_ecos_records=True)[:len(ecos)], rtol=0,
                               atol=ECOS_CSV)


@pytest.mark.parametrize("experiment", EXPERIMENTS)
def test_ecospy_equals_quadcosims_jacobi_algorithm(build, experiment, tmp_path, monkeypatch):
    """Through ecospy, at full precision."""
    monkeypatch.setenv("TMPDIR", str(tmp_path))  # where ecos leaves the SSP it unpacks
    kind, archive = build
    stop = stop_time(kind, experiment)
    simulation = ecospy.EcosSimulation(ssp_path=str(experiment_archives(archive)[experiment]), step_size=STEP)
    try:
        simulation.init(parameter_set=experiment)
        rows = [[simulation.get_real(f"{c}::{v}") for c, v in SIGNALS]]
        for _ in range(round(stop / STEP)):
            simulation.step()
            rows.append([simulation.get_real(f"{c}::{v}") for c, v in SIGNALS])
        simulation.terminate()
    finally:
        simulation.free()
    ecos = np.array(rows)
    np.testing.assert_allclose(ecos, quadcosim(archive, experiment, stop, as_ecos_records=True), rtol=0, atol=1e-9)


def libcosim(ssd: Path, stop: float) -> np.ndarray:
    """`SIGNALS` at t = 0 .. stop − h from libcosim's run of an SSD (or of a folder's SystemStructure.ssd)."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    execution = CosimExecution.from_ssp_file(str(ssd), step_size=round(STEP * 1e9))
    steps = round(stop / STEP)
    series = CosimObserver.create_time_series(buffer_size=steps + 10)
    execution.add_observer(series)
    references = []
    for component, name in SIGNALS:
        index = execution.slave_index_from_instance_name(component)
        [reference] = [v.reference for v in execution.slave_variables(index) if v.name.decode() == name]
        series.start_time_series(index, reference, CosimVariableType.REAL)
        references.append((index, reference))
    assert execution.simulate_until(round(stop * 1e9))
    # (times in ns, step numbers, values); the samples are of t = 0 .. stop - h
    samples = [series.time_series_real_samples(i, r, 0, steps + 5) for i, r in references]
    assert list(samples[0][1]) == list(range(steps))
    del execution
    return np.column_stack([s[2] for s in samples])


@pytest.mark.parametrize("experiment", EXPERIMENTS)
def test_libcosim_runs_each_experiment_ssd_as_quadcosim_does(build, tmp_path, experiment):
    """libcosim reads the SSD it is given: EXPERIMENT.ssd binds that experiment alone."""
    kind, archive = build
    if kind == "native-fmi3":
        pytest.skip("libcosim imports FMI 1.0 and 2.0 FMUs only (test_libcosim_refuses_fmi3_fmus_naming_one)")
    stop = stop_time(kind, experiment)
    with zipfile.ZipFile(archive) as zf:
        zf.extractall(tmp_path)
    np.testing.assert_allclose(libcosim(tmp_path / f"{experiment}.ssd", stop),
                               quadcosim(archive, experiment, stop)[:round(stop / STEP)], rtol=0, atol=1e-9)


@pytest.mark.slow
def test_libcosim_refuses_fmi3_fmus_naming_one(native3_build_dir, tmp_path):
    """What libcosim does with the FMI 3.0 archive: it refuses it, and says why."""
    from libcosimpy._internal import get_last_error_message
    from libcosimpy.CosimExecution import CosimExecution

    with zipfile.ZipFile(native3_build_dir / archive_name(native=True, fmi_version=3)) as zf:
        zf.extractall(tmp_path)
    with pytest.raises(AssertionError):
        CosimExecution.from_ssp_file(str(tmp_path / "fig6-force-k0.ssd"), step_size=round(STEP * 1e9))
    assert get_last_error_message().startswith("Unsupported feature: Unsupported FMI version for FMU")


def test_ecos_and_libcosim_run_the_archives_default_experiment_as_quadcosim_does(native_archive, ecos_cli,
                                                                                 tmp_path):
    """Told no experiment, each reads what SystemStructure.ssd binds: `ssp.DEFAULT_EXPERIMENT`.

    ecos applies a binding only by name (``--parameterSet``), and the root SSD binds one name.
    """
    stop = 2.0
    expected = quadcosim(native_archive, None, stop)
    assert np.array_equal(expected, quadcosim(native_archive, ssp.DEFAULT_EXPERIMENT, stop))
    with zipfile.ZipFile(native_archive) as zf:
        zf.extractall(tmp_path / "unpacked")
    np.testing.assert_allclose(libcosim(tmp_path / "unpacked", stop), expected[:round(stop / STEP)], rtol=0,
                               atol=1e-9)

    ecos = ecos_command_line(ecos_cli, native_archive, ssp.DEFAULT_EXPERIMENT, stop, tmp_path)
    np.testing.assert_allclose(ecos, quadcosim(native_archive, None, stop, as_ecos_records=True)[:len(ecos)],
                               rtol=0, atol=ECOS_CSV)


def test_the_engines_see_every_parameter_of_every_fmu(native_archive, tmp_path):
    """libcosim's view of each component's variables: every parameter connector of the SSD is one."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    with zipfile.ZipFile(native_archive) as zf:
        zf.extractall(tmp_path)
    log_output_level(CosimLogLevel.ERROR)
    execution = CosimExecution.from_ssp_file(str(tmp_path), step_size=round(STEP * 1e9))
    from quadcosim.orchestrator.engine.structure import read_ssd

    structure = read_ssd(tmp_path / "SystemStructure.ssd")
    for component, spec in structure.components.items():
        index = execution.slave_index_from_instance_name(component)
        names = {v.name.decode() for v in execution.slave_variables(index)}
        parameters = {c.name for c in spec.connectors.values() if c.kind == "parameter"}
        assert parameters and parameters <= names, component
    del execution
    assert os.path.isfile(tmp_path / "fig7-force-k09.ssd")


# -- OMSimulator: where it is installed (it is built from source: docs/other-tools.md) -------------

@pytest.fixture(scope="session")
def omsimulator() -> Path:
    """OMSimulator's installation folder, from ``QUADCOSIM_OMSIMULATOR``."""
    prefix = os.environ.get("QUADCOSIM_OMSIMULATOR")
    if not prefix:
        pytest.skip("OMSimulator is not installed here: QUADCOSIM_OMSIMULATOR names its installation folder")
    return Path(prefix)


def omsimulator_result(csv_file: Path, on_grid: bool = False) -> np.ndarray:
    """`SIGNALS` at every communication point of an OMSimulator result file (the last row of each time: after
    its events); ``on_grid``: at the points of the `STEP` grid alone (a Model Exchange run writes its state
    events too)."""
    with open(csv_file) as file:
        rows = list(csv.reader(file))
    header = [name.strip().strip('"') for name in rows[0]]
    columns = [next(i for i, name in enumerate(header) if name.endswith(f".{c}.{v}")) for c, v in SIGNALS]
    by_time = {float(row[0]): row for row in rows[1:]}
    times = [t for t in sorted(by_time) if not on_grid or abs(t - STEP * round(t / STEP)) < 1e-12]
    return np.array([[float(by_time[t][i]) for i in columns] for t in times])


def ordered(archive: Path, experiment: str | None) -> np.ndarray:
    """`SIGNALS` from quadcosim's default (ordered) master, which OMSimulator's steps as."""
    result = simulate(archive, experiment, progress=False)
    return np.column_stack([result[".".join(signal)] for signal in SIGNALS])


@pytest.mark.parametrize("experiment", [None, *EXPERIMENTS])
def test_omsimulator_command_line_runs_the_default_and_each_experiment_as_quadcosim_does(omsimulator,
                                                                                        native_archive, tmp_path,
                                                                                        experiment):
    """The archive alone runs the default experiment; an experiment's own archive runs that experiment."""
    archive = native_archive if experiment is None else experiment_archives(native_archive)[experiment]
    stop = read_ssv(ssp.DIR / f"{experiment or ssp.DEFAULT_EXPERIMENT}.ssv").stop_time
    process = subprocess.run([str(omsimulator / "bin" / "OMSimulator"), str(archive.resolve()), f"--stopTime={stop}",
                              f"--stepSize={STEP}", "--resultFile=result.csv"], cwd=tmp_path, capture_output=True,
                             text=True, timeout=600)
    assert process.returncode == 0 and "error:" not in process.stdout, process.stdout[-2000:]
    np.testing.assert_allclose(omsimulator_result(tmp_path / "result.csv"), ordered(native_archive, experiment),
                               rtol=0, atol=1e-9)


def test_omsimulator_python_api_lists_each_experiment_as_a_variant_and_runs_it(omsimulator, native_archive,
                                                                               tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(next((omsimulator / "lib").glob("*/OMSimulator")).parent))
    from OMSimulator import SSP

    for experiment in [None, *EXPERIMENTS]:
        model = SSP(str(native_archive), temp_dir=str(tmp_path / "oms"))
        assert set(model.variants) == {"quadcopter", *map(variant_name, EXPERIMENTS)}
        assert model.activeVariantName == "quadcopter"
        if experiment is not None:
            model.activeVariantName = variant_name(experiment)
        instance = model.instantiate()
        instance.setResultFile(str(tmp_path / "result.csv"))
        instance.setStopTime(read_ssv(ssp.DIR / f"{experiment or ssp.DEFAULT_EXPERIMENT}.ssv").stop_time)
        instance.setFixedStepSize(STEP)
        instance.initialize()
        instance.simulate()
        instance.terminate()
        instance.delete()
        np.testing.assert_allclose(omsimulator_result(tmp_path / "result.csv"), ordered(native_archive, experiment),
                                   rtol=0, atol=1e-9, err_msg=str(experiment))


#: The stop time of the Model Exchange runs: 2 s of each experiment, every millisecond a time event (the noise).
CONTINUOUS_STOP = 2.0


@pytest.mark.parametrize("experiment", EXPERIMENTS)
def test_omsimulator_runs_each_model_exchange_archive_with_cvode_as_the_loop_held_every_millisecond(
        omsimulator, native_archive, tmp_path, experiment):
    """The Model Exchange archive of an experiment runs in OMSimulator as a strongly coupled system under CVODE.
    Differential, against quadcosim's two masters: OMSimulator passes the outputs between the FMUs once per
    step of at most 1 ms, so its run is quadcosim's co-simulation at h = 1 ms (the loop held for a millisecond)
    to within a tenth of that co-simulation's O(h) deviation from the continuous-time loop."""
    archive = experiment_archives(native_archive, "me")[experiment]
    process = subprocess.run([str(omsimulator / "bin" / "OMSimulator"), str(archive.resolve()),
                              f"--stopTime={CONTINUOUS_STOP}", "--mode=me", "--resultFile=result.csv"],
                             cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert process.returncode == 0 and "error:" not in process.stdout, process.stdout[-2000:]
    assert "Final Statistics" in process.stdout  # CVODE's, which OMSimulator prints for a strongly coupled system
    theirs = omsimulator_result(tmp_path / "result.csv", on_grid=True)
    cs, me = (simulate(native_archive, experiment, stop_time=CONTINUOUS_STOP, progress=False, **interface)
              for interface in ({}, {"interface": "me"}))
    cs, me = (np.column_stack([r[".".join(signal)] for signal in SIGNALS]) for r in (cs, me))
    assert theirs.shape == cs.shape
    assert np.abs(theirs - cs).max() < 0.1 * np.abs(cs - me).max()


def documented_block(language: str, after: str) -> str:
    """The first ``language`` code block of docs/other-tools.md after the text ``after``."""
    text = (Path(__file__).parents[1] / "docs" / "other-tools.md").read_text()
    return re.search(rf"```{language}\n(.*?)```", text[text.index(after):], re.S).group(1)


@pytest.mark.slow
def test_the_ecos_and_libcosim_instructions_run_as_written(native_archive, tmp_path):
    """docs/other-tools.md's ecos command lines and libcosim snippet, verbatim, in a folder holding the
    native build where the page says it is."""
    shutil.copytree(native_archive.parent, tmp_path / "quadcosim-build" / "native")
    environment = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}",
                   "TMPDIR": str(tmp_path)}  # ecos leaves its unpacked archives in TMPDIR
    ecos = subprocess.run(["bash", "-euo", "pipefail", "-c", documented_block("bash", "**ecos**")], cwd=tmp_path,
                          env=environment, capture_output=True, text=True, timeout=600)
    assert ecos.returncode == 0, ecos.stderr[-2000:]
    for written in ("quadcopter-native.csv", "fig3-regulation.csv"):
        rows = (tmp_path / written).read_text().splitlines()
        assert len(rows) - 1 in (20_000, 20_001)  # t = 0 .. 19.999 s, or one more (the page says when)

    libcosim = documented_block("python", "**libcosim**")
    unzip = re.search(r"\(`(unzip [^`]*)`\)", (Path(__file__).parents[1] / "docs" / "other-tools.md").read_text())
    subprocess.run(unzip.group(1).split(), cwd=tmp_path, check=True)
    script = tmp_path / "libcosim_snippet.py"
    script.write_text(libcosim)
    process = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True,
                             timeout=600)
    assert process.returncode == 0, process.stderr[-2000:]
