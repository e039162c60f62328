"""The fixed-step master with an FMU that fails mid-run: one line naming it, and the points computed kept."""

from __future__ import annotations

import numpy as np
import pytest
from handmade import HERE, LOOPS_BUILT, make_system

from quadcosim.fmus.build import build_fmu
from quadcosim.orchestrator.engine.errors import SimulationError
from quadcosim.orchestrator.experiments import simulate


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
    np.testing.assert_array_equal(result.time, np.arange(round(fail_time / 1e-3) + 1) / 1000)
    assert np.isfinite(result.data).all()
