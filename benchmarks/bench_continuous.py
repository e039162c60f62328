"""The continuous-time master's cost beside the co-simulation's (and OMSimulator's), and its accuracy.

    python benchmarks/bench_continuous.py [--stop-time 20] [--repeat 3] [--experiments NAME ...]
                                          [--methods CVODE CVODE-Adams] [--omsimulator PATH] [--convergence]

**Cost.** Every experiment runs in the native archive, with the measurement
noise off and on, under the continuous-time master (``interface="me"``,
rtol 1e-8, atol 1e-10, outputs every 1 ms) with each of ``--methods`` (by
default CVODE's BDF and Adams) and under the native co-simulation loop at
h = 1 ms, one after the other; printed: the median wall time of ``--repeat``
runs of each (``simulate`` in this process: opening the archive,
instantiating and initialising the FMUs, the run) and their ratio.  With the
noise on, every millisecond is a time event (a new noise sample).

**OMSimulator.** ``--omsimulator PATH`` (its installation folder or its
executable) also times, as whole processes, ``OMSimulator`` on each
experiment's Model Exchange archive (``quadcopter-native-me/EXPERIMENT.ssp``:
CVODE, rtol 1e-8, at most 1 ms a step, outputs every 1 ms, noise on as the
archive binds it) beside ``quadcosim run EXPERIMENT --interface me
--no-figure`` with each method (noise on, its CSV every 1 ms), with the
largest difference of plant.x and plant.y between the two on the 1 ms grid.

**Convergence** (``--convergence``, noise off, the first of ``--methods``): the co-simulation at h = 1,
0.5 and 0.25 ms against the continuous-time master, its largest deviation on
the 1 ms grid over the positions, velocities and estimated forces (the
figures' signals) and over every continuous-time signal (every state), with
the ratio of each deviation to the next finer h's (2 for first order).
"""

from __future__ import annotations

import argparse
import csv
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path

import numpy as np

from quadcosim.fmus import COMPONENTS
from quadcosim.fmus.declarations import INTERFACES
from quadcosim.fmus.native.generate import NATIVE_MODELS
from quadcosim.orchestrator import catalogue
from quadcosim.orchestrator.builds import ensure_built, experiment_archives
from quadcosim.orchestrator.engine.options import CVODE_METHODS, INTEGRATION_METHODS
from quadcosim.orchestrator.experiments import simulate

QUIET = {"plant.noise_variance_position": 0.0, "plant.noise_variance_attitude": 0.0}
STEPS = (1e-3, 5e-4, 2.5e-4)
#: The signals of the figures: the vehicle's position and velocity, the estimated force.
FIGURE_SIGNALS = [f"plant.{n}" for n in ("x", "y", "z", "vx", "vy", "vz")] + [f"estimator.F{a}" for a in "xyz"]


def timed(run: Callable[[], object], repeat: int) -> tuple[object, float]:
    """The last result of ``repeat`` runs, and their median wall time."""
    seconds, result = [], None
    for _ in range(repeat):
        start = time.perf_counter()
        result = run()
        seconds.append(time.perf_counter() - start)
    return result, statistics.median(seconds)


def cost(archive: Path, names: list[str], stop_time: float, methods: list[str], repeat: int) -> None:
    print(f"stop time {stop_time} s, outputs every 1 ms; medians of {repeat}; each continuous-time run beside the "
          "native co-simulation at h = 1 ms, and their ratio")
    print(f"| experiment | noise | {' | '.join(methods)} | co-simulation |\n|---|---|{'---|' * len(methods)}---|")
    for name in names:
        for noise, overrides in (("off", QUIET), ("on", {})):
            run = partial(simulate, archive, name, stop_time=stop_time, step_size=1e-3, overrides=overrides,
                          progress=False)
            seconds = [timed(partial(run, interface="me", integration={"method": m}), repeat)[1] for m in methods]
            _, cs = timed(run, repeat)
            cells = " | ".join(f"{me:.3f} s ({me / cs:.1f}×)" for me in seconds)
            print(f"| {name} | {noise} | {cells} | {cs:.3f} s |", flush=True)


def _read_csv(path: Path, names: list[str], prefix_parts: int = 0) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """A CSV's time column and its columns ``names``, each header stripped of its first ``prefix_parts`` dotted
    parts (OMSimulator's model and root system)."""
    with path.open(newline="") as file:
        rows = [row for row in csv.reader(file) if row and not row[0].startswith("#")]
    header = [h.split(".", prefix_parts)[-1] for h in rows[0]]
    data = np.array(rows[1:], dtype=float)
    return data[:, 0], {n: data[:, header.index(n)] for n in names}


def _at_grid(time: np.ndarray, columns: dict[str, np.ndarray], grid: np.ndarray) -> dict[str, np.ndarray]:
    """The values at the points of ``grid``, each point's last row (OMSimulator writes a point before and after
    its events)."""
    last = {round(float(t), 9): i for i, t in enumerate(time)}
    index = [last[round(float(t), 9)] for t in grid]
    return {n: values[index] for n, values in columns.items()}


