"""The loop as one FMU (``orchestrator/container.py``), run by fmpy and held to quadcosim's Jacobi run.

Differential: the container and ``--algorithm jacobi`` are two masters over the same FMUs; the toolbox's
parallel mode steps every FMU on the outputs of the point before, as jacobi does, so they must agree to the bit
(but for the time fmpy gives them: `assert_runs_as_jacobi`).
"""

from __future__ import annotations

import shutil

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

from quadcosim.orchestrator import catalogue
from quadcosim.orchestrator.builds import archive_name
from quadcosim.orchestrator.container import EXPOSED_OUTPUTS, EXPOSED_PARAMETERS, build_container
from quadcosim.orchestrator.experiments import simulate

pytest.importorskip("fmu_manipulation_toolbox", reason="pip install fmu-manipulation-toolbox")


@pytest.fixture(scope="module")
def containers(native_archive, tmp_path_factory) -> dict:
    folder = tmp_path_factory.mktemp("containers")
    return {name: build_container(native_archive, name, folder / f"{name}.fmu") for name in catalogue.names()}


def run_container(fmu, stop_time: float, **start_values) -> np.ndarray:
    return fmpy.simulate_fmu(str(fmu), stop_time=stop_time, step_size=1e-3, output_interval=1e-3,
                             start_values=start_values)


def assert_runs_as_jacobi(ran: np.ndarray, jacobi: object, experiment: str) -> None:
    """fmpy steps the container at k·h, the master at the decimal k/1000: the two points are at most an ulp apart.
    Where the trajectory reads the time (the spiral, the circle), X_d(t) moves by |dX_d/dt|·ulp(t) < 1e-14 m for
    it, which the stable loop passes on, so the runs agree to 1e-12; elsewhere no FMU reads the time but at the
    push's edges (with their tolerance of 1e-9 s), and they agree to the bit."""
    np.testing.assert_allclose(ran["time"], jacobi.time, rtol=2.3e-16, atol=0)
    moving = catalogue.parameter_sets()[experiment].values.get("trajectory.mode", 0) != 0
    for name in EXPOSED_OUTPUTS:
        if moving:
            np.testing.assert_allclose(ran[name], jacobi[name], rtol=0, atol=1e-12, err_msg=name)
        else:
            np.testing.assert_array_equal(ran[name], jacobi[name], err_msg=name)


@pytest.mark.parametrize("experiment", catalogue.names())
def test_each_experiments_container_is_valid_and_runs_as_the_jacobi_master_bit_for_bit(containers, native_archive,
                                                                                     experiment):
    fmu = containers[experiment]
    assert validate_fmu(str(fmu)) == []
    jacobi = simulate(native_archive, experiment, algorithm="jacobi", progress=False)
    assert_runs_as_jacobi(run_container(fmu, float(jacobi.time[-1])), jacobi, experiment)


@pytest.mark.slow
@pytest.mark.parametrize("experiment", catalogue.names())
def test_an_fmi3_container_of_the_fmi3_archive_is_valid_and_runs_as_the_fmi2_jacobi_master_bit_for_bit(
        native3_build_dir, native_archive, tmp_path, experiment):
    """The FMI 3.0 archive's FMUs in an FMI 3.0 container: the FMI 3.0 schema and fmpy's rules, units on what it
    exposes, and fmpy's run of it equal to the Jacobi run of the FMI 2.0 archive."""
    fmu = build_container(native3_build_dir / archive_name(native=True, fmi_version=3), experiment,
                          tmp_path / f"{experiment}.fmu")
    assert validate_fmu(str(fmu)) == []
    md = fmpy.read_model_description(str(fmu))
    assert md.fmiVersion == "3.0"
    assert all(v.unit for v in md.modelVariables if v.name in EXPOSED_OUTPUTS)
    jacobi = simulate(native_archive, experiment, algorithm="jacobi", progress=False)
    assert_runs_as_jacobi(run_container(fmu, float(jacobi.time[-1])), jacobi, experiment)


def test_the_containers_parameters_change_the_run_as_set_does(containers, native_archive):
    changed = {"admittance.Kx": 0.0, "human.amplitude_y": 2.0, "human.t_end": 4.0}
    jacobi = simulate(native_archive, "fig7-force-k09", algorithm="jacobi", overrides=changed, progress=False)
    ran = run_container(containers["fig7-force-k09"], 20.0, **changed)
    for name in EXPOSED_OUTPUTS:
        np.testing.assert_array_equal(ran[name], jacobi[name], err_msg=name)
    assert abs(ran["plant.x"][-1]) > 1.0  # K = 0: the push moved the vehicle for good


def _another_value(name: str, start: float) -> float:
    """An admissible value of container parameter ``name`` other than ``start``: an earlier start of the push and a
    later end keep them in order; the rest only need to stay >= 0."""
    return max(start - 0.25, 0.0) if name == "human.t_start" else 1.5 * start + 0.25


