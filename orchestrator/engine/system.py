"""What both masters share: a system of FMUs instantiated from a `SystemStructure`.

`System` opens one FMU per component and checks every SSD connector and
connection against the FMUs' model descriptions; it orders the components by
the ModelStructure dependencies of their outputs, initialises them with the
initial outputs propagated along the connections, and resets and closes them.
Its subclasses run it: `quadcosim.orchestrator.engine.cosimulation.CoSimulation`
at a fixed communication step, and
`quadcosim.orchestrator.engine.continuous.ContinuousSystem` as one ODE of Model
Exchange FMUs.  A run that stops early keeps the points computed (`System._stopped`).
"""

from __future__ import annotations

import os
import resource
import warnings
from collections.abc import Mapping

import numpy as np

from . import names
from .component import Component, LogSink
from .errors import ConfigurationError, Diverged, SimulationError, UserError, suggest
from .loading import check_fmu, open_component
from .result import Result
from .structure import ComponentSpec, StructureError, SystemStructure


class Divergence(UserError):
    """A recorded signal left the bound; the run reports it as `Diverged` (`System._stopped`)."""

    @classmethod
    def of(cls, column: str, value: float, t: float, bound: float) -> Divergence:
        """The divergence of signal ``column``, recorded as ``value`` at ``t``."""
        return cls(f"divergence: {column} = {float(value)!r} at t = {t:.6g} s is not finite or exceeds the "
                   f"bound {bound:g}")


class Interrupted(UserError):
    """A run stopped by a signal (its number is ``signal``)."""

    def __init__(self, message: str, number: int) -> None:
        super().__init__(message)
        self.signal = number


def _open_component(name: str, spec: ComponentSpec, log: LogSink | None, interface: str) -> Component:
    """Instantiate one component's FMU for ``interface`` ("cs", "me"), refusing a file that is not a usable FMU
    with a clear error."""
    check_fmu(name, spec)
    try:
        return open_component(spec.source, name, log, interface=interface, shown=spec.shown)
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


class System:
    """A system of FMUs instantiated from a `SystemStructure`, ready to run once (by a subclass's ``run``)."""

    #: The FMI interface the FMUs are instantiated for (`Component`'s ``interface``): the subclass's.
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
        self.units, self.descriptions = self._declared()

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

    # -- the order ----------------------------------------------------------
    def _sources(self) -> dict[str, dict[str, int]]:
        """For each component, the column feeding each connected input."""
        sources: dict[str, dict[str, int]] = {name: {} for name in self.components}
        for c in self.structure.connections:
            sources[c.end[0]][c.end[1]] = self.column[".".join(c.start)]
        return sources

    def _phases(self, name: str, depends: dict[str, dict[str, set[str]]],
                sources: dict[str, dict[str, int]]) -> tuple[list[str], list[str], list[str], list[str]]:
        """Component ``name``'s parts of an evaluation in feed-through order (`_order`): its Real outputs that
        depend on no input, those that do, the connected inputs these depend on, and every other connected
        input."""
        outputs = self.components[name].names("output", "Real")
        free = [o for o in outputs if not depends[name][o]]
        fed = [o for o in outputs if depends[name][o]]
        feeding = sorted(set().union(*depends[name].values()) & set(sources[name]))
        return free, fed, feeding, sorted(set(sources[name]) - set(feeding))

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
        """All components, each after those whose outputs it needs first; and each output's inputs.

        The outputs that depend on no input are read first, of every component; then, in this order,
        each component's (initial or feed-through) outputs that depend on inputs.  So a component
        comes after another only where an output of the other that depends on inputs feeds an input
        that such an output of its own depends on: a cycle of those is an algebraic loop.
        """
        depends = {n: self._dependencies(c, initial) for n, c in self.components.items()}
        edges = set()
        for c in self.structure.connections:
            needed = any(c.end[1] in d for d in depends[c.end[0]].values())
            if needed and depends[c.start[0]].get(c.start[1]):
                edges.add((c.start[0], c.end[0]))
        what = "initial outputs" if initial else "feed-through outputs"
        return _topological(list(self.components), edges, what), depends

    # -- initialisation ---------------------------------------------------------
    def initialize(self, start_time: float, stop_time: float,
                   parameters: Mapping[str, Mapping[str, float | int | bool]]) -> np.ndarray:
        """Set up every FMU, propagate the initial outputs along the connections (`_order`), exit initialisation.

        Returns the values of every output column at ``start_time``.
        """
        for name, c in self.components.items():
            c.setup(start_time, stop_time, parameters.get(name, {}))
        values = np.zeros(len(self.columns))
        order, depends = self._order(initial=True)
        sources = self._sources()

        def set_inputs(name: str) -> None:
            if sources[name]:
                self.components[name].set(dict(zip(sources[name], values[list(sources[name].values())])))

        def read(name: str, fed: bool) -> None:
            outputs = [o for o in self.components[name].names("output", "Real") if bool(depends[name].get(o)) == fed]
            if outputs:
                if fed:
                    set_inputs(name)
                values[[self.column[f"{name}.{o}"] for o in outputs]] = self.components[name].get(outputs)
        for fed in (False, True):
            for name in order:
                read(name, fed)
        for name in order:
            set_inputs(name)
            self.components[name].exit_initialization()
        return values

    def _declared(self) -> tuple[dict[str, str], dict[str, str]]:
        """Each column's unit and description as its FMU declares them; a unit the FMU leaves out is the SSD
        connector's (as `_check_connectors` warns), and one neither declares is ""."""
        units, descriptions = {}, {}
        for column in self.columns:
            component, name = column.split(".", 1)
            variable = self.components[component].variables[name]
            connector = self.structure.components[component].connectors.get(name)
            declared = variable.unit or (variable.declaredType.unit if variable.declaredType is not None else None)
            units[column] = declared or (connector.unit if connector is not None else None) or ""
            descriptions[column] = variable.description or ""
        return units, descriptions

    def _result(self, time: np.ndarray, record: np.ndarray, step_size: float | None = None,
                error: str | None = None) -> Result:
        """The `Result` of a run's points, with the columns' units and descriptions."""
        return Result(self.columns, time, record, error, step_size, self.units, self.descriptions)

    def _stopped(self, error: UserError, time: np.ndarray, record: np.ndarray, points: int) -> SimulationError:
        """The error that ends a run stopped by ``error``, holding its first ``points`` points."""
        partial = self._result(time[:points], record[:points], error=str(error))
        stopped = Diverged if isinstance(error, Divergence) else SimulationError
        return stopped(str(error), partial, getattr(error, "signal", None))

    def reset(self) -> None:
        """Reset every FMU, so that the same instances can be initialised and run again."""
        for c in self.components.values():
            c.reset()

    def close(self) -> None:
        for c in self.components.values():
            c.close()
        self.components = {}


def check_memory(points: int, signals: int) -> None:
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


def group_parameters(system: System, values: Mapping[str, object]) -> dict[str, dict[str, object]]:
    """``{"component.parameter": value}`` by component, against the components' model descriptions
    (`names.resolve`)."""
    return names.resolve(values, names.kinds_of({name: c.description.modelVariables
                                                for name, c in system.components.items()}))


class UnitWarning(UserWarning):
    """A connector whose FMU declares no unit: the SSD's is assumed."""
