"""The fixed-step master algorithm, for a system read from an SSD.

At each communication point t_k = t0 + k·h it

1. reads the state-like outputs, those that depend on no input;
2. evaluates the feed-through outputs in topological order of the
   ModelStructure dependencies: a component's inputs that feed its outputs
   are set, then those outputs are read;
3. sets every other input;
4. steps every FMU over [t_k, t_k + h].

The co-simulated loop is then the monolithic loop discretised with a
zero-order hold, with no output a step late.  A cycle of feed-through (an
algebraic loop) is refused before the run, naming the components in it.

Python plans the loop; the loop itself (`quadcosim.orchestrator.stepping`) runs compiled,
calling each FMU's fmi2GetReal, fmi2SetReal and fmi2DoStep directly, or, where
quadcosim was installed without a C compiler, in plain Python with the same
calls and results.
"""

from __future__ import annotations

import math
import os
import resource
import signal
import sys
import threading
import warnings
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from fmpy.fmi2 import fmi2Error

from ..fmus import PLANTS
from . import catalogue, names
from .component import Component, LogSink
from .errors import ConfigurationError, Diverged, SimulationError, UserError, suggest
from .loading import check_fmu, load
from .options import ALGORITHMS, DEFAULT_ALGORITHM, ProgressLines, on_a_terminal
from .result import Result
from .stepping import DIVERGED, FMI_FAILED, CompiledLoop, Member, PythonLoop, make_loop
from .structure import ComponentSpec, ParameterSet, StructureError, SystemStructure

#: The FMI interfaces a system runs through: co-simulation, or Model Exchange under the continuous-time master.
INTERFACES = ("cs", "me")
#: Default bound on every recorded signal; beyond it the run is stopped.
DIVERGENCE_BOUND = 1e6
#: The most steps a run may take (its record would need petabytes long before).
MAX_STEPS = 1e15
#: Communication points per call of the loop, between progress updates.
_CHUNK = 1000


class _Divergence(UserError):
    """A recorded signal left the bound; the run reports it as `Diverged`."""


class Interrupted(UserError):
    """A run stopped by a signal (its number is ``signal``)."""

    def __init__(self, message: str, number: int) -> None:
        super().__init__(message)
        self.signal = number