def _each_parameter_holds_a_users_value(fmu) -> None:
    """Every container parameter, set as fmpy's simulate_fmu sets start values (before initialisation), reads
    back its value once the run has begun; NaN and inf are refused by the FMU, not taken."""
    md = fmpy.read_model_description(str(fmu))
    starts = {v.name: float(v.start) for v in md.modelVariables if v.name in EXPOSED_PARAMETERS}
    assert set(starts) == set(EXPOSED_PARAMETERS)
    for name, start in starts.items():
        value = _another_value(name, start)
        ran = fmpy.simulate_fmu(str(fmu), stop_time=2e-3, step_size=1e-3, start_values={name: value}, output=[name])
        assert ran[name][0] == value != start, name
    for value in (float("nan"), float("inf")):
        with pytest.raises(Exception, match="ExitInitializationMode"):
            fmpy.simulate_fmu(str(fmu), stop_time=2e-3, step_size=1e-3, start_values={"human.t_start": value})


def test_each_fmi2_container_parameter_holds_a_users_value(containers):
    _each_parameter_holds_a_users_value(containers["fig7-force-k09"])


@pytest.mark.slow
def test_each_fmi3_container_parameter_holds_a_users_value(native3_build_dir, tmp_path):
    """FMU Manipulation Toolbox's FMI 3.0 runtime sets its start values again at initialisation: the FMI 3.0
    container carries the experiment's values in its FMUs instead, and a user's value holds."""
    fmu = build_container(native3_build_dir / archive_name(native=True, fmi_version=3), "fig7-force-k09",
                          tmp_path / "fig7.fmu")
    _each_parameter_holds_a_users_value(fmu)
    ran = fmpy.simulate_fmu(str(fmu), stop_time=3.0, step_size=1e-3, start_values={"human.t_start": 1.5},
                            output=["human.Fx"])
    assert ran["time"][np.flatnonzero(ran["human.Fx"])[0]] == pytest.approx(1.5, abs=1e-9)  # the push moved too


def test_the_container_describes_its_parameters_outputs_and_experiment(containers):
    md = fmpy.read_model_description(str(containers["fig8-circle-force"]))
    published = catalogue.parameter_sets()["fig8-circle-force"]
    assert float(md.defaultExperiment.stopTime) == published.stop_time == 40.0
    assert float(md.defaultExperiment.stepSize) == 1e-3
    variables = {v.name: v for v in md.modelVariables}
    assert {n for n, v in variables.items() if v.causality == "parameter"} == set(EXPOSED_PARAMETERS)
    assert {n for n, v in variables.items() if v.causality == "output"} == set(EXPOSED_OUTPUTS)
    for name in (*EXPOSED_PARAMETERS, *EXPOSED_OUTPUTS):
        assert variables[name].unit and variables[name].description, name
    for name in EXPOSED_PARAMETERS:  # the experiment's values, or else the FMU's own
        assert float(variables[name].start) == published.values.get(name, float(variables[name].start))
    assert float(variables["human.t_start"].start) == 20.0 and variables["admittance.Kx"].unit == "N/m"
    assert {u.name for u in md.unitDefinitions} >= {"m", "N", "N/m", "kg", "rad", "s"}


def test_a_container_of_the_pythonfmu_fmus_runs_as_their_jacobi_master(archive, tmp_path):
    fmu = build_container(archive, "fig6-force-k0", tmp_path / "fig6.fmu")
    jacobi = simulate(archive, "fig6-force-k0", algorithm="jacobi", stop_time=3.0, progress=False)
    ran = run_container(fmu, 3.0)
    for name in EXPOSED_OUTPUTS:
        np.testing.assert_array_equal(ran[name], jacobi[name], err_msg=name)


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler for the native build")
def test_the_command_line_builds_a_container_and_refuses_an_unknown_experiment_before_building(tmp_path, capsys):
    from quadcosim.orchestrator.cli import main

    assert main(["build", "--native", "--out", str(tmp_path / "none"), "--container", "fig9-nothing"]) == 1
    assert "unknown experiment 'fig9-nothing'" in capsys.readouterr().err
    assert not (tmp_path / "none").exists()
    assert main(["build", "--native", "--out", str(tmp_path), "--container", "fig6-force-k0"]) == 0
    fmu = tmp_path / "containers" / "fig6-force-k0.fmu"
    assert str(fmu) in capsys.readouterr().out.splitlines()
    assert validate_fmu(str(fmu)) == []
    assert main(["build", "--native", "--fmi", "3", "--out", str(tmp_path), "--container", "fig6-force-k0"]) == 0
    fmu = tmp_path / "fmi3" / "containers" / "fig6-force-k0.fmu"
    assert str(fmu) in capsys.readouterr().out.splitlines()
    assert validate_fmu(str(fmu)) == [] and fmpy.read_model_description(str(fmu)).fmiVersion == "3.0"