def omsimulator(executable: Path, archive: Path, names: list[str], stop_time: float, methods: list[str],
                repeat: int) -> None:
    print(f"\nwhole processes, stop time {stop_time} s, noise on, outputs every 1 ms; medians of {repeat}; the "
          "largest difference in plant.x, plant.y from OMSimulator on the 1 ms grid")
    print(f"| experiment | {' | '.join(f'quadcosim run --method {m}' for m in methods)} | OMSimulator, Model "
          f"Exchange (CVODE) |\n|---|{'---|' * len(methods)}---|")
    variants = experiment_archives(archive, "me")
    signals = ["plant.x", "plant.y"]
    with tempfile.TemporaryDirectory(prefix="bench_continuous_") as folder:
        work = Path(folder)
        for name in names:
            theirs = [str(executable), str(variants[name]), f"--stopTime={stop_time!r}", "--mode=me",
                      f"--resultFile={work / 'omsimulator.csv'}"]
            _, o = timed(partial(subprocess.run, theirs, cwd=work, check=True, capture_output=True), repeat)
            other = _read_csv(work / "omsimulator.csv", signals, prefix_parts=2)
            cells = []
            for method in methods:
                ours = [sys.executable, "-m", "quadcosim", "--quiet", "run", name, "--interface", "me",
                        "--method", method, "--no-figure", "--stop-time", repr(stop_time), "--out",
                        str(work / "quadcosim")]
                written, q = timed(partial(subprocess.run, ours, check=True, capture_output=True, text=True), repeat)
                grid, result = _read_csv(Path(written.stdout.split()[-1]), signals)
                at_grid = _at_grid(*other, grid)
                difference = max(float(np.abs(result[n] - at_grid[n]).max()) for n in signals)
                cells.append(f"{q:.2f} s ({o / q:.1f}× faster; {difference:.1e} m)")
            print(f"| {name} | {' | '.join(cells)} | {o:.2f} s |", flush=True)


def convergence(archive: Path, names: list[str], stop_time: float, method: str) -> None:
    # the outputs that hold the continuous states: the plant's, the estimator's, the admittance's X_r and v_r
    states = [f"{c}.{o}" for c in COMPONENTS for o in NATIVE_MODELS[c].state_outputs(INTERFACES[c])]
    print(f"\nconvergence: stop time {stop_time} s, noise off, {method}; deviations on the 1 ms grid")
    for name in names:
        me, me_seconds = timed(partial(simulate, archive, name, stop_time=stop_time, step_size=1e-3, overrides=QUIET,
                                       interface="me", progress=False, integration={"method": method}), 1)
        print(f"\n{name}: continuous-time master {me_seconds:.2f} s")
        previous = None
        for h in STEPS:
            cs, cs_seconds = timed(partial(simulate, archive, name, stop_time=stop_time, step_size=h,
                                           overrides=QUIET, progress=False), 1)
            cs = cs.every(int(round(1e-3 / h)))
            figure = max(float(np.abs(cs[n] - me[n]).max()) for n in FIGURE_SIGNALS)
            every = max(float(np.abs(cs[n] - me[n]).max()) for n in states)
            ratios = "" if previous is None else f"  ratios {previous[0] / figure:.2f}, {previous[1] / every:.2f}"
            print(f"  h = {h * 1e3:g} ms: co-simulation {cs_seconds:.2f} s; deviation {figure:.3e} (figure "
                  f"signals), {every:.3e} (every state){ratios}")
            previous = (figure, every)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop-time", type=float, default=20.0)
    parser.add_argument("--repeat", type=int, default=3, help="runs of each (default 3); the median is shown")
    parser.add_argument("--methods", nargs="+", choices=INTEGRATION_METHODS, default=list(CVODE_METHODS),
                        help="the continuous-time master's methods to time (default: both of CVODE's)")
    parser.add_argument("--experiments", nargs="+", choices=catalogue.names(), default=catalogue.names())
    parser.add_argument("--omsimulator", type=Path, metavar="PATH",
                        help="OMSimulator's installation folder or executable: time it too")
    parser.add_argument("--convergence", action="store_true",
                        help="print the co-simulation's convergence to the continuous-time master instead")
    args = parser.parse_args()
    archive = ensure_built(native=True, progress=False)
    if args.convergence:
        convergence(archive, args.experiments, args.stop_time, args.methods[0])
        return
    executable = None
    if args.omsimulator is not None:
        found = args.omsimulator / "bin" / "OMSimulator" if args.omsimulator.is_dir() else args.omsimulator
        executable = found if found.is_file() else shutil.which(str(args.omsimulator))
        if executable is None:
            parser.error(f"--omsimulator {args.omsimulator}: no OMSimulator executable there")
    cost(archive, args.experiments, args.stop_time, args.methods, args.repeat)
    if executable is not None:
        omsimulator(Path(executable), archive, args.experiments, args.stop_time, args.methods, args.repeat)


if __name__ == "__main__":
    main()