class _Interrupts:
    """While a run lasts, SIGINT and SIGTERM are noted, and the run stops between two chunks.

    So no signal lands inside an FMU's code (a pythonfmu FMU would report it as
    its own fmi2Fatal), and the points computed are kept.  A second signal
    interrupts at once.  Outside the main thread, signals are left alone.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __enter__(self) -> _Interrupts:
        self.received: int | None = None
        self._previous = {}
        if threading.current_thread() is threading.main_thread():
            self._previous = {number: signal.signal(number, self._note) for number in self.SIGNALS}
        return self

    def _note(self, number: int, frame: object) -> None:
        if self.received is not None:
            raise KeyboardInterrupt
        self.received = number

    def __exit__(self, *exc: object) -> None:
        for number, handler in self._previous.items():
            signal.signal(number, handler)


def _open_component(name: str, spec: ComponentSpec, log: LogSink | None, interface: str) -> Component:
    """Instantiate one component's FMU for ``interface`` ("cs", "me"), refusing a file that is not a usable FMU
    with a clear error."""
    check_fmu(name, spec)
    try:
        return Component(spec.source, name, log, interface=interface)
    except UserError:
        raise
    except Exception as error:  # fmpy's: no modelDescription.xml, no binary for this platform, ...
        raise StructureError(f"component {name}: FMU {spec.shown} cannot be loaded: {error}") from None


def _on_cycles(nodes: list[str], edges: set[tuple[str, str]]) -> list[str]:
    """Those of ``nodes`` (none without a predecessor among them) that are not merely downstream of a cycle:
    what remains once every node without a successor among them is taken away, again and again."""
    remaining = list(nodes)
    while True:
        sinks = [n for n in remaining if not any(a == n and b in remaining for a, b in edges)]
        if not sinks:
            return remaining
        remaining = [n for n in remaining if n not in sinks]


def _topological(nodes: list[str], edges: set[tuple[str, str]], what: str) -> list[str]:
    """Order ``nodes`` so that every edge (a, b) has a before b; refuse a cycle."""
    remaining, order = list(nodes), []
    while remaining:
        ready = [n for n in remaining if not any(b == n and a in remaining for a, b in edges)]
        if not ready:
            looped = _on_cycles(remaining, edges)
            raise StructureError(f"algebraic loop: the {what} of component{'s' if len(looped) > 1 else ''} "
                                 f"{', '.join(sorted(looped))} depend on "
                                 f"{'each other' if len(looped) > 1 else 'its own inputs'}")
        order.extend(ready)
        remaining = [n for n in remaining if n not in ready]
    return order


class CoSimulation:
    """A system of FMUs instantiated from a `SystemStructure`, ready to run once."""

    #: The FMI interface the FMUs are instantiated for (`Component`'s ``interface``).
    INTERFACE = "cs"

    def __init__(self, structure: SystemStructure, log: LogSink | None = None) -> None:
        self.structure = structure
        self.components: dict[str, Component] = {}
        try:
            for name, spec in structure.components.items():
                self.components[name] = _open_component(name, spec, log, self.INTERFACE)
            self._check_connectors()
        except BaseException:
            self.close()
            raise
        # the master exchanges and records Real signals (`_check_connectors` refuses a connection of any other)
        self.columns = [f"{c}.{o}" for c, comp in self.components.items() for o in comp.names("output", "Real")]
        self.column = {name: i for i, name in enumerate(self.columns)}

    def _check_connectors(self) -> None:
        """Each SSD connector against its FMU's variable, and each connection's units as the FMUs declare them.

        Every mismatch is reported, in one error.  A unit declared on one side
        only is a `UnitWarning`, not an error: FMUs need not declare units.
        """
        problems, undeclared = [], []
        for name, spec in self.structure.components.items():
            variables = self.components[name].variables
            for connector in spec.connectors.values():
                v = variables.get(connector.name)
                if v is None:
                    problems.append(f"component {name}: connector {connector.name!r} is not a variable of its FMU "
                                    f"{spec.shown}{suggest(connector.name, variables)}")
                elif (v.causality != connector.kind or (connector.unit and v.unit and v.unit != connector.unit)
                      or (connector.type and connector.type != v.type)):
                    problems.append(f"component {name}: connector {connector.name} ({connector.kind}, "
                                    f"{connector.type}, {connector.unit}) does not match the FMU's variable "
                                    f"({v.causality}, {v.type}, {v.unit})")
                elif connector.unit and not v.unit:
                    undeclared.append(f"{name}.{connector.name}")
        for c in self.structure.connections:
            variables = [self.components[element].variables.get(variable) for element, variable in (c.start, c.end)]
            units = [v.unit if v is not None else None for v in variables]
            if all(units) and units[0] != units[1]:
                problems.append(f"unit mismatch on connection {c}: the FMUs declare {units[0]} -> {units[1]}")
            kinds = {v.type for v in variables if v is not None}
            if kinds - {"Real"}:
                problems.append(f"connection {c} is of {' and '.join(sorted(kinds))} variables: the master "
                                "exchanges Real signals only")
        if problems:
            raise StructureError("; ".join(problems))
        if undeclared:
            warnings.warn(f"the FMUs declare no unit for {', '.join(undeclared)}: the SSD's units are assumed",
                          UnitWarning, stacklevel=3)
        unrecorded = [f"{name}.{v.name}" for name, c in self.components.items() for v in c.description.modelVariables
                      if v.causality == "output" and v.type != "Real"]
        if unrecorded:
            warnings.warn(f"the outputs {', '.join(unrecorded)} are not Real: the master neither records nor "
                          "exchanges them", UserWarning, stacklevel=3)

    # -- the plan -----------------------------------------------------------
    def _sources(self) -> dict[str, dict[str, int]]:
        """For each component, the column feeding each connected input."""
        sources: dict[str, dict[str, int]] = {name: {} for name in self.components}
        for c in self.structure.connections:
            sources[c.end[0]][c.end[1]] = self.column[".".join(c.start)]
        return sources

    @staticmethod
    def _dependencies(component: Component, initial: bool) -> dict[str, set[str]]:
        md = component.description
        unknowns = md.initialUnknowns if initial else md.outputs
        inputs = set(component.names("input"))
        # An absent dependency list means "depends on all inputs" (FMI 2.0, 2.2.8).  Of the initial unknowns,
        # the outputs: a Model Exchange FMU's states and derivatives are its own business.
        return {u.variable.name: ({d.name for d in u.dependencies} & inputs if u.dependencies is not None
                                  else set(inputs)) for u in unknowns if u.variable.causality == "output"}

    def _order(self, initial: bool) -> tuple[list[str], dict[str, dict[str, set[str]]]]:
        """All components, each after those its (initial or feed-through) outputs depend on."""
        depends = {n: self._dependencies(c, initial) for n, c in self.components.items()}
        edges = set()
        for c in self.structure.connections:
            if any(c.end[1] in d for d in depends[c.end[0]].values()):
                edges.add((c.start[0], c.end[0]))
        what = "initial outputs" if initial else "feed-through outputs"
        return _topological(list(self.components), edges, what), depends

    def _plan(self, loop: str | None, algorithm: str) -> tuple[list[str], CompiledLoop | PythonLoop]:
        """The loop (see `make_loop`) over the members, and their names.

        ``"ordered"``: at each point, the outputs that depend on no input are
        read, then the members in feed-through order set the inputs their
        other outputs depend on and read those, so that every output is of
        the point's inputs; then the remaining inputs are set and every
        member steps.  ``"jacobi"``: as ecos and libcosim step, every output
        is read after the step, every input set from them, and every member
        steps; an output that feeds through an input is then of the inputs
        before the step.
        """
        check_algorithm(algorithm)
        jacobi = algorithm == "jacobi"
        order, depends = (list(self.components), None) if jacobi else self._order(initial=False)
        sources = self._sources()
        members = []
        for name in order:
            c = self.components[name]
            outputs = c.names("output", "Real")
            if jacobi:
                state, feed, feed_inputs = outputs, [], []
            else:
                state = [o for o in outputs if not depends[name][o]]
                feed = [o for o in outputs if depends[name][o]]
                feed_inputs = sorted(set().union(*depends[name].values()) & set(sources[name]))
            # inputs that feed an output were set in step 2 already
            inputs = sorted(set(sources[name]) - set(feed_inputs))
            # where each output goes, and where each input comes from
            column = {**{o: self.column[f"{name}.{o}"] for o in outputs}, **sources[name]}
            phase = [([c.variable(v).valueReference for v in names], [column[v] for v in names])
                     for names in (state, feed_inputs, feed, inputs)]
            members.append(Member(c.instance, c.addresses(c.loop_calls), *phase, c.fmi_version))
        return order, make_loop(members, len(self.columns), loop)

    # -- initialisation ---------------------------------------------------------
    def initialize(self, start_time: float, stop_time: float,
                   parameters: Mapping[str, Mapping[str, float | int | bool]]) -> np.ndarray:
        """Set up every FMU, propagate the initial outputs along the connections, exit initialisation.

        Returns the values of every output column at ``start_time``.
        """
        for name, c in self.components.items():
            c.setup(start_time, stop_time, parameters.get(name, {}))
        values = np.zeros(len(self.columns))
        order, _ = self._order(initial=True)
        sources = self._sources()
        for name in order:
            c = self.components[name]
            if sources[name]:
                c.set(dict(zip(sources[name], values[list(sources[name].values())])))
            outputs = c.names("output", "Real")
            values[[self.column[f"{name}.{o}"] for o in outputs]] = c.get(outputs)
        for name in order:
            c = self.components[name]
            if sources[name]:
                c.set(dict(zip(sources[name], values[list(sources[name].values())])))
            c.exit_initialization()
        return values

    # -- the run ------------------------------------------------------------------
    def run(self, start_time: float, step_size: float, n_steps: int,
            bound: float = DIVERGENCE_BOUND, progress: bool | None = None,
            timed: bool = False, loop: str | None = None, label: str | None = None,
            algorithm: str = DEFAULT_ALGORITHM) -> Result:
        """Step the initialised system ``n_steps`` times and record every output at every point.

        ``loop`` is one of `quadcosim.orchestrator.stepping.LOOPS`, by default the
        compiled one where it was built; ``algorithm`` one of `ALGORITHMS` (see
        `_plan`).  With ``timed``, `call_seconds` then holds the wall time spent
        in each component's FMI calls, by (component, call).
        """
        _check_memory(n_steps + 1, len(self.columns))
        order, plan = self._plan(loop, algorithm)
        record = np.empty((n_steps + 1, len(self.columns)))  # rows are exposed only once written
        time = start_time + step_size * np.arange(n_steps + 1)
        values = np.zeros(len(self.columns))
        bar = _progress_bar(n_steps, step_size, progress, label)
        k, points = 0, 0
        try:
            with _Interrupts() as interrupts:
                while k <= n_steps:
                    end = min(k + _CHUNK - 1, n_steps)
                    first = {name: len(c.messages) for name, c in self.components.items()}
                    outcome, stop = plan.run(values, record, k, end, n_steps, start_time, step_size, bound, timed)
                    points = stop.points
                    if outcome == FMI_FAILED:
                        name = order[stop.member]
                        raise self.components[name].failure(self.components[name].loop_calls[stop.call], stop.status,
                                                            float(time[stop.point]), first[name])
                    if outcome == DIVERGED:
                        i = stop.column
                        raise _Divergence(f"divergence: {self.columns[i]} = {float(values[i])!r} at "
                                          f"t = {time[stop.point]:.6g} s is not finite or exceeds the "
                                          f"bound {bound:g}")
                    if bar is not None:
                        bar.update(end - k + 1)
                    k = end + 1
                    if interrupts.received is not None and k <= n_steps:
                        raise Interrupted(f"interrupted by {signal.Signals(interrupts.received).name} at "
                                          f"t = {time[k - 1]:.6g} s", interrupts.received)
        except UserError as error:
            partial = Result(self.columns, time[:points], record[:points], error=str(error))
            stopped = Diverged if isinstance(error, _Divergence) else SimulationError
            raise stopped(str(error), partial, getattr(error, "signal", None)) from None
        finally:
            if bar is not None:
                bar.close()
            self.call_seconds = {(name, call): float(plan.seconds[j, i]) for j, name in enumerate(order)
                                 for i, call in enumerate(self.components[name].loop_calls)}
        return Result(self.columns, time, record)

    def reset(self) -> None:
        """Reset every FMU, so that the same instances can be initialised and run again."""
        for c in self.components.values():
            c.reset()

    def close(self) -> None:
        for c in self.components.values():
            c.close()
        self.components = {}


def _check_memory(points: int, signals: int) -> None:
    """Refuse a run whose record would not fit in the memory this process may use, before allocating it.

    The record is counted twice: the file written and the figure drawn from it take about as much again
    (a 2000 s native run: 1.1 GB of record, 2.15 GB at its peak).  The memory is the machine's, or less where a
    limit on the address space (``ulimit -v``) says so.
    """
    needed = 2 * points * (signals + 1) * 8
    memory = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    limit, _ = resource.getrlimit(resource.RLIMIT_AS)
    if limit != resource.RLIM_INFINITY:
        memory = min(memory, limit)
    if needed > memory:
        raise ConfigurationError(f"the run would record {points} points of {signals} signals, and with its file "
                                 f"and figure need {needed / 2**30:.3g} GiB, more than the {memory / 2**30:.3g} GiB "
                                 "this process may use: use a larger step or a shorter run")


class _Progress:
    """A progress bar in simulated seconds, with the speed in × real time and the time left (tqdm)."""

    def __init__(self, n_steps: int, step_size: float, label: str | None) -> None:
        from tqdm import tqdm

        self.step_size = step_size
        self.bar = tqdm(total=round(n_steps * step_size, 9), unit="s", desc=label, leave=False, file=sys.stderr,
                        bar_format="{desc}{percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} s simulated "
                                   "[{elapsed}<{remaining}{postfix}]")

    def update(self, steps: int) -> None:
        self.bar.update(steps * self.step_size)
        elapsed = self.bar.format_dict["elapsed"]
        if elapsed > 0:
            self.bar.set_postfix_str(f"{self.bar.n / elapsed:.0f}× real time", refresh=False)

    def close(self) -> None:
        self.bar.close()


def _progress_bar(n_steps: int, step_size: float, progress: bool | None,
                  label: str | None) -> _Progress | ProgressLines | None:
    if progress is None and n_steps >= 2_000:
        if on_a_terminal():
            return _Progress(n_steps, step_size, label)
        return ProgressLines(n_steps, (label or "").strip() or "run", "s simulated", step_size)
    return _Progress(n_steps, step_size, label) if progress else None


def check_algorithm(algorithm: str) -> None:
    """Refuse an algorithm that is not one of `ALGORITHMS`."""
    if algorithm not in ALGORITHMS:
        raise ConfigurationError(f"unknown algorithm {algorithm!r}; the algorithms are {', '.join(ALGORITHMS)}")


def check_step_size(step_size: float) -> None:
    """Refuse a communication step that is not finite and > 0."""
    if not (math.isfinite(step_size) and step_size > 0):
        raise ConfigurationError(f"step size {step_size!r} is refused: it must be > 0")


def group_parameters(cosim: CoSimulation, values: Mapping[str, object]) -> dict[str, dict[str, object]]:
    """``{"component.parameter": value}`` by component, against the components' model descriptions
    (`names.resolve`)."""
    return names.resolve(values, names.kinds_of({name: c.description.modelVariables
                                                for name, c in cosim.components.items()}))


class UnitWarning(UserWarning):
    """A connector whose FMU declares no unit: the SSD's is assumed."""


