"""What one run of the loop did, as numbers: the metrics of a sweep (``quadcosim sweep``).

A metric is a function of a `Result` that returns a float (NaN where it has no
value, e.g. a push-to-switch delay in a run without a push).  `METRICS` holds
the built-in ones by name; `sweep` also takes any function of your own.

The quantities, with X = (x, y, z) the vehicle's position (plant), X_d the
desired trajectory (trajectory), X_r the admittance's reference, F the
human's push and F̂ the estimator's estimate of it:

``peak_displacement``, ``final_displacement``
    max over the run, and the last value, of ‖X − X_d‖ [m]: how far the push moved the vehicle.
``rms_tracking_error``
    the RMS over the run of ‖X − X_r‖ [m]: how well the controller tracks the reference.
``switch_delay``
    the time from the push's start to the first instant the admittance applies a force [s].
``peak_force_estimate``
    max ‖F̂‖ [N].
``force_estimation_rms``
    the RMS over the run of ‖F̂ − F‖ [N].
``settling_time``
    the time from the push's end until ‖X − X_d‖ stays within `SETTLING_BAND` of its peak for
    the rest of the run [s]; NaN if it never does, or there is no push.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from .choices import METRICS as METRIC_NAMES

if TYPE_CHECKING:  # the command line lists the metrics without loading results
    from .engine.result import Result

Metric = Callable[["Result"], float]

#: The band of `settling_time`, as a fraction of the peak displacement.
SETTLING_BAND = 0.05


def _vector(result: Result, component: str, names: tuple[str, str, str]) -> np.ndarray:
    """The three columns ``component.<name>`` as an (n, 3) array, in one copy."""
    return result.data[:, [result.names.index(f"{component}.{n}") for n in names]]


def _position(result: Result) -> np.ndarray:
    return _vector(result, "plant", ("x", "y", "z"))


def _displacement(result: Result) -> np.ndarray:
    """‖X − X_d‖ at every point."""
    return np.linalg.norm(_position(result) - _vector(result, "trajectory", ("xd", "yd", "zd")), axis=1)


def _push(result: Result) -> np.ndarray:
    return _vector(result, "human", ("Fx", "Fy", "Fz"))


def push_window(result: Result) -> tuple[float, float] | None:
    """The first and last instants the human pushes, if ever."""
    pushing = np.flatnonzero(np.abs(_push(result)).max(axis=1) > 0)
    return (float(result.time[pushing[0]]), float(result.time[pushing[-1]])) if pushing.size else None


def peak_displacement(result: Result) -> float:
    return float(_displacement(result).max())


def final_displacement(result: Result) -> float:
    return float(_displacement(result)[-1])


def rms_tracking_error(result: Result) -> float:
    error = _position(result) - _vector(result, "admittance", ("xr", "yr", "zr"))
    return float(np.sqrt(np.mean(np.sum(error ** 2, axis=1))))


def switch_delay(result: Result) -> float:
    window = push_window(result)
    applied = np.flatnonzero(np.abs(_vector(result, "admittance", ("Fx_applied", "Fy_applied", "Fz_applied")))
                             .max(axis=1) > 0)
    if window is None:
        return float("nan")
    after = applied[result.time[applied] >= window[0]]
    return float(result.time[after[0]] - window[0]) if after.size else float("nan")


def peak_force_estimate(result: Result) -> float:
    return float(np.linalg.norm(_vector(result, "estimator", ("Fx", "Fy", "Fz")), axis=1).max())


def force_estimation_rms(result: Result) -> float:
    error = _vector(result, "estimator", ("Fx", "Fy", "Fz")) - _push(result)
    return float(np.sqrt(np.mean(np.sum(error ** 2, axis=1))))


def settling_time(result: Result) -> float:
    window = push_window(result)
    if window is None:
        return float("nan")
    displacement = _displacement(result)
    after = result.time > window[1]
    outside = np.flatnonzero(after & (displacement > SETTLING_BAND * displacement.max()))
    if not after.any() or (outside.size and outside[-1] == len(result) - 1):
        return float("nan")  # still outside the band at the end
    last_outside = result.time[outside[-1]] if outside.size else window[1]
    return float(last_outside - window[1])


#: The built-in metrics, by the names `quadcosim.orchestrator.options.METRICS` lists, in the order a sweep's table
#: lists them.
METRICS: dict[str, Metric] = {name: globals()[name] for name in METRIC_NAMES}
#: The unit of each built-in metric, as the module's docstring states it.
METRIC_UNITS = {"peak_displacement": "m", "final_displacement": "m", "rms_tracking_error": "m", "switch_delay": "s",
                "peak_force_estimate": "N", "force_estimation_rms": "N", "settling_time": "s"}
