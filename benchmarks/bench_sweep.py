"""Sweep throughput: runs of fig7-force-k09 with the native FMUs, on local processes and through Dask.

    python benchmarks/bench_sweep.py [--runs 100] [--repeat 3]

Prints, for 1 and 2 workers, locally (a process pool) and through a
dask.distributed LocalCluster of worker processes: the median wall time of the
sweep, its runs per second, and the speed-up of 2 workers over 1.  Then the
cost of a run inside a sweep (its ``wall_time``: reset, initialisation, loop,
metrics) against the loop time of a single run (`CoSimulation.run` alone), as
a ratio.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from quadcosim.orchestrator.builds import build_native_system
from quadcosim.orchestrator.engine.cosimulation import CoSimulation
from quadcosim.orchestrator.engine.loading import load
from quadcosim.orchestrator.engine.options import RunOptions
from quadcosim.orchestrator.engine.simulation import run_grid
from quadcosim.orchestrator.engine.system import group_parameters
from quadcosim.orchestrator.experiments import Setting
from quadcosim.orchestrator.sweep import sweep

EXPERIMENT = "fig7-force-k09"


def loop_time(archive: Path) -> float:
    """Wall time of `CoSimulation.run` of one fig7 run (loading and initialisation excluded)."""
    with load(archive, EXPERIMENT) as loaded:
        cosim = CoSimulation(loaded.structure)
        try:
            start, h, n = run_grid(loaded.structure, loaded.parameter_set, RunOptions())
            cosim.initialize(start, start + n * h, group_parameters(cosim, loaded.parameter_set.values))
            began = time.perf_counter()
            cosim.run(start, h, n, RunOptions(progress=False))
            return time.perf_counter() - began
        finally:
            cosim.close()


def timed_sweep(archive: Path, runs: int, **where: object) -> tuple[float, object]:
    began = time.perf_counter()
    table = sweep(EXPERIMENT, {"admittance.Dx": [0.5 + 2.5 * i / max(1, runs - 1) for i in range(runs)]},
                  setting=Setting(RunOptions(progress=False), system=archive), **where)
    return time.perf_counter() - began, table


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=100, help="runs per sweep (default 100)")
    parser.add_argument("--repeat", type=int, default=3, help="repetitions for each median (default 3)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="quadcosim_bench_sweep_") as folder:
        archive = build_native_system(Path(folder))["linear"]
        print(f"{args.runs} runs of {EXPERIMENT} (20 s simulated each, h = 1 ms, native FMUs), medians of "
              f"{args.repeat}")
        print(f"  {'where':36s} {'workers':>7s} {'wall [s]':>9s} {'runs/s':>8s} {'2 / 1 workers':>14s}")
        tables = []
        for label in ("local processes", "Dask LocalCluster"):
            rates = {}
            for workers in (1, 2):
                def once(workers: int = workers, label: str = label) -> float:
                    if label == "local processes":
                        wall, table = timed_sweep(archive, args.runs, workers=workers)
                    else:
                        from distributed import LocalCluster

                        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                          dashboard_address=None) as cluster:
                            wall, table = timed_sweep(archive, args.runs, workers=cluster.scheduler_address)
                    tables.append(table)
                    return wall
                wall = statistics.median(once() for _ in range(args.repeat))
                rates[workers] = args.runs / wall
                ratio = f"{rates[2] / rates[1]:14.2f}" if workers == 2 else ""
                print(f"  {label:36s} {workers:7d} {wall:9.2f} {rates[workers]:8.1f} {ratio}")
        loop = statistics.median(loop_time(archive) for _ in range(max(args.repeat, 5)))
        per_run = statistics.median(float(t["wall_time"].median()) for t in tables)
        print()
        print(f"a run in a sweep (reset, initialisation, loop, metrics; median): {1e3 * per_run:.1f} ms; "
              f"the loop of a single run: {1e3 * loop:.1f} ms; ratio {per_run / loop:.2f}")


if __name__ == "__main__":
    main()
