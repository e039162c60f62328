"""Co-simulation speed against the monolithic loop, on fig8-circle-force with the noise off.

    python benchmarks/bench_cosim.py [--stop-time 40] [--repeat 3]

Prints, for the orchestrator with the pythonfmu SSP and with the native SSP,
each with the compiled master loop and the plain-Python one, and for the
monolithic reference: the median wall time of the loop (loading excluded),
the real-time factor and the ratio to the reference; the initialisation's
time; the Python loop's cost against the compiled one's; the
whole-process time of ``quadcosim run``; where the co-simulation's time goes,
from the compiled loop's own clock around each FMI call; and how the cost
grows with the number of steps, with each step size's deviation from the
finest; and the same archives' speed in ecos, libcosim and fmpy's SSP master beside quadcosim's,
with the floor of the pythonfmu archive in ecos with its CSV.

``--fast-path-only`` measures the pythonfmu FMUs' fast path alone: the pythonfmu
loop and ecos's run of the pythonfmu archive, each with the fast path and with
the status shim alone (every call forwarded to pythonfmu, as for an instance
that offers no buffers), in the same run.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import zipfile
from collections import defaultdict
from collections.abc import Callable, Sequence
from pathlib import Path

import fmpy
import numpy as np

from quadcosim import ssp
from quadcosim.fmus import protocol
from quadcosim.orchestrator.builds import ensure_built
from quadcosim.orchestrator.container import build_container
from quadcosim.orchestrator.engine.cosimulation import CoSimulation
from quadcosim.orchestrator.engine.errors import ConfigurationError
from quadcosim.orchestrator.engine.grid import steps_between
from quadcosim.orchestrator.engine.loading import load
from quadcosim.orchestrator.engine.options import LOOPS, RunOptions
from quadcosim.orchestrator.engine.result import Result
from quadcosim.orchestrator.engine.stepping import DEFAULT_LOOP
from quadcosim.orchestrator.engine.structure import read_ssv
from quadcosim.orchestrator.engine.system import group_parameters
from quadcosim.orchestrator.experiments import simulate
from quadcosim.orchestrator.reference import simulate_reference

EXPERIMENT = "fig8-circle-force"
QUIET = {"plant.noise_variance_position": 0.0, "plant.noise_variance_attitude": 0.0}


def cosimulation_loop(archive: Path, stop_time: float, step: float, timed: bool = False,
                      loop: str | None = None) -> tuple[float, Result, dict[tuple[str, str], float]]:
    """Wall time of `CoSimulation.run` alone, the result and, if ``timed``, the seconds per FMI call."""
    with load(archive, EXPERIMENT) as loaded:
        cosim = CoSimulation(loaded.structure)
        try:
            values = {**loaded.parameter_set.values, **QUIET}
            n = steps_between(0.0, stop_time, step)
            cosim.initialize(0.0, n * step, group_parameters(cosim, values))
            start = time.perf_counter()
            result = cosim.run(0.0, step, n, RunOptions(progress=False, loop=loop), timed=timed)
            return time.perf_counter() - start, result, cosim.call_seconds
        finally:
            cosim.close()


def initialization(archive: Path) -> float:
    """Wall time of `CoSimulation.initialize`: the parameters set and every FMU's initialisation, in which
    the estimator solves its Riccati equation (and the native FMUs compute their matrices)."""
    with load(archive, EXPERIMENT) as loaded:
        cosim = CoSimulation(loaded.structure)
        try:
            values = {**loaded.parameter_set.values, **QUIET}
            start = time.perf_counter()
            cosim.initialize(0.0, 1.0, group_parameters(cosim, values))
            return time.perf_counter() - start
        finally:
            cosim.close()


def reference_loop(stop_time: float, step: float) -> tuple[float, dict[str, np.ndarray]]:
    values = {**read_ssv(ssp.DIR / f"{EXPERIMENT}.ssv").values, **QUIET}
    start = time.perf_counter()
    result = simulate_reference(stop_time, step, values)
    return time.perf_counter() - start, result


def whole_process(archive: Path, stop_time: float, out: Path) -> float:
    """Wall time of ``quadcosim run``, started in ``out`` so that the installed package is imported."""
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "quadcosim", "run", EXPERIMENT, "--system", str(archive),
                    "--stop-time", str(stop_time), *(a for name in QUIET for a in ("--set", f"{name}=0")),
                    "--out", str(out)],
                   check=True, capture_output=True, cwd=out)
    return time.perf_counter() - start


#: What makes the shim forward every call (the status shim alone): no instance is ever filed for it to take, as
#: `QuadcosimSlave.__init__` files them under `protocol.NEW_SLAVES`.
FORWARDED = ("type('Forwarded', (dict,), {'__setitem__': lambda self, key, value: None})()")


def forwarding_archive(archive: Path, folder: Path) -> Path:
    """A copy of the pythonfmu ``archive`` whose FMUs, in a host that is not a Python process, start a Python that
    files no instance for the shim: each FMU's runtime resource names one more site folder, whose ``.pth`` file
    (run by site.addsitedir) sets `protocol.NEW_SLAVES` to `FORWARDED`."""
    site = folder / "forwarding-site"
    site.mkdir(parents=True, exist_ok=True)
    (site / "quadcosim_forwarded.pth").write_text(f"import sys; sys.{protocol.NEW_SLAVES} = {FORWARDED}\n")
    copy = folder / f"{archive.stem}-forwarded.ssp"
    with zipfile.ZipFile(archive) as ssp_in, zipfile.ZipFile(copy, "w", zipfile.ZIP_DEFLATED) as ssp_out:
        for member in ssp_in.namelist():
            data = ssp_in.read(member)
            if member.endswith(".fmu"):
                data = _with_site(data, site)
            ssp_out.writestr(member, data)
    return copy


def _with_site(fmu: bytes, site: Path) -> bytes:
    import io

    out = io.BytesIO()
    with zipfile.ZipFile(io.BytesIO(fmu)) as fmu_in, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as fmu_out:
        for member in fmu_in.namelist():
            data = fmu_in.read(member)
            if member == f"resources/{protocol.PYTHON_RUNTIME}":
                data += f"site {site}\n".encode()
            fmu_out.writestr(member, data)
    return out.getvalue()


def fast_path(archive: Path, stop: float, repeat: int, folder: Path) -> None:
    """The pythonfmu loop and ecos's run of the pythonfmu archive, with the fast path and with the status shim
    alone, and the ratio of each pair (medians, in the same run)."""
    def loop(forwarded: bool) -> float:
        if forwarded:
            setattr(sys, protocol.NEW_SLAVES, eval(FORWARDED))  # noqa: S307 - the constant above
        else:
            sys.__dict__.pop(protocol.NEW_SLAVES, None)
        try:
            return cosimulation_loop(archive, stop, 1e-3)[0]
        finally:
            sys.__dict__.pop(protocol.NEW_SLAVES, None)

    print()
    print(f"the pythonfmu FMUs' fast path: {EXPERIMENT} (noise off) for the loop, {ENGINE_EXPERIMENT} for ecos; "
          f"{stop:g} s simulated, medians of {repeat}")
    print(f"  {'run':48s} {'fast path [s]':>14s} {'shim alone [s]':>15s} {'ratio':>7s}")
    rows = [("pythonfmu loop (CoSimulation.run)", lambda: loop(False), lambda: loop(True))]
    binary = ecos_command(folder)
    if binary is not None:
        forwarded = forwarding_archive(archive, folder)
        rows.append(("ecos command line, --noCsv, whole process",
                     lambda: ecos_run(binary, archive, stop, folder / "ecos", "--noCsv"),
                     lambda: ecos_run(binary, forwarded, stop, folder / "ecos", "--noCsv")))
    for label, fast, alone in rows:
        walls = [median_of(repeat, run) for run in (fast, alone)]
        print(f"  {label:48s} {walls[0]:14.3f} {walls[1]:15.3f} {walls[1] / walls[0]:6.2f}x")
    if binary is None:
        print("  ecos: not measured (pip install ecospy tbb)")


def median_of(repeat: int, run: Callable[[], float]) -> float:
    return statistics.median(run() for _ in range(repeat))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--stop-time", type=float, default=40.0, help="simulated time [s] (default 40)")
    parser.add_argument("--repeat", type=int, default=3, help="repetitions for each median (default 3)")
    engine_runs = parser.add_mutually_exclusive_group()
    engine_runs.add_argument("--no-engines", action="store_true", help="skip the runs in the other engines")
    engine_runs.add_argument("--engines-only", action="store_true", help="only the runs in quadcosim and the "
                             "other engines (the last section)")
    engine_runs.add_argument("--fast-path-only", action="store_true", help="only the pythonfmu FMUs' fast path "
                             "against the status shim alone")
    args = parser.parse_args()
    stop, h = args.stop_time, 1e-3

    with tempfile.TemporaryDirectory(prefix="quadcosim_bench_") as folder:
        folder = Path(folder)
        # the archives that `quadcosim run` uses, from the user's cache (built there first if need be)
        archive = ensure_built()
        systems = {"pythonfmu": archive, "pythonfmu nonlinear": ensure_built(plant="nonlinear")}
        if shutil.which("cc"):
            systems.update({"native": ensure_built(native=True),
                            "native nonlinear": ensure_built(plant="nonlinear", native=True)})
        if args.engines_only:
            engines(systems, min(args.stop_time, 20.0), args.repeat, folder)
            return
        if args.fast_path_only:
            fast_path(archive, min(args.stop_time, 20.0), args.repeat, folder)
            return
        n = steps_between(0.0, stop, h)
        print(f"{EXPERIMENT}: {stop:g} s simulated, h = {h * 1e3:g} ms, {n} communication steps, six FMUs, "
              f"noise off; medians of {args.repeat}")

        reference = median_of(args.repeat, lambda: reference_loop(stop, h)[0])
        loops = [loop for loop in LOOPS if loop != "compiled" or DEFAULT_LOOP == "compiled"]
        loop_wall = {(label, loop): median_of(args.repeat, lambda s=s, loop=loop: cosimulation_loop(s, stop, h,
                                                                                                     loop=loop)[0])
                     for label, s in systems.items() for loop in loops}
        rows = [(f"orchestrator, {label} SSP, {loop} loop", wall) for (label, loop), wall in loop_wall.items()]
        rows.append(("monolithic reference (loop)", reference))
        rows += [(f"quadcosim run, whole process, {label}",
                  median_of(args.repeat, lambda s=s: whole_process(s, stop, folder / "out")))
                 for label, s in systems.items()]
        print()
        print(f"{'run':52s} {'wall [s]':>9s} {'x real time':>12s} {'/ reference':>12s}")
        for label, wall in rows:
            print(f"{label:52s} {wall:9.3f} {stop / wall:12.1f} {wall / reference:12.1f}")
        if "native" not in systems:
            print("orchestrator, native SSP: not measured (no C compiler)")
        print()
        print("initialisation (CoSimulation.initialize: parameters set, each FMU initialised, the Kalman gain "
              "solved), medians:")
        for label, system in systems.items():
            print(f"  {label:20s} {1e3 * median_of(max(args.repeat, 5), lambda s=system: initialization(s)):8.2f} ms")
        if "compiled" in loops:
            print()
            print("the plain-Python master loop against the compiled one (wall time ratio):")
            for label in systems:
                print(f"  {label:20s} {loop_wall[label, 'python'] / loop_wall[label, 'compiled']:5.2f}x")
        else:
            print("compiled master loop: not measured (not built)")

        for label, system in systems.items():
            total, _, spent = cosimulation_loop(system, stop, h, timed=True)
            print()
            print(f"where the time goes, {label} SSP, {DEFAULT_LOOP} loop (one instrumented run, {total:.3f} s):")
            by_component: dict[str, float] = defaultdict(float)
            for (component, _), seconds in sorted(spent.items()):
                by_component[component] += seconds
            calls = {"fmi2GetReal": "get", "fmi2SetReal": "set", "fmi2DoStep": "doStep"}
            for component, seconds in by_component.items():
                detail = ", ".join(f"{calls[k]} {100 * s / total:.1f}%" for (c, k), s in sorted(spent.items())
                                   if c == component and s > 0)
                print(f"  {component:12s} {100 * seconds / total:5.1f}%  ({detail})")
            master = total - sum(spent.values())
            print(f"  {'master':12s} {100 * master / total:5.1f}%  (outside FMU calls)")

        print()
        print("how cost grows (co-simulation loop, one run each):")
        print(f"  {'h [ms]':>7s} {'steps':>7s} {'wall [s]':>9s} {'us/step':>8s} {'max |x - x(0.5 ms)| [m]':>26s}")
        runs = {step: cosimulation_loop(archive, stop, step)[:2] for step in (0.01, 0.005, 0.002, 0.001, 0.0005)}
        finest = runs[0.0005][1]
        common = np.arange(0.0, stop + 1e-9, 0.01)
        for step, (wall, result) in runs.items():
            steps = steps_between(0.0, stop, step)
            pick = lambda r, name: np.interp(common, r.time, r[name])
            deviation = max(np.abs(pick(result, f"plant.{a}") - pick(finest, f"plant.{a}")).max() for a in "xy")
            print(f"  {step * 1e3:7g} {steps:7d} {wall:9.3f} {1e6 * wall / steps:8.1f} {deviation:26.2e}")


        if not args.no_engines:
            engines(systems, min(args.stop_time, 20.0), args.repeat, folder)


#: The experiment the other engines run: the archive's default, which its SystemStructure.ssd binds (ecos by name).
ENGINE_EXPERIMENT = ssp.DEFAULT_EXPERIMENT
#: ecos's run with its CSV of every variable, as it starts by default and as it starts on one core.
ECOS_CSV, ECOS_CSV_ONE_CORE = "its CSV of every variable (the default)", "its CSV, on one core (taskset -c 0)"


def ecos_command(tmp: Path) -> Path | None:
    """The ecos command line of the ecospy wheel, made executable (the wheel installs it without the bit)."""
    spec = importlib.util.find_spec("ecospy")  # found, not imported
    if spec is None:
        return None
    binary = tmp / "ecos-command"
    if not binary.exists():
        shutil.copy(Path(spec.origin).parent / "binaries" / "ecos", binary)
        binary.chmod(0o755)
    return binary


def ecos_run(binary: Path, archive: Path, stop: float, out: Path, *options: str, launcher: Sequence[str] = ()) -> float:
    """Wall time of ``ecos simulate`` with ``options`` (a whole process: loading, initialisation, the run, the CSV
    unless ``--noCsv``), started through ``launcher`` (such as ``taskset -c 0``) if given."""
    (out / "tmp").mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    subprocess.run([*launcher, str(binary), "simulate", "--path", str(archive), "--stepSize", "0.001",
                    "--stopTime", repr(stop), "--parameterSet", ENGINE_EXPERIMENT, "--logLevel", "warn", *options],
                   check=True, capture_output=True, cwd=out,
                   env={**os.environ, "TMPDIR": str(out / "tmp"),  # where ecos leaves the SSP it unpacks
                        "LD_LIBRARY_PATH": os.pathsep.join(filter(None, [  # oneTBB, from pip's tbb wheel
                            str(Path(sys.prefix) / "lib"), os.environ.get("LD_LIBRARY_PATH")]))})
    return time.perf_counter() - start


def libcosim_run(archive: Path, stop: float, out: Path) -> float | None:
    """Wall time of libcosim loading ``EXPERIMENT.ssd`` of the unpacked archive and running it."""
    try:
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    except ImportError:
        return None
    folder = out / archive.stem
    if not folder.exists():
        with zipfile.ZipFile(archive) as zf:
            zf.extractall(folder)
    log_output_level(CosimLogLevel.ERROR)
    start = time.perf_counter()
    execution = CosimExecution.from_ssp_file(str(folder / f"{ENGINE_EXPERIMENT}.ssd"), step_size=1_000_000)
    execution.simulate_until(round(stop * 1e9))
    wall = time.perf_counter() - start
    del execution
    return wall


def fmpy_run(archive: Path, stop: float) -> float:
    """Wall time of fmpy's own SSP master on the archive, given the experiment's SSV from its resources."""
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import read_ssv as fmpy_read_ssv

    start = time.perf_counter()
    simulate_ssp(str(archive), stop_time=stop, step_size=1e-3,
                 parameter_set=fmpy_read_ssv(str(archive), f"resources/{ENGINE_EXPERIMENT}.ssv"))
    return time.perf_counter() - start


def quadcosim_run(archive: Path, stop: float, algorithm: str) -> float:
    """Wall time of `simulate` (loading, initialisation and the run), as the engines are timed."""
    start = time.perf_counter()
    simulate(archive, ENGINE_EXPERIMENT, stop_time=stop, progress=False, algorithm=algorithm)
    return time.perf_counter() - start


def container_run(container: Path, stop: float) -> float:
    """Wall time of ``fmpy.simulate_fmu`` on the loop packed as one FMU (`build_container`), loading included."""
    start = time.perf_counter()
    fmpy.simulate_fmu(str(container), stop_time=stop, step_size=1e-3)
    return time.perf_counter() - start


def engine_runs(archive: Path, stop: float, binary: Path | None, folder: Path) -> dict[str, Callable[[], float]]:
    """Each engine's run of ``archive``, as a function that returns its wall time."""
    runs = {f"quadcosim, {a}": (lambda a=a: quadcosim_run(archive, stop, a)) for a in ("ordered", "jacobi")}
    if binary is not None:
        for label, options in (("--noCsv", ["--noCsv"]), (ECOS_CSV, []),
                               ("its CSV, --noParallel", ["--noParallel"])):
            runs[f"ecos command line, {label}"] = lambda options=options: ecos_run(binary, archive, stop,
                                                                                  folder / "ecos", *options)
        if shutil.which("taskset"):  # the same process on one core: the interpreter then never moves between cores
            runs[f"ecos command line, {ECOS_CSV_ONE_CORE}"] = lambda: ecos_run(
                binary, archive, stop, folder / "ecos", launcher=("taskset", "-c", "0"))
    if libcosim_run(archive, 0.01, folder / "libcosim") is not None:
        runs["libcosim (libcosimpy)"] = lambda: libcosim_run(archive, stop, folder / "libcosim")
    runs["fmpy.ssp.simulation.simulate_ssp"] = lambda: fmpy_run(archive, stop)
    try:
        container = build_container(archive, ENGINE_EXPERIMENT, folder / "containers" / archive.stem / "loop.fmu")
    except ConfigurationError:  # no FMU Manipulation Toolbox
        return runs
    runs["fmpy.simulate_fmu, the loop as one FMU (build --container)"] = lambda: container_run(container, stop)
    return runs