class TimeGridWarning(UserWarning):
    """A stop time that is not on the grid t0 + k·h: the run ends at the last point before it."""


def steps_between(start_time: float, stop_time: float, step_size: float) -> int:
    """The number n of steps h from t0 to the stop time: the run's points are t0 + k·h, k = 0 … n.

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
                      f"the run ends at t = {start_time + n * step_size!r}", TimeGridWarning, stacklevel=2)
    return n


def simulate(system: Path | str, parameter_set: Path | str | None = None, stop_time: float | None = None,
             step_size: float | None = None, overrides: Mapping[str, object] | None = None,
             start_time: float | None = None, bound: float = DIVERGENCE_BOUND,
             progress: bool | None = None, log: LogSink | None = None,
             fmu_dir: Path | str | None = None, loop: str | None = None,
             allow_external_fmus: bool = False, label: str | None = None,
             algorithm: str = DEFAULT_ALGORITHM, native: bool = False, plant: str = "linear",
             interface: str = "cs", integration: Mapping[str, object] | None = None) -> Result:
    """Co-simulate an SSP system, or one of the shipped experiments; or integrate it as one ODE of Model Exchange
    FMUs.

    Parameters
    ----------
    system : path or str
        An ``.ssp`` archive or an SSD file; or the name of a shipped experiment
        (``"fig7-force-k09"``, see ``quadcosim list``), run in the archive that ``quadcosim run``
        builds once in the user's cache (``quadcosim.orchestrator.builds.ensure_built(plant=...,
        native=...)`` returns its path).
    parameter_set : path or str, optional
        An SSV, or the name of a parameter set the SSD binds or of an SSV in the archive
        (e.g. ``"fig6-force-k0"``): the experiment run instead of what the SSD binds. By default,
        what the SSD binds, every binding in document order (an archive's default experiment).
    stop_time, step_size, start_time : float, optional
        Override the SSV's and the SSD's values.
    overrides : mapping, optional
        ``{"component.parameter": value}``, applied after the parameter set.
    bound : float
        Every recorded signal must stay finite and within ±bound, or the run stops.
    progress : bool, optional
        Show a progress bar, in simulated seconds with the speed and the time left. By default, on
        a terminal (stdout and stderr) for runs of 2000 steps or more; off a terminal, a line on
        stderr every 10 s of such a run; False for neither.
    log : callable, optional
        Receives every FMU log message as (component, status, message); by default they are
        printed to stderr, prefixed with the component.
    fmu_dir : path, optional
        For an SSD outside an archive, the folder holding the FMUs (by default the SSD's component
        sources are read relative to it).
    loop : {"compiled", "python"}, optional
        The master's inner loop, by default the compiled one where quadcosim was installed with a
        C compiler; both give the same results.
    allow_external_fmus : bool
        Load an archive's components whose FMUs lie outside it.
    label : str, optional
        What the progress bar is labelled with.
    algorithm : {"ordered", "jacobi"}
        ``"ordered"``: every output of a point is of that point's inputs. ``"jacobi"``: as ecos and
        libcosim step, inputs from the outputs read after the previous step.
    native : bool
        With an experiment's name, the archive of the native FMUs.
    plant : {"linear", "nonlinear"}
        With an experiment's name, the vehicle.
    interface : {"cs", "me"}
        ``"cs"``: co-simulation at step ``step_size``. ``"me"``: the continuous-time master
        (`quadcosim.orchestrator.continuous`), which integrates the FMUs' Model Exchange interface
        with scipy's ``solve_ivp`` and records at every ``step_size``; an experiment's name then runs
        the native FMUs.
    integration : mapping, optional
        With ``interface="me"``: ``method``, ``rtol``, ``atol`` of
        `ContinuousSystem.run <quadcosim.orchestrator.continuous.ContinuousSystem.run>`.

    Returns
    -------
    Result
        Every output of every FMU at every communication point.

    Raises
    ------
    SimulationError
        When the run stops early; its ``result`` holds the points computed.
    """
    check_algorithm(algorithm)
    if not (math.isfinite(bound) and bound > 0):
        raise ConfigurationError(f"bound {bound!r} is refused: it must be finite and > 0")
    if interface not in INTERFACES:
        raise ConfigurationError(f"unknown interface {interface!r}; the interfaces are {', '.join(INTERFACES)}")
    if interface == "me":
        from .continuous import ContinuousSystem, check_integration  # scipy's integrators: loaded when asked for

        if loop is not None or algorithm != DEFAULT_ALGORITHM:
            raise ConfigurationError("loop and algorithm choose how a co-simulation steps: the continuous-time "
                                     "master (interface 'me') has neither")
        check_integration(**(integration or {}))
    elif integration:
        raise ConfigurationError("integration settings are for the continuous-time master (interface 'me')")
    system, parameter_set = _system_of(system, parameter_set, native, plant, progress, interface)
    with load(system, parameter_set, fmu_dir, allow_external_fmus) as loaded:
        start, h, n_steps = run_grid(loaded.structure, loaded.parameter_set, start_time, stop_time, step_size)
        system_class = ContinuousSystem if interface == "me" else CoSimulation
        cosim = system_class(loaded.structure, log if log is not None else _print_log)
        try:
            values = dict(loaded.parameter_set.values) if loaded.parameter_set else {}
            values.update(overrides or {})
            cosim.initialize(start, start + n_steps * h, group_parameters(cosim, values))
            if interface == "me":
                return cosim.run(start, h, n_steps, bound, progress, label=label, **(integration or {}))
            return cosim.run(start, h, n_steps, bound, progress, loop=loop, label=label, algorithm=algorithm)
        finally:
            cosim.close()


def _system_of(system: Path | str, parameter_set: Path | str | None, native: bool, plant: str,
               progress: bool | None, interface: str = "cs") -> tuple[Path | str, Path | str | None]:
    """The archive and parameter set that `simulate` runs: an experiment's name runs in the cached build (the
    native one for Model Exchange)."""
    if isinstance(system, str) and system in catalogue.names() and not Path(system).exists():
        if parameter_set is not None:
            raise ConfigurationError(f"simulate({system!r}) runs that experiment: give a parameter_set with an "
                                     "archive or an SSD instead")
        if plant not in PLANTS:
            raise ConfigurationError(f"unknown vehicle {plant!r}; the vehicles are {', '.join(PLANTS)}")
        from .builds import ensure_built  # the FMUs' build (pythonfmu): loaded only when a name asks for it

        return ensure_built(plant=plant, native=native or interface == "me", progress=progress), system
    if native or plant != "linear":
        raise ConfigurationError("native and plant choose the built archive of an experiment's name: with an "
                                 f"archive or an SSD ({str(system)!r}) they have no meaning")
    return system, parameter_set


def run_grid(structure: SystemStructure, pset: ParameterSet | None, start_time: float | None,
             stop_time: float | None, step_size: float | None) -> tuple[float, float, int]:
    """A run's start time, step and number of steps: those given, else the parameter set's and the SSD's."""
    start = structure.start_time if start_time is None else start_time
    stop = stop_time if stop_time is not None else (pset.stop_time if pset and pset.stop_time is not None
                                                    else structure.stop_time)
    if stop is None:
        raise ConfigurationError("no stop time: give one, or use an SSD with a DefaultExperiment")
    h = structure.step_size if step_size is None else step_size
    return start, h, steps_between(start, stop, h)


def _print_log(component: str, status: int, message: str) -> None:
    if status < fmi2Error:  # an error's message is in the exception it becomes
        print(f"{component}: {message}", file=sys.stderr)
