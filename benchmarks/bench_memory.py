"""Memory that FMU instances and host threads leave behind: what each costs the process once it is gone.

    python benchmarks/bench_memory.py [--cycles N] [--threads N]

Instances: the growth of the resident set over N instantiate-step-free cycles of one FMU
under fmpy (each cycle unpacks the FMU afresh, as `Component` does), divided by N, after N
cycles to warm up (numpy's, scipy's and the allocator's first growth is not a leak); the
median of three processes. Threads: the peak resident set of the C
test host (``tests/c_host/thread_host.c``) stepping a pythonfmu plant with each step on a
thread of its own, at N threads against N/10, divided by the difference. Figures in kB;
what is left below about 1 kB is noise or pythonfmu's own (docs/internals.md).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import fmpy

from quadcosim.orchestrator.builds import ensure_built

HERE = Path(__file__).resolve().parent
THREAD_HOST = HERE.parent / "tests" / "c_host" / "thread_host.c"

CYCLES = """
import gc, os, sys
from quadcosim.orchestrator.engine.component import Component
from quadcosim.orchestrator.engine.loading import open_component

def cycle():
    with open_component(sys.argv[1], "instance") as instance:
        instance.setup(0.0)
        instance.exit_initialization()
        instance.step(0.0, 1e-3)

def resident():
    gc.collect()
    with open("/proc/self/statm") as statm:
        return int(statm.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")

for _ in range(int(sys.argv[2])):
    cycle()
start = resident()
for _ in range(int(sys.argv[2])):
    cycle()
print((resident() - start) / int(sys.argv[2]) / 1024)
"""


def per_instance(fmu: Path, cycles: int) -> float:
    """kB of resident memory that one instance of ``fmu`` leaves behind (median of three processes)."""
    runs = [float(subprocess.run([sys.executable, "-c", CYCLES, str(fmu), str(cycles)], check=True,
                                 capture_output=True, text=True).stdout) for _ in range(3)]
    return statistics.median(runs)


def peak_resident_kb(command: list[str]) -> int:
    """The peak resident set of ``command``, in kB, as the kernel accounts it to the child."""
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, env={})
    _, status, usage = os.wait4(process.pid, 0)
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"{command[0]} failed with status {os.waitstatus_to_exitcode(status)}")
    return usage.ru_maxrss


def per_thread(fmu: Path, threads: int, folder: Path) -> float:
    """kB of peak resident memory that each host thread calling a pythonfmu FMU adds."""
    binary = folder / "thread_host"
    headers = Path(fmpy.__file__).parent / "c-code"
    subprocess.run(["cc", "-std=c99", "-O1", f"-I{headers}", str(THREAD_HOST), "-o", str(binary), "-ldl",
                    "-lpthread"], check=True)
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(folder / "fmu")
    identifier = fmpy.read_model_description(str(fmu)).coSimulation.modelIdentifier
    few, many = (peak_resident_kb([str(binary), identifier, str(n), str(folder / "fmu")])
                 for n in (threads // 10, threads))
    return (many - few) / (threads - threads // 10)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=150,
                        help="instance cycles measured per process, after as many (default 150)")
    parser.add_argument("--threads", type=int, default=1000, help="host threads (default 1000)")
    args = parser.parse_args()
    pythonfmu, native = Path(ensure_built()).parent, Path(ensure_built(native=True)).parent
    print(f"left behind by one instance, kB (median of 3 processes of {args.cycles} cycles)")
    for name in ("plant", "estimator", "human"):
        print(f"  {name:10} pythonfmu {per_instance(pythonfmu / f'{name}.fmu', args.cycles):7.2f}"
              f"   native {per_instance(native / f'{name}.fmu', args.cycles):7.2f}")
    with tempfile.TemporaryDirectory() as folder:
        print(f"left behind by one host thread, kB ({args.threads} threads against {args.threads // 10})")
        print(f"  plant      pythonfmu {per_thread(pythonfmu / 'plant.fmu', args.threads, Path(folder)):7.2f}")


if __name__ == "__main__":
    main()
