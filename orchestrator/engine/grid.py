"""A run's time grid: its communication points t_k = t0 + k·h, how many, and which are written.

The points are decimal: t_k is the double nearest the decimal number t0 + k·h, where t0 and h are the
decimals their doubles stand for (the shortest text that reads back as each, `repr`'s: ``0.001`` for a
step of 1 ms).  So a result's times read as written, 0.009 rather than 0.009000000000000001, and each is
the very value the FMUs are given as their communication point.
"""

from __future__ import annotations

import math
import warnings
from decimal import Decimal

import numpy as np

from .errors import ConfigurationError
from .options import check_step_size

#: The most steps a run may take (its record would need petabytes long before).
MAX_STEPS = 1e15


class TimeGridWarning(UserWarning):
    """A stop time that is not on the grid t0 + k·h: the run ends at the last point before it."""


def steps_between(start_time: float, stop_time: float, step_size: float) -> int:
    """The number n of steps h from t0 to the stop time: the run's points are t0 + k·h, k = 0 … n
    (`communication_points`).

    The run ends at the last point not after the stop time (within 1e-9 of a
    step): a stop time off that grid gives a `TimeGridWarning`, and one less
    than one step after the start is refused, as are h ≤ 0 and a stop time
    that is not finite.
    """
    check_step_size(step_size)
    if not (math.isfinite(stop_time) and math.isfinite(start_time) and stop_time > start_time):
        raise ConfigurationError(f"stop time {stop_time!r} is refused: it must be after the start "
                                 f"time {start_time!r}")
    steps = (stop_time - start_time) / step_size
    if not steps < MAX_STEPS:  # an inf too: a subnormal step
        raise ConfigurationError(f"step size {step_size!r} is refused: from {start_time!r} to {stop_time!r} s it "
                                 f"makes {steps:.3g} steps, more than {MAX_STEPS:.0e}")
    n = int(math.floor(steps + 1e-9))
    if n < 1:
        raise ConfigurationError(f"stop time {stop_time!r} is refused: it is less than one step "
                                 f"({step_size!r} s) after the start time {start_time!r}")
    if abs(steps - round(steps)) > 1e-9:
        warnings.warn(f"stop time {stop_time!r} is not a whole number of steps of {step_size!r} s after the start: "
                      f"the run ends at t = {communication_point(start_time, step_size, n)!r}",
                      TimeGridWarning, stacklevel=2)
    return n


def steps_per_output(interval: float, step: float) -> int:
    """The output interval in steps; refused unless it is a whole number of steps of the run."""
    k = round(interval / step) if math.isfinite(interval) and interval > 0 else 0
    if k < 1 or abs(k * step - interval) > 1e-9 * interval:
        raise ConfigurationError(f"output interval {interval!r} is refused: it must be a whole number of steps "
                                 f"of {step!r} s")
    return k


#: The largest integer below which every integer is a double: where t_k's exact numerator must stay.
_EXACT_INTEGERS = 2 ** 53
#: The largest power of ten that is a double exactly.
_EXACT_POWERS_OF_TEN = 22


def _decimal(x: float) -> tuple[int, int]:
    """``x``'s shortest decimal (`repr`) as an integer m and a power p: the decimal is m / 10^p, p ≥ 0."""
    sign, digits, exponent = Decimal(repr(x)).as_tuple()
    m = (-1) ** sign * int("".join(map(str, digits)))
    return (m * 10 ** exponent, 0) if exponent >= 0 else (m, -exponent)


def _exact(start_time: float, step_size: float, last: int) -> tuple[int, int, int] | None:
    """t0 = a / 10^p and h = m / 10^p in integers, as (a, m, p), where every t_k up to k = ``last`` is then
    exact as (a + k·m) / 10^p in doubles (a + k·m below 2^53, and p ≤ 22); else None."""
    (a, p_start), (m, p_step) = _decimal(start_time), _decimal(step_size)
    p = max(p_start, p_step)
    a, m = a * 10 ** (p - p_start), m * 10 ** (p - p_step)
    exact = p <= _EXACT_POWERS_OF_TEN and max(abs(a), abs(a + last * m)) < _EXACT_INTEGERS
    return (a, m, p) if exact else None


def communication_point(start_time: float, step_size: float, k: int) -> float:
    """The point t_k: the double nearest the decimal t0 + k·h (see the module and `communication_points`)."""
    exact = _exact(start_time, step_size, k)
    return (exact[0] + k * exact[1]) / 10.0 ** exact[2] if exact else start_time + step_size * k


def communication_points(start_time: float, step_size: float, n_steps: int) -> np.ndarray:
    """The points t_k, k = 0 … ``n_steps``: each the double nearest the decimal t0 + k·h (see the module).

    With t0 = a / 10^p and h = m / 10^p in integers, t_k = (a + k·m) / 10^p: one correctly rounded
    division of two doubles, exact while a + k·m and 10^p are (below 2^53, and p ≤ 22).  A grid beyond
    that (a step such as 1/3 s, whose shortest decimal has 16 digits) is t0 + k·h in doubles.
    """
    exact = _exact(start_time, step_size, n_steps)
    if exact is None:
        return start_time + step_size * np.arange(n_steps + 1)
    a, m, p = exact
    return (a + m * np.arange(n_steps + 1, dtype=np.int64)).astype(float) / 10.0 ** p
