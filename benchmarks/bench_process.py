"""Whole-process times of the command line, each beside the Python imports it is held to.

    python benchmarks/bench_process.py [--repeat N] [--no-paper]

Each row is the median wall time of N runs of a whole process (start-up, imports, the work
and the exit), and its ratio to a baseline measured in the same run: ``python -c "import
numpy"`` for the commands that run nothing, ``import numpy, scipy.linalg`` for a run without
its figure and ``import numpy, scipy.linalg, matplotlib.pyplot`` for one with it. The FMUs
are built into a cache of the benchmark's own first, so no row includes a build.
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
    "numpy, scipy.linalg, matplotlib.pyplot": [*PYTHON, "import numpy, scipy.linalg, matplotlib.pyplot"],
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
                     "numpy, scipy.linalg, matplotlib.pyplot"))
        rows.append((f"run fig8-circle-force, {build}, --no-figure", [*QUADCOSIM, *RUN, *flags, "--no-figure"],
                     "numpy, scipy.linalg"))
    if paper:
        rows.append(("paper --native", [*QUADCOSIM, "paper", "--native", "--out", "paper"],
                     "numpy, scipy.linalg, matplotlib.pyplot"))
    return rows


def wall(command: list[str], folder: Path, environment: dict[str, str]) -> float:
    start = time.perf_counter()
    subprocess.run(command, cwd=folder, env=environment, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - start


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


if __name__ == "__main__":
    main()
