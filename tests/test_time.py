"""Time as a number, in both builds, both FMI versions and both interfaces: a start time that is not finite, a
communication point away from the FMU's own time, and times far from t = 0, whose rounding (a few units in the
last place) exceeds the edge tolerance of 1e-9 s (model.time_tolerance)."""

from __future__ import annotations

import math
import re
from collections.abc import Iterator

import numpy as np
import pytest

from quadcosim.fmus import model
from quadcosim.orchestrator.engine.component import Component, ComponentError
from quadcosim.orchestrator.engine.loading import open_component
from quadcosim.orchestrator.experiments import simulate

#: The native FMUs' versions and interfaces beyond FMI 2.0's co-simulation (which `open_fmu` opens with the
#: pythonfmu FMUs').
NATIVE_KINDS = [(2, "me"), (3, "cs"), (3, "me")]
#: A Unix-epoch start: its times are exact to 2.4e-7 s only.
EPOCH = 1.7e9


@pytest.fixture
def open_native(native_builds) -> Iterator:
    opened: list[Component] = []

    def opener(component: str, version: int, interface: str, start_time: float = 0.0,
               initialize: bool = True) -> Component:
        c = open_component(native_builds(component, fmi_version=version), component, interface=interface)
        opened.append(c)
        c.setup(start_time)
        if initialize:
            c.exit_initialization()
        return c
    yield opener
    for c in opened:
        c.close()


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_a_start_time_that_is_not_finite_is_refused(open_fmu, value):
    with pytest.raises(ComponentError, match=f"start time {value!r} must be finite"):
        open_fmu("plant", start_time=value)


@pytest.mark.parametrize("version, interface", NATIVE_KINDS)
@pytest.mark.parametrize("component", ["plant", "human"])
def test_a_start_time_that_is_not_finite_is_refused_by_every_native_kind(open_native, version, interface,
                                                                        component):
    call = "fmi2SetupExperiment" if version == 2 else "fmi3EnterInitializationMode"
    with pytest.raises(ComponentError, match=f"{call} is refused: start time nan must be finite"):
        open_native(component, version, interface, start_time=math.nan)


def _refuses_points_away_from_its_time(c: Component) -> None:
    before = c.get_state()  # each refusal leaves the instance terminated: it is restored to before
    for t in (-1e300, 0.5, 1e-3):
        c.set_state(before)
        with pytest.raises(ComponentError, match=re.escape(f"communication point {t!r} is refused: the FMU is at "
                                                          "t = 0.0, where its last step ended")):
            c.step(t, 1e-3)
    c.set_state(before)
    c.step(0.0, 1e-3)
    c.step(2e-3 * 0.5 * (1 + 2 ** -52), 1e-3)  # 1e-3 off by its rounding: taken
    c.step(0.002, 1e-3)


def test_a_communication_point_away_from_the_fmus_time_is_refused(open_fmu):
    _refuses_points_away_from_its_time(open_fmu("human"))


def test_a_communication_point_away_from_the_fmus_time_is_refused_in_fmi3(open_native):
    _refuses_points_away_from_its_time(open_native("human", 3, "cs"))


def _noise(c: Component, start: float, steps: int) -> np.ndarray:
    """The plant's measurement noise y - C x at each of ``steps`` steps of 1 ms (its sample time) from start."""
    measured = [model.STATE_NAMES[i] for i in model.MEASURED_STATES]
    rows = []
    for k in range(steps):
        t = start + k * 1e-3
        if k:
            c.step(start + (k - 1) * 1e-3, t - (start + (k - 1) * 1e-3))
        values = c.get([*model.MEASUREMENT_NAMES, *measured])
        rows.append(np.subtract(values[:len(measured)], values[len(measured):]))
    return np.array(rows)


@pytest.mark.parametrize("start", [0.0, 3e7, EPOCH])
def test_far_from_zero_every_step_draws_a_new_noise_sample(open_fmu, start):
    """Each 1 ms step is a new sample (from 1.7e9 s, 35 of 200 repeated the one before)."""
    noise = _noise(open_fmu("plant", start_time=start), start, 200)
    assert np.all(np.any(np.diff(noise, axis=0) != 0, axis=1))


def test_far_from_zero_the_model_exchange_noise_clock_announces_each_next_sample_after_now(open_native):
    """From 3e7 s up, the next noise event equalled the current time in 16 to 19 of 20 updates."""
    for version in (2, 3):
        c = open_native("plant", version, "me", start_time=EPOCH)
        t = c.event_update(at_initialisation=True)
        for _ in range(20):
            assert t > c.time
            c.set_time(t)
            upcoming = c.event_update()
            assert upcoming - t == pytest.approx(1e-3, abs=4e-7)
            t = upcoming


@pytest.mark.filterwarnings("ignore:stop time 1700000000.1 is not a whole number of steps")  # its rounding
def test_the_continuous_time_master_runs_from_a_unix_epoch_start(native_archive):
    """Before, the events piled up ("a switch chatters") from the first update."""
    run = simulate(native_archive, "fig7-force-k09", interface="me", start_time=EPOCH, stop_time=EPOCH + 0.1,
                   progress=False)
    assert run.complete and len(run) >= 100
    assert np.all(np.any(np.diff(run.data[:, [run.names.index("plant.meas_x")]], axis=0) != 0, axis=1))


def test_a_time_too_coarse_for_the_noise_clock_is_refused_in_one_line(open_fmu):
    c = open_fmu("plant", start_time=1e12)
    with pytest.raises(ComponentError, match=r"t = 1000000000000.001 s is refused: times there are exact to "
                                             r"0.000977 s, too coarse for noise_sample_time = 0.001 s"):
        c.step(1e12, 1e-3)


@pytest.mark.parametrize("version", [2, 3])
def test_a_huge_model_exchange_time_is_refused_at_the_event_not_cast(open_native, version):
    """SetTime(1e300) then an event update converted 1e303 to int64 (undefined) and announced t = 0.001."""
    c = open_native("plant", version, "me")
    c.event_update(at_initialisation=True)
    c.set_time(1e300)
    with pytest.raises(ComponentError, match=r"t = 1e\+300 s is refused: times there are exact to"):
        c.event_update()
