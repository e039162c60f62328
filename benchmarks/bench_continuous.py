"""The continuous-time master's cost beside the co-simulation's (and OMSimulator's), and its accuracy.

    python benchmarks/bench_continuous.py [--stop-time 20] [--repeat 3] [--experiments NAME ...]
                                          [--method CVODE] [--omsimulator PATH] [--convergence]

**Cost.** Every experiment runs in the native archive, with the measurement
noise off and on, under the continuous-time master (``interface="me"``,
CVODE by default, rtol 1e-8, atol 1e-10, outputs every 1 ms) and under the
native co-simulation loop at h = 1 ms, one after the other; printed: the
median wall time of ``--repeat`` runs of each (``simulate`` in this process:
opening the archive, instantiating and initialising the FMUs, the run) and
their ratio.  With the noise on, every millisecond is a time event (a new
noise sample).

**OMSimulator.** ``--omsimulator PATH`` (its installation folder or its
executable) also times, as whole processes, ``OMSimulator`` on each
experiment's Model Exchange archive (``quadcopter-native-me/EXPERIMENT.ssp``:
CVODE, rtol 1e-8, at most 1 ms a step, outputs every 1 ms, noise on as the
archive binds it) beside ``quadcosim run EXPERIMENT --interface me
--no-figure`` (noise on, its CSV every 1 ms), with the largest difference of
plant.x and plant.y between the two on the 1 ms grid.

**Convergence** (``--convergence``, noise off): the co-simulation at h = 1,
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
from quadcosim.orchestrator.engine.options import DEFAULT_INTEGRATION_METHOD, INTEGRATION_METHODS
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


def cost(archive: Path, names: list[str], stop_time: float, method: str, repeat: int) -> None:
    print(f"stop time {stop_time} s, outputs every 1 ms; medians of {repeat}; continuous-time master: {method}")
    print("| experiment | noise | continuous-time master | co-simulation, h = 1 ms | ratio |\n|---|---|---|---|---|")
    for name in names:
        for noise, overrides in (("off", QUIET), ("on", {})):
            run = partial(simulate, archive, name, stop_time=stop_time, step_size=1e-3, overrides=overrides,
                          progress=False)
            _, me = timed(partial(run, interface="me", integration={"method": method}), repeat)
            _, cs = timed(run, repeat)
            print(f"| {name} | {noise} | {me:.3f} s | {cs:.3f} s | {me / cs:.1f}× |", flush=True)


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


def omsimulator(executable: Path, archive: Path, names: list[str], stop_time: float, repeat: int) -> None:
    print(f"\nwhole processes, stop time {stop_time} s, noise on, outputs every 1 ms; medians of {repeat}")
    print("| experiment | quadcosim run --interface me | OMSimulator, Model Exchange (CVODE) | ratio | "
          "largest difference in x, y |\n|---|---|---|---|---|")
    variants = experiment_archives(archive, "me")
    with tempfile.TemporaryDirectory(prefix="bench_continuous_") as folder:
        work = Path(folder)
        for name in names:
            ours = [sys.executable, "-m", "quadcosim", "--quiet", "run", name, "--interface", "me", "--no-figure",
                    "--stop-time", repr(stop_time), "--out", str(work / "quadcosim")]
            theirs = [str(executable), str(variants[name]), f"--stopTime={stop_time!r}", "--mode=me",
                      f"--resultFile={work / 'omsimulator.csv'}"]
            written, q = timed(partial(subprocess.run, ours, check=True, capture_output=True, text=True), repeat)
            _, o = timed(partial(subprocess.run, theirs, cwd=work, check=True, capture_output=True), repeat)
            signals = ["plant.x", "plant.y"]
            grid, result = _read_csv(Path(written.stdout.split()[-1]), signals)
            other = _at_grid(*_read_csv(work / "omsimulator.csv", signals, prefix_parts=2), grid)
            difference = max(float(np.abs(result[n] - other[n]).max()) for n in signals)
            print(f"| {name} | {q:.2f} s | {o:.2f} s | {o / q:.1f}× faster | {difference:.1e} m |", flush=True)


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
    parser.add_argument("--method", choices=INTEGRATION_METHODS, default=DEFAULT_INTEGRATION_METHOD)
    parser.add_argument("--experiments", nargs="+", choices=catalogue.names(), default=catalogue.names())
    parser.add_argument("--omsimulator", type=Path, metavar="PATH",
                        help="OMSimulator's installation folder or executable: time it too")
    parser.add_argument("--convergence", action="store_true",
                        help="print the co-simulation's convergence to the continuous-time master instead")
    args = parser.parse_args()
    archive = ensure_built(native=True, progress=False)
    if args.convergence:
        convergence(archive, args.experiments, args.stop_time, args.method)
        return
    executable = None
    if args.omsimulator is not None:
        found = args.omsimulator / "bin" / "OMSimulator" if args.omsimulator.is_dir() else args.omsimulator
        executable = found if found.is_file() else shutil.which(str(args.omsimulator))
        if executable is None:
            parser.error(f"--omsimulator {args.omsimulator}: no OMSimulator executable there")
    cost(archive, args.experiments, args.stop_time, args.method, args.repeat)
    if executable is not None:
        omsimulator(Path(executable), archive, args.experiments, args.stop_time, args.repeat)


if __name__ == "__main__":
    main()
