"""fmpy's own SSP master, `fmpy.ssp.simulation.simulate_ssp`, on the archives with nothing but the archive.

fmpy applies no binding of the SSD: it is given the experiment's SSV from the archive's
``resources/``, read with fmpy's own ``read_ssv``. Its master steps Jacobi-style, as
``--algorithm jacobi`` does, with two differences of its own: every connection starts at 0,
not at the FMUs' initial outputs, and each row of its result is labelled with the time
before the step that produced it. Where every initial output is 0 (hover at the origin, the
noise off) the two are therefore the same run, a row apart; elsewhere the zeros of its first
step make a difference of O(h).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import QUIET_PLANT
from fmpy.ssp.simulation import simulate_ssp
from fmpy.ssp.ssd import Parameter, read_ssv

from quadcosim.orchestrator import catalogue
from quadcosim.orchestrator.experiments import simulate

EXPERIMENTS = catalogue.names()
#: States of the loop, which the first step's zeros perturb by O(h) (an output fed through, such as the
#: admittance's X_r under bypass, is 0 at fmpy's first row instead of X_d).
STATES = ["plant.x", "plant.y", "plant.z", "estimator.Fx", "estimator.Fy"]


@pytest.fixture(params=["pythonfmu", "native"])
def either_archive(request: pytest.FixtureRequest) -> Path:
    """The archive of the pythonfmu FMUs, or of the native ones."""
    return request.getfixturevalue("archive" if request.param == "pythonfmu" else "native_archive")


def fmpy_run(archive: Path, experiment: str, stop: float, step: float, *extra: Parameter) -> np.ndarray:
    """fmpy's run of the archive with the experiment's SSV from its resources (and ``extra`` parameters)."""
    parameter_set = read_ssv(str(archive), f"resources/{experiment}.ssv")
    parameter_set.parameters.extend(extra)
    return simulate_ssp(str(archive), stop_time=stop, step_size=step, parameter_set=parameter_set)


@pytest.mark.parametrize("experiment", ["fig6-force-k0", "fig7-force-k09"])
def test_fmpys_master_is_jacobi_stepping_with_each_row_labelled_before_its_step(either_archive, experiment):
    """With every initial output 0, fmpy's zeros are the FMUs' own values: its run is quadcosim's Jacobi run
    to the bit, its row k being quadcosim's point k + 1, for every output."""
    stop, step = 2.0, 1e-3
    quiet = [Parameter(name=name, type="Real", value="0.0") for name in QUIET_PLANT]
    rows = fmpy_run(either_archive, experiment, stop, step, *quiet)
    ours = simulate(either_archive, experiment, stop_time=stop, step_size=step, progress=False, algorithm="jacobi",
                    overrides=QUIET_PLANT)
    n = round(stop / step)
    np.testing.assert_allclose(rows["time"][:n], ours.time[:n], rtol=0, atol=1e-12)
    assert set(ours.names) <= set(rows.dtype.names)
    for signal in ours.names:
        np.testing.assert_array_equal(rows[signal][:n], ours[signal][1:n + 1], err_msg=signal)


@pytest.mark.parametrize("experiment", EXPERIMENTS)
def test_fmpy_runs_each_experiment_from_the_archive_alone_within_order_h(either_archive, experiment):
    """Noise on, as published: the first step's zeros differ from the FMUs' initial outputs, and the
    difference from quadcosim's Jacobi run halves with the step."""
    stop = 2.0
    deviation = {}
    for step in (2e-3, 1e-3):
        rows = fmpy_run(either_archive, experiment, stop, step)
        ours = simulate(either_archive, experiment, stop_time=stop, step_size=step, progress=False, algorithm="jacobi")
        n = round(stop / step)
        deviation[step] = max(np.abs(rows[s][:n] - ours[s][1:n + 1]).max() for s in STATES)
    assert 1.8 < deviation[2e-3] / deviation[1e-3] < 2.2, deviation


def test_fmpys_ssp_master_runs_fmi2_fmus_alone(native3_build_dir):
    """docs/other-tools.md says so: fmpy's SSP master loads every FMU as FMI 2.0's, so it looks for an FMI 3.0
    FMU's binary in FMI 2.0's platform folder (binaries/linux64, not binaries/x86_64-linux)."""
    archive = native3_build_dir / "quadcopter-native-fmi3.ssp"
    with pytest.raises(Exception, match=r"Cannot find shared library .*binaries/(linux64|win64|darwin64)/"):
        simulate_ssp(str(archive), stop_time=0.01, step_size=1e-3)
