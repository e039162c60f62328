"""The co-simulation's convergence to the continuous-time master, experiment by experiment, with wall times.

    python benchmarks/bench_continuous.py [--stop-time 20] [--noise] [--repeat 1] [--method Radau]
                                          [--experiments NAME ...] [--no-cosimulation]

For every experiment, the native archive runs once under the continuous-time
master (``interface="me"``: Model Exchange, scipy's solve_ivp, Radau, rtol
1e-8) and under the co-simulation at h = 1, 0.5 and 0.25 ms.  Printed: each
run's median wall time, and the co-simulation's largest deviation from the
continuous run on the 1 ms grid, over the positions, velocities and estimated
forces (the figures' signals) and over every continuous-time signal (every
state), with the ratio of each deviation to the next finer h's (2 for first
order).  By default the measurement noise is off (``--noise``: on; its samples
are then one time event per millisecond, and h stays at or below that
millisecond, where the co-simulation draws every sample too).  ``--method``
chooses solve_ivp's method, ``--experiments`` some of the experiments, and
``--no-cosimulation`` times the continuous-time master alone.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable
from functools import partial

import numpy as np

from quadcosim.fmus import COMPONENTS
from quadcosim.fmus.declarations import INTERFACES
from quadcosim.fmus.native.generate import NATIVE_MODELS
from quadcosim.orchestrator import catalogue
from quadcosim.orchestrator.builds import ensure_built
from quadcosim.orchestrator.engine.options import DEFAULT_INTEGRATION_METHOD, INTEGRATION_METHODS
from quadcosim.orchestrator.engine.result import Result
from quadcosim.orchestrator.experiments import simulate

QUIET = {"plant.noise_variance_position": 0.0, "plant.noise_variance_attitude": 0.0}
STEPS = (1e-3, 5e-4, 2.5e-4)
#: The signals of the figures: the vehicle's position and velocity, the estimated force.
FIGURE_SIGNALS = [f"plant.{n}" for n in ("x", "y", "z", "vx", "vy", "vz")] + [f"estimator.F{a}" for a in "xyz"]


def timed(run: Callable[[], Result], repeat: int) -> tuple[Result, float]:
    seconds, result = [], None
    for _ in range(repeat):
        start = time.perf_counter()
        result = run()
        seconds.append(time.perf_counter() - start)
    return result, statistics.median(seconds)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop-time", type=float, default=20.0)
    parser.add_argument("--noise", action="store_true", help="keep the measurement noise on")
    parser.add_argument("--repeat", type=int, default=1)
    parser.add_argument("--method", choices=INTEGRATION_METHODS, default=DEFAULT_INTEGRATION_METHOD)
    parser.add_argument("--experiments", nargs="+", choices=catalogue.names(), default=catalogue.names())
    parser.add_argument("--no-cosimulation", action="store_true", help="time the continuous-time master alone")
    args = parser.parse_args()
    archive = ensure_built(native=True, progress=False)
    overrides = {} if args.noise else QUIET
    # the outputs that hold the continuous states: the plant's, the estimator's, the admittance's X_r and v_r
    states = [f"{c}.{o}" for c in COMPONENTS for o in NATIVE_MODELS[c].state_outputs(INTERFACES[c])]
    print(f"stop time {args.stop_time} s, noise {'on' if args.noise else 'off'}, {args.method}; deviations on the "
          "1 ms grid")
    for name in args.experiments:
        me, me_seconds = timed(partial(simulate, archive, name, stop_time=args.stop_time, step_size=1e-3,
                                       overrides=overrides, interface="me", progress=False,
                                       integration={"method": args.method}), args.repeat)
        print(f"\n{name}: continuous-time master {me_seconds:.2f} s")
        previous = None
        for h in () if args.no_cosimulation else STEPS:
            cs, cs_seconds = timed(partial(simulate, archive, name, stop_time=args.stop_time, step_size=h,
                                           overrides=overrides, progress=False), args.repeat)
            cs = cs.every(int(round(1e-3 / h)))
            figure = max(float(np.abs(cs[n] - me[n]).max()) for n in FIGURE_SIGNALS)
            every = max(float(np.abs(cs[n] - me[n]).max()) for n in states)
            ratios = "" if previous is None else f"  ratios {previous[0] / figure:.2f}, {previous[1] / every:.2f}"
            print(f"  h = {h * 1e3:g} ms: co-simulation {cs_seconds:.2f} s; deviation {figure:.3e} (figure "
                  f"signals), {every:.3e} (every state){ratios}")
            previous = (figure, every)


if __name__ == "__main__":
    main()