def engines(systems: dict[str, Path], stop: float, repeat: int, folder: Path) -> None:
    """The same archives in quadcosim, ecos, libcosim and fmpy's SSP master, measured in this run (noise on, as
    the archive binds the experiment), and the floor of the pythonfmu archive in ecos with its CSV."""
    print()
    print(f"other engines: {ENGINE_EXPERIMENT}, {stop:g} s simulated, h = 1 ms, the archive's parameter set; "
          f"medians of {repeat}, loading included")
    binary = ecos_command(folder)
    print(f"  {'engine':62s} {'build':10s} {'wall [s]':>9s} {'x real time':>12s}")
    wall: dict[tuple[str, str], float] = {}
    for label in ("pythonfmu", "native"):
        if label in systems:
            for engine, run in engine_runs(systems[label], stop, binary, folder).items():
                wall[engine, label] = median_of(repeat, run)
                print(f"  {engine:62s} {label:10s} {wall[engine, label]:9.3f} {stop / wall[engine, label]:12.1f}")
    if binary is None:
        print("  ecos: not measured (pip install ecospy tbb)")
    elif "native" in systems:
        ecos_floor(systems, stop, repeat, binary, folder, wall)


def ecos_floor(systems: dict[str, Path], stop: float, repeat: int, binary: Path, folder: Path,
               wall: dict[tuple[str, str], float]) -> None:
    """What the pythonfmu archive would take in ecos with its CSV if ecos added nothing to its FMUs' Python:
    ecos's own time (its run of the native archive, whose FMUs cost about nothing), plus the pythonfmu FMUs'
    start-up in ecos (an interpreter, numpy and scipy; a run of 10 ms, pythonfmu minus native), plus their
    Python work a step as quadcosim's Jacobi loop measures it (the run less one of 10 ms, pythonfmu minus native),
    which ecos, with two more calls a step, can only exceed."""
    short = 0.01

    def difference(run: Callable[[Path], float]) -> float:
        return median_of(repeat, lambda: run(systems["pythonfmu"])) - median_of(repeat, lambda: run(systems["native"]))

    start_up = difference(lambda a: ecos_run(binary, a, short, folder / "ecos", "--noCsv"))
    python_work = (wall["quadcosim, jacobi", "pythonfmu"] - wall["quadcosim, jacobi", "native"]
                   - difference(lambda a: quadcosim_run(a, short, "jacobi")))
    print(f"  floor of the pythonfmu archive in ecos with its CSV: ecos's run of the native archive + the pythonfmu "
          f"start-up in ecos ({start_up:.3f} s) + their Python work a step, in quadcosim "
          f"({python_work:.3f} s)")
    for mode in (ECOS_CSV, ECOS_CSV_ONE_CORE):
        engine = f"ecos command line, {mode}"
        if (engine, "native") in wall:
            floor = wall[engine, "native"] + start_up + python_work
            print(f"    {mode:58s} floor {floor:6.3f} s ({stop / floor:4.1f}x real time), measured "
                  f"{wall[engine, 'pythonfmu']:6.3f} s, {wall[engine, 'pythonfmu'] / floor:4.2f}x the floor")


if __name__ == "__main__":
    main()
