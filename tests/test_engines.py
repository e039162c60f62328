"""The archives in two third-party SSP engines: ecos (its C++ command line, and ecospy) and libcosim
(libcosimpy).

Each experiment is run from the archive's own parameter bindings: in ecos by
``--parameterSet EXPERIMENT`` on ``SystemStructure.ssd``, in libcosim from
``EXPERIMENT.ssd``.  Both step Jacobi-style (every input from the outputs read
after the previous step), so they are held to quadcosim's ``jacobi`` algorithm,
noise on (the same seeded streams): to 1e-9 through their APIs, and to the six
decimals of ecos's CSV.  (quadcosim's default ordered algorithm differs from
Jacobi stepping by O(h): see test_system.py.)  The pythonfmu runs stop at 5 s to
keep the suite short; the native ones run each experiment's full length.
"""

from __future__ import annotations

import csv
import os
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from quadcosim.orchestrator.experiments import experiments
from quadcosim.orchestrator.master import simulate
from quadcosim.orchestrator.structure import read_ssv

from quadcosim import ssp

ecospy = pytest.importorskip("ecospy", reason="ecospy is not installed (pip install '.[test]')")
libcosimpy = pytest.importorskip("libcosimpy", reason="libcosimpy is not installed (pip install '.[test]')")

EXPERIMENTS = list(experiments())
SIGNALS = [("plant", "x"), ("plant", "y"), ("admittance", "xr"), ("admittance", "yr"), ("estimator", "Fx"),
           ("estimator", "Fy")]
STEP = 1e-3
PYTHONFMU_STOP = 5.0


@pytest.fixture(params=["pythonfmu", "native"])
def build(request: pytest.FixtureRequest) -> tuple[str, Path]:
    """(build, archive): the pythonfmu archive, or the native one."""
    name = "archive" if request.param == "pythonfmu" else "native_archive"
    return request.param, request.getfixturevalue(name)


def stop_time(build: str, experiment: str) -> float:
    full = read_ssv(ssp.DIR / f"{experiment}.ssv").stop_time
    return min(full, PYTHONFMU_STOP) if build == "pythonfmu" else full


def quadcosim(archive: Path, experiment: str, stop: float, as_ecos_records: bool = False) -> np.ndarray:
    """`SIGNALS` from quadcosim's Jacobi run.

    Each point's outputs are read after the step, before the next inputs are
    set, as libcosim records them; ecos records them after.  The two differ
    only for an output that feeds an input through: here the admittance's
    X_r, which with ``bypass`` is X_d itself.  ``as_ecos_records`` gives it as
    ecos records it, X_d of the point.
    """
    result = simulate(archive, experiment, stop_time=stop, progress=False, algorithm="jacobi")
    bypassed = as_ecos_records and read_ssv(ssp.DIR / f"{experiment}.ssv").values.get("admittance.bypass", False)
    fed_through = {("admittance", "xr"): "trajectory.xd", ("admittance", "yr"): "trajectory.yd"}
    return np.column_stack([result[fed_through[signal] if bypassed and signal in fed_through else ".".join(signal)]
                            for signal in SIGNALS])


@pytest.mark.parametrize("experiment", EXPERIMENTS)
def test_ecos_command_line_runs_each_experiment_as_quadcosim_does(build, ecos_cli, tmp_path, experiment):
    """A C++ process as the host: its CSV, printed with six decimals, against quadcosim's Jacobi run."""
    kind, archive = build
    stop = stop_time(kind, experiment)
    process = subprocess.run([str(ecos_cli), "simulate", "--path", str(archive), "--stepSize", repr(STEP),
                              "--stopTime", repr(stop), "--parameterSet", experiment, "--logLevel", "warn"],
                             cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert process.returncode == 0, process.stderr[-2000:] + process.stdout[-2000:]
    with open(tmp_path / f"{archive.stem}.csv") as file:
        rows = list(csv.reader(file))
    header = [name.strip() for name in rows[0]]
    columns = [header.index(f"{c}::{v}[REAL]") for c, v in SIGNALS]
    # the CSV holds t = 0 .. stop - h, and one point more where ecos's time, a sum of steps, falls short of stop
    steps = round(stop / STEP)
    assert len(rows) - 1 in (steps, steps + 1)
    ecos = np.array([[float(row[i]) for i in columns] for row in rows[1:steps + 1]])
    times = np.array([float(row[header.index("time")]) for row in rows[1:steps + 1]])
    np.testing.assert_allclose(times, STEP * np.arange(steps), rtol=0, atol=1e-6)
    # the CSV's rounding to six decimals, on the API's agreement
    np.testing.assert_allclose(ecos, quadcosim(archive, experiment, stop, as_ecos_records=True)[:steps], rtol=0,
                               atol=5e-7 + 1e-9)


@pytest.mark.parametrize("experiment", EXPERIMENTS)
def test_ecospy_equals_quadcosims_jacobi_algorithm(build, experiment, tmp_path, monkeypatch):
    """Through ecospy, at full precision."""
    monkeypatch.setenv("TMPDIR", str(tmp_path))  # where ecos leaves the SSP it unpacks
    kind, archive = build
    stop = stop_time(kind, experiment)
    simulation = ecospy.EcosSimulation(ssp_path=str(archive), step_size=STEP)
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


@pytest.mark.parametrize("experiment", EXPERIMENTS)
def test_libcosim_runs_each_experiment_ssd_as_quadcosim_does(build, tmp_path, experiment):
    """libcosim applies a component's first binding: EXPERIMENT.ssd binds only that experiment."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    kind, archive = build
    stop = stop_time(kind, experiment)
    with zipfile.ZipFile(archive) as zf:
        zf.extractall(tmp_path)
    log_output_level(CosimLogLevel.ERROR)
    execution = CosimExecution.from_ssp_file(str(tmp_path / f"{experiment}.ssd"), step_size=round(STEP * 1e9))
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
    libcosim = np.column_stack([s[2] for s in samples])
    np.testing.assert_allclose(libcosim, quadcosim(archive, experiment, stop)[:steps], rtol=0, atol=1e-9)
    del execution


def test_the_engines_see_every_parameter_of_every_fmu(native_archive, tmp_path):
    """libcosim's view of each component's variables: every parameter connector of the SSD is one."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    with zipfile.ZipFile(native_archive) as zf:
        zf.extractall(tmp_path)
    log_output_level(CosimLogLevel.ERROR)
    execution = CosimExecution.from_ssp_file(str(tmp_path), step_size=round(STEP * 1e9))
    from quadcosim.orchestrator.structure import read_ssd

    structure = read_ssd(tmp_path / "SystemStructure.ssd")
    for component, spec in structure.components.items():
        index = execution.slave_index_from_instance_name(component)
        names = {v.name.decode() for v in execution.slave_variables(index)}
        parameters = {c.name for c in spec.connectors.values() if c.kind == "parameter"}
        assert parameters and parameters <= names, component
    del execution
    assert os.path.isfile(tmp_path / "fig7-force-k09.ssd")
