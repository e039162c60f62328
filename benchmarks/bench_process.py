"""Whole-process times of the command line, each beside the Python imports it is held to, and the CSV writer's.

    python benchmarks/bench_process.py [--repeat N] [--no-paper]

Each row is the median wall time of N runs of a whole process (start-up, imports, the work
and the exit), and its ratio to a baseline measured in the same run: ``python -c "import
numpy"`` for the commands that run nothing, ``import numpy, scipy.linalg`` for a run without
its figure and ``import numpy, scipy.linalg, matplotlib`` for one with it (the figures need
no ``matplotlib.pyplot``). The FMUs are built into a cache of the benchmark's own first, so no
row includes a build.

**The first run.** Then the median (of N, at most 3) of a first ``run fig7-force-k09 --native``,
each into an empty cache of its own: the build of the host's binaries it waits for (whatever
cross-compilers are installed, a run builds no other platform's) and a run of 10 ms.

**The CSV writer.** Then, in this process, the median time (of N) to format the 40,001 × 68
values of fig. 8's CSV (native, 40 s at 1 ms): in repr's shortest digits on every core, as a run
writes them, against the same C code printing ``"%.17g"`` on one core; and the two texts' sizes.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PYTHON = [sys.executable, "-c"]
QUADCOSIM = [sys.executable, "-m", "quadcosim", "--quiet"]
BASELINES = {
    "numpy": [*PYTHON, "import numpy"],
    "numpy, scipy.linalg": [*PYTHON, "import numpy, scipy.linalg"],
    "numpy, scipy.linalg, matplotlib": [*PYTHON, "import numpy, scipy.linalg, matplotlib"],
}
RUN = ["run", "fig8-circle-force", "--out", "results"]


def commands(paper: bool) -> list[tuple[str, list[str], str]]:
    """(what, command, the baseline it is held to)."""
    rows = [("python -c pass", [*PYTHON, "pass"], "numpy"),
            ("quadcosim --version", [*QUADCOSIM, "--version"], "numpy"),
            ("quadcosim --help", [*QUADCOSIM, "--help"], "numpy"),
            ("quadcosim list", [*QUADCOSIM, "list"], "numpy"),
            ("quadcosim describe", [*QUADCOSIM, "describe"], "numpy")]
    for build, flags in (("native", ["--native"]), ("pythonfmu", [])):
        rows.append((f"run fig8-circle-force, {build}", [*QUADCOSIM, *RUN, *flags],
                     "numpy, scipy.linalg, matplotlib"))
        rows.append((f"run fig8-circle-force, {build}, --no-figure", [*QUADCOSIM, *RUN, *flags, "--no-figure"],
                     "numpy, scipy.linalg"))
    if paper:
        rows.append(("paper --native", [*QUADCOSIM, "paper", "--native", "--out", "paper"],
                     "numpy, scipy.linalg, matplotlib"))
    return rows


def wall(command: list[str], folder: Path, environment: dict[str, str]) -> float:
    start = time.perf_counter()
    subprocess.run(command, cwd=folder, env=environment, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - start


def first_run(folder: Path, environment: dict[str, str], repeat: int) -> None:
    """A first ``run --native`` on this machine: the host's build, then the run."""
    from quadcosim.fmus.native.build import platforms

    seconds = [wall([*QUADCOSIM, "run", "fig7-force-k09", "--native", "--no-figure", "--stop-time", "0.01", "--out",
                     "first"], folder, {**environment, "XDG_CACHE_HOME": str(folder / f"empty-cache-{k}")})
               for k in range(repeat)]
    every = ", ".join(p.name for p in platforms()[0])
    print(f"\nthe first run fig7-force-k09 --native into an empty cache, median of {repeat}: "
          f"{statistics.median(seconds):.1f} s (the host's binaries alone; quadcosim build --native builds {every})")


def csv_writer(repeat: int) -> None:
    """The formatting of fig. 8's CSV: repr's digits on every core against "%.17g" on one."""
    import numpy as np

    from quadcosim.orchestrator.builds import ensure_built
    from quadcosim.orchestrator.engine.result import STYLE_PRINTF, format_csv
    from quadcosim.orchestrator.experiments import simulate

    run = simulate(ensure_built(native=True, progress=False), "fig8-circle-force", progress=False)
    table = np.column_stack([run.time, run.data])

    def timed(**style: int) -> tuple[float, int]:
        seconds = []
        for _ in range(repeat):
            start = time.perf_counter()
            text = format_csv(table, **style)
            seconds.append(time.perf_counter() - start)
        return statistics.median(seconds), len(text)
    shortest, shortest_bytes = timed()
    printf, printf_bytes = timed(style=STYLE_PRINTF, threads=1)
    cores = len(os.sched_getaffinity(0))
    print(f"\nthe CSV writer: fig8-circle-force's {table.size:,} values ({table.shape[0]:,} x {table.shape[1]}), "
          f"medians of {repeat}")
    print(f"  repr's shortest digits, {cores} cores {shortest:9.3f} s {shortest_bytes / 1e6:7.1f} MB "
          f"{shortest / printf:6.3f} x the next row")
    print(f"  \"%.17g\", 1 core               {printf:9.3f} s {printf_bytes / 1e6:7.1f} MB")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="runs of each command (default 5); the median is shown")
    parser.add_argument("--no-paper", action="store_true", help="leave out `quadcosim paper --native` (about 10 s)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="quadcosim_bench_process_") as scratch:
        folder = Path(scratch)
        environment = {**os.environ, "XDG_CACHE_HOME": str(folder / "cache")}
        for flags in ([], ["--native"]):  # the builds, and Python's caches of compiled modules, before timing
            wall([*QUADCOSIM, *RUN, *flags, "--stop-time", "0.01"], folder, environment)
        baselines = {name: statistics.median(wall(command, folder, environment) for _ in range(args.repeat))
                     for name, command in BASELINES.items()}
        print(f"whole processes, medians of {args.repeat} (Python {sys.version.split()[0]}, {os.cpu_count()} cores)")
        heading = 'baseline: python -c "import ..."'
        print(f"  {heading:58s} {'wall [s]':>9s}")
        for name, seconds in baselines.items():
            print(f"  {name:58s} {seconds:9.3f}")
        print(f"  {'command':58s} {'wall [s]':>9s} {'/ baseline':>11s}  baseline")
        for what, command, baseline in commands(not args.no_paper):
            seconds = statistics.median(wall(command, folder, environment) for _ in range(args.repeat))
            print(f"  {what:58s} {seconds:9.3f} {seconds / baselines[baseline]:11.2f}  import {baseline}")
        first_run(folder, environment, min(args.repeat, 3))
        os.environ.update(environment)  # the benchmark's own build
        csv_writer(args.repeat)


if __name__ == "__main__":
    main()
