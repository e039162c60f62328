"""The continuous-time master: a system of Model Exchange FMUs (FMI 2.0, 3.0) integrated as one ODE, with its events.

The continuous states of every FMU form one vector X.  Its derivative at
(t, X) is evaluated as the co-simulation evaluates a communication point
(`quadcosim.orchestrator.engine.cosimulation.CoSimulation._plan`): every FMU gets t and its states; the outputs that
depend on no input are read; in the feed-through order, each FMU's inputs
that feed its other outputs are set and those outputs read; every other input
is set; then every FMU's derivatives are read.  X is integrated from event to event:

* a time event is the earliest next event time an FMU announced;
* a state event is a sign change of an FMU's event indicator, which the
  integrator locates;

at each, every FMU updates its discrete states (``fmi2NewDiscreteStates``).
The outputs are recorded on the co-simulation's grid t_k = t0 + k·h; at a
point that is an event, after it, as a co-simulation step ending there sees
it.  The co-simulation at step h is this loop's zero-order-hold discretisation:
its deviation from this run shrinks like h.

Two integrations run it: SUNDIALS CVODE in the compiled loop
(`quadcosim.orchestrator.engine.cvode`, ``_continuous.c``), the default, and
scipy's `solve_ivp` in Python here, the one an installation without a C
compiler runs.
"""

from __future__ import annotations

import math
import signal
from collections.abc import Callable

import numpy as np

from . import cvode
from .component import MAX_EVENT_ITERATIONS
from .errors import ConfigurationError, UserError
from .grid import communication_points
from .interrupts import Interrupts
from .options import CVODE_METHODS, DEFAULT_OPTIONS, RunOptions
from .progress import run_progress
from .result import Result
from .system import Divergence, Interrupted, System, check_memory

#: The methods that use the Jacobian of the loop: from the FMUs' directional derivatives where they all give
#: them, else solve_ivp's finite differences.
IMPLICIT = ("LSODA", "BDF", "Radau")
#: How long after an indicator's root (s) its state event is handled: the root is found to rounding error,
#: where the indicator may still be on its old side, and the event is not to be found again.
EVENT_HYSTERESIS = 1e-10
#: The most events between two recorded points (an FMU whose events pile up, or a chattering switch, is stopped).
MAX_EVENTS_PER_POINT = 1000
#: The most derivative evaluations between two recorded points: an integration that makes more is stuck (at a step
#: too small for its tolerances, say) and is stopped, whatever the method.
MAX_EVALUATIONS_PER_POINT = 100_000
#: The method run where CVODE was named by default but cannot run (`cvode.UNAVAILABLE`).
FALLBACK_METHOD = "Radau"
#: Recorded points per call of the compiled loop, and its most steps per call: between calls, signals are seen and
#: the progress shown.
_CHUNK, STEPS_PER_CALL = 1000, 20_000


def _events_pile_up(t: float, next_point: float) -> UserError:
    return UserError(f"more than {MAX_EVENTS_PER_POINT} events at t = {t:.6g} s without reaching the next recorded "
                     f"point, t = {next_point:.6g} s: the events pile up (a switch chatters, or an FMU's time events "
                     "come too close)")


def _stuck(t: float, next_point: float) -> UserError:
    return UserError(f"the integration is stuck at t = {t:.6g} s: more than {MAX_EVALUATIONS_PER_POINT} evaluations "
                     f"of the derivative without reaching the next recorded point, t = {next_point:.6g} s")


class ContinuousSystem(System):
    """A system of Model Exchange FMUs instantiated from a `SystemStructure`, ready to run once."""

    INTERFACE = "me"

    def _prepare(self) -> None:
        """The evaluation plan: each FMU's slice of X, what is read first, and what is set and read in order."""
        order, depends = self._order(initial=False)
        sources = self._sources()
        self._members, offset = [], 0
        for c in self.components.values():
            self._members.append((c, slice(offset, offset + c.n_states)))
            offset += c.n_states
        self._n_states = offset
        self._free, self._fed, self._rest = [], [], []
        for name in order:
            c = self.components[name]
            free, fed, feeding, rest = self._phases(name, depends, sources)
            self._free.append((c.real_reader(free), self._columns(name, free)))
            self._fed.append((c.real_writer(feeding), np.array([sources[name][i] for i in feeding], dtype=int),
                              c.real_reader(fed), self._columns(name, fed)))
            self._rest.append((c.real_writer(rest), np.array([sources[name][i] for i in rest], dtype=int)))
        self._indicators = [(c, j) for c, _ in self._members for j in range(c.n_event_indicators)]
        self._cached: tuple[float, bytes, np.ndarray] | None = None
        # the Jacobian from the FMUs' directional derivatives: for each FMU that has states or connected inputs,
        # its states and the derivatives' names, its outputs' and inputs' columns
        self._linearised = []
        for (c, states), name in zip(self._members, self.components):
            inputs = sorted(sources[name])
            if not (c.n_states or inputs):
                continue  # its outputs depend on time alone
            if not c.provides_directional_derivatives:
                self._linearised = None  # solve_ivp's finite differences, then
                break
            outputs = c.names("output", "Real")
            self._linearised.append((c, states, [d.variable.derivative.name for d in c.description.derivatives],
                                     [d.variable.name for d in c.description.derivatives], outputs, inputs,
                                     self._columns(name, outputs), np.array([sources[name][i] for i in inputs],
                                                                            dtype=int)))

    def _columns(self, name: str, outputs: list[str]) -> np.ndarray:
        return np.array([self.column[f"{name}.{o}"] for o in outputs], dtype=int)

    def _evaluate(self, t: float, X: np.ndarray | None, values: np.ndarray) -> None:
        """Give every FMU time t and its states of X, and propagate the outputs into ``values`` and the inputs.
        In event mode, where FMI sets no states, X is None: each FMU keeps its own."""
        for c, states in self._members:
            c.set_time(t)
            if c.n_states and X is not None:
                c.set_states(X[states])
        for read, columns in self._free:
            values[columns] = read()
        for write, sources, read, columns in self._fed:
            write(values[sources])
            values[columns] = read()
        for write, sources in self._rest:
            write(values[sources])

    def _derivative(self, t: float, X: np.ndarray, values: np.ndarray) -> np.ndarray:
        self._evaluate(t, X, values)
        return np.concatenate([c.derivatives() for c, states in self._members if c.n_states] or [np.zeros(0)])

    def _jacobian(self, t: float, X: np.ndarray, values: np.ndarray) -> np.ndarray:
        """dẊ/dX of the whole loop at (t, X), from each FMU's partial derivatives (its directional derivatives).

        With y every output, x every state and u = S y the connected inputs, each FMU gives ∂y/∂x, ∂y/∂u, ∂ẋ/∂x
        and ∂ẋ/∂u of its own; then dy/dX = (I − ∂y/∂u S)⁻¹ ∂y/∂x, and dẊ/dX = ∂ẋ/∂x + ∂ẋ/∂u S dy/dX.
        """
        self._evaluate(t, X, values)
        n_y, n_x = len(self.columns), self._n_states
        dy_dx, dx_dx = np.zeros((n_y, n_x)), np.zeros((n_x, n_x))
        loop, dx_dy = np.eye(n_y), np.zeros((n_x, n_y))  # I − ∂y/∂u S, and ∂ẋ/∂u S
        for c, states, state_names, derivative_names, outputs, inputs, columns, sources in self._linearised:
            J = c.jacobian(outputs + derivative_names, state_names + inputs)
            n_out, n_in = len(outputs), len(state_names)
            dy_dx[columns, states] = J[:n_out, :n_in]
            dx_dx[states, states] = J[n_out:, :n_in]
            for j, source in enumerate(sources):  # an output may feed two inputs: each adds
                loop[columns, source] -= J[:n_out, n_in + j]
                dx_dy[states, source] += J[n_out:, n_in + j]
        return dx_dx + dx_dy @ np.linalg.solve(loop, dy_dx)

    def _indicator(self, t: float, X: np.ndarray, values: np.ndarray, k: int) -> float:
        """Event indicator k of the system at (t, X); the indicators of one point are evaluated once.

        FMI's events are changes between the domains z > 0 and z <= 0: a z of 0 is given to solve_ivp, which
        finds sign changes, as the least negative number, so that an indicator resting at 0 makes no event and
        one leaving 0 upwards makes one."""
        key = X.tobytes()
        if self._cached is None or self._cached[0] != t or self._cached[1] != key:
            self._evaluate(t, X, values)
            self._cached = (t, key, np.concatenate([c.event_indicators() for c, _ in self._members
                                                    if c.n_event_indicators]))
        z = float(self._cached[2][k])
        return z if z != 0.0 else -5e-324

    def _states(self) -> np.ndarray:
        return np.concatenate([c.states() for c, _ in self._members if c.n_states] or [np.zeros(0)])

    def _event(self, t: float, X: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, float]:
        """Every FMU's event update at (t, X): the states after it and the next time event."""
        self._evaluate(t, X, values)
        next_time = min(c.event_update() for c, _ in self._members)
        self._cached = None
        return self._states(), next_time

    @staticmethod
    def _integrate(derivative: Callable, span: tuple[float, float], X: np.ndarray, method: str, t_eval: list[float],
                   events: list | None, rtol: float, atol: float, exact: dict) -> object:
        """solve_ivp over ``span``; a failure of the method's own arithmetic (an overflow, a singular or non-finite
        matrix) is a `UserError` naming where, and numpy's warnings of it are left unsaid: the values it leads to
        are refused, in one line, where they are recorded or set."""
        from scipy.integrate import solve_ivp  # 0.6 s of imports, which the CVODE loop does without

        try:
            with np.errstate(all="ignore"):
                return solve_ivp(derivative, span, X, method=method, t_eval=t_eval, events=events, rtol=rtol,
                                 atol=atol, **exact)
        except UserError:
            raise
        except (ArithmeticError, ValueError, np.linalg.LinAlgError) as failure:
            raise UserError(f"the integration from t = {span[0]!r} s failed ({method}): {failure}") from None

    def run(self, start_time: float, step_size: float, n_steps: int, options: RunOptions = DEFAULT_OPTIONS) -> Result:
        """Integrate the initialised system from ``start_time`` over ``n_steps`` output intervals ``step_size``,
        recording every output at each t_k = t0 + k·h.

        Of ``options``, ``method`` is one of `INTEGRATION_METHODS
        <quadcosim.orchestrator.engine.options.INTEGRATION_METHODS>`: CVODE or CVODE-Adams (the compiled
        loop, `quadcosim.orchestrator.engine.cvode`) or one of solve_ivp's; ``rtol`` and ``atol`` are its
        tolerances, and ``bound``, ``progress`` and ``label`` what they say.  `statistics` then holds
        the numbers of derivative and Jacobian evaluations, events and steps or integrations.
        """
        integration = dict(options.integration)
        if integration["method"] in CVODE_METHODS and cvode.UNAVAILABLE is not None:
            if options.method is not None:
                raise ConfigurationError(f"the integration method {options.method} cannot run here: "
                                         f"{cvode.UNAVAILABLE}")
            integration["method"] = FALLBACK_METHOD
        check_memory(n_steps + 1, len(self.columns))
        self._prepare()
        time = communication_points(start_time, step_size, n_steps)
        record = np.empty((n_steps + 1, len(self.columns)))
        self._recorded = 0  # rows of record written
        bar = run_progress(n_steps, step_size, options.progress, options.label)
        integrate = (self._integrate_with_cvode if integration["method"] in CVODE_METHODS
                     else self._integrate_with_solve_ivp)
        try:
            with Interrupts() as interrupts:
                integrate(time, record, integration, options.bound, interrupts, bar)
        except UserError as error:
            raise self._stopped(error, time, record, self._recorded) from None
        finally:
            if bar is not None:
                bar.close()
        return self._result(time, record, step_size)

    @staticmethod
    def _interrupted(interrupts: Interrupts, t: float) -> None:
        if interrupts.received is not None:
            raise Interrupted(f"interrupted by {signal.Signals(interrupts.received).name} at t = {t:.6g} s",
                              interrupts.received)

    def _initial_event(self, t: float, values: np.ndarray) -> float:
        """The event of initialisation, every FMU leaving it for continuous-time mode; returns the first time
        event."""
        self._evaluate(t, None, values)
        return min(c.event_update(at_initialisation=True) for c, _ in self._members)

    # -- CVODE ----------------------------------------------------------------------
    def _cvode_members(self) -> tuple[list[str], list[cvode.Member]]:
        """The compiled loop's members, in feed-through order, and their names."""
        order, depends = self._order(initial=False)
        sources = self._sources()
        for_indicators = self._feeding_indicators(depends)
        members = []
        for name in order:
            c = self.components[name]
            free, fed, feeding, rest = self._phases(name, depends, sources)
            column = {**{o: self.column[f"{name}.{o}"] for o in free + fed}, **sources[name]}

            def phase(names: list[str], c=c, column=column) -> tuple[list[int], list[int]]:
                return [c.variable(v).valueReference for v in names], [column[v] for v in names]
            derivatives = [d.variable for d in c.description.derivatives]
            inputs = sorted(sources[name])
            exchange = c.description.modelExchange
            unknowns = knowns = None
            if c.provides_directional_derivatives:
                input_refs, input_sources = phase(inputs)
                unknowns = phase(free + fed)[0] + [d.valueReference for d in derivatives]
                knowns = ([d.derivative.valueReference for d in derivatives] + input_refs,
                          [0] * len(derivatives) + input_sources)
            members.append(cvode.Member(c.instance, c.addresses(c.MODEL_EXCHANGE_CALLS, missing_ok=True),
                                        c.n_states, c.n_event_indicators, exchange.needsCompletedIntegratorStep,
                                        name in for_indicators,
                                        phase(free), phase(feeding), phase(fed), phase(rest),
                                        unknowns, knowns, c.fmi_version))
        return order, members

    def _feeding_indicators(self, depends: dict[str, dict[str, set[str]]]) -> set[str]:
        """The components the event indicators need evaluated: those with indicators, the sources of their inputs,
        and, where such a source output depends on inputs, the sources of those, and so on."""
        needed = {name for name, c in self.components.items() if c.n_event_indicators}
        pending = [(name, i) for name in needed for i in self.components[name].names("input")]
        feeding = {c.end: c.start for c in self.structure.connections}
        seen: set[tuple[str, str]] = set()
        while pending:  # each input is looked at once: bounded by the inputs
            key = pending.pop()
            if key in seen or key not in feeding:
                continue
            seen.add(key)
            component, output = feeding[key]
            needed.add(component)
            pending += [(component, i) for i in depends[component].get(output, ())]
        return needed

    def _cvode_loop(self, time: np.ndarray, integration: dict, bound: float) -> tuple[list[str], cvode.CvodeLoop]:
        """The compiled loop over the grid ``time``, after the event of initialisation, and its members' names."""
        order, members = self._cvode_members()
        next_event = self._initial_event(float(time[0]), np.zeros(len(self.columns)))
        X0 = np.concatenate([self.components[name].states() for name in order] + [np.zeros(0)])
        h = float(time[1] - time[0]) if len(time) > 1 else 1.0
        return order, cvode.CvodeLoop(members, len(self.columns), X0, next_event, time, h,
                                      integration["rtol"], integration["atol"], bound, MAX_EVENTS_PER_POINT,
                                      MAX_EVALUATIONS_PER_POINT, integration["method"],
                                      exact_jacobian=self._linearised is not None)

    def _integrate_with_cvode(self, time: np.ndarray, record: np.ndarray, integration: dict, bound: float,
                              interrupts: Interrupts, bar: object) -> None:
        order, loop = self._cvode_loop(time, integration, bound)
        n_steps = len(time) - 1
        try:
            while self._recorded <= n_steps:
                first = {name: len(c.messages) for name, c in self.components.items()}
                end = min(self._recorded + _CHUNK - 1, n_steps)
                outcome = loop.run(record, end, STEPS_PER_CALL, MAX_EVENT_ITERATIONS)
                if bar is not None:
                    bar.update(loop.stop.points - self._recorded)  # points, as the co-simulation counts them
                self._recorded = loop.stop.points
                if outcome not in (cvode.DONE, cvode.PAUSED):
                    raise self._cvode_failure(outcome, loop, order, time, record, first, bound)
                if self._recorded <= n_steps:
                    self._interrupted(interrupts, loop.stop.time)
        finally:
            s = loop.statistics
            self.statistics = {name.replace("_", " "): getattr(s, name) for name, _ in s._fields_}
            loop.close()

    def _cvode_failure(self, outcome: int, loop: cvode.CvodeLoop, order: list[str], time: np.ndarray,
                       record: np.ndarray, first: dict[str, int], bound: float) -> UserError:
        """The error of a failed `cvode.CvodeLoop.run`, in one line."""
        stop, t = loop.stop, loop.stop.time
        next_point = float(time[min(stop.points, len(time) - 1)])
        if outcome == cvode.FMI_FAILED:
            name = order[stop.member]
            component = self.components[name]
            return component.failure(component.MODEL_EXCHANGE_CALLS[stop.call], stop.status, t, first[name])
        if outcome == cvode.DIVERGED:
            return Divergence.of(self.columns[stop.column], record[stop.points - 1, stop.column],
                                 time[stop.points - 1], bound)
        if outcome == cvode.NOT_FINITE:
            states = [f"{name}.{d.variable.name}" for name in order
                      for d in self.components[name].description.derivatives]
            return Divergence(f"divergence: {states[stop.member]} is not finite at t = {t:.6g} s")
        if outcome == cvode.EVENTS_PILE_UP:
            return _events_pile_up(t, next_point)
        if outcome == cvode.STUCK:
            return _stuck(t, next_point)
        if outcome in (cvode.NOT_SETTLED, cvode.TERMINATED):
            return self.components[order[stop.member]].event_failure(outcome == cvode.TERMINATED, t)
        message = stop.message.decode("utf-8", "replace").strip()
        return UserError(f"the integration from t = {t!r} s failed (CVODE, {cvode.flag_name(stop.status)})"
                         + (f": {message}" if message else ""))

    # -- solve_ivp ------------------------------------------------------------------
    def _integrate_with_solve_ivp(self, time: np.ndarray, record: np.ndarray, integration: dict, bound: float,
                                  interrupts: Interrupts, bar: object) -> None:
        method, rtol, atol = integration["method"], integration["rtol"], integration["atol"]
        n_steps, step_size = len(time) - 1, (float(time[1] - time[0]) if len(time) > 1 else 1.0)
        values = np.zeros(len(self.columns))
        self.statistics = {"derivatives": 0, "jacobians": 0, "time events": 0, "state events": 0,
                           "integrations": 0}
        k = 0
        evaluations = 0  # since the last recorded point

        def derivative(t: float, X: np.ndarray) -> np.ndarray:
            nonlocal evaluations
            self._interrupted(interrupts, t)  # a signal stops the integration where it is, a long one too
            self.statistics["derivatives"] += 1
            evaluations += 1
            if evaluations > MAX_EVALUATIONS_PER_POINT:
                raise _stuck(t, float(time[min(k, n_steps)]))
            return self._derivative(t, X, values)

        def jacobian(t: float, X: np.ndarray) -> np.ndarray:
            self._interrupted(interrupts, t)
            self.statistics["jacobians"] += 1
            return self._jacobian(t, X, values)
        # the implicit methods take the loop's Jacobian where every FMU gives its partial derivatives
        exact = {"jac": jacobian} if method in IMPLICIT and self._linearised is not None else {}

        def keep(t: float, X: np.ndarray) -> None:
            nonlocal k, evaluations
            evaluations = 0
            self._evaluate(t, X, values)
            record[k] = values
            bad = np.flatnonzero(~(np.abs(values) <= bound))
            k += 1
            self._recorded = k
            if bar is not None and k > 1:
                bar.update(1)
            if bad.size:
                raise Divergence.of(self.columns[bad[0]], values[bad[0]], t, bound)

        events = [lambda t, X, j=j: self._indicator(t, X, values, j) for j in range(len(self._indicators))]
        for event in events:
            event.terminal = True
        on_grid = 1e-9 * step_size  # an event this close to a grid point is at it
        t, stop = float(time[0]), float(time[-1])
        next_event = self._initial_event(t, values)
        X = self._states()
        keep(t, X)
        # a state event is handled EVENT_HYSTERESIS after the root, where its indicator has
        # clearly changed sign (at the root itself it may be on either side)
        beyond_root: float | None = None
        events_since, last_k = 0, k  # events since the last recorded point
        for _ in range((MAX_EVENTS_PER_POINT + 1) * (n_steps + 1)):  # each point within its budget
            if k > n_steps:
                break
            events_since = 0 if k != last_k else events_since + 1
            last_k = k
            if events_since > MAX_EVENTS_PER_POINT:
                raise _events_pile_up(t, float(time[k]))
            end = min(next_event, stop, beyond_root if beyond_root is not None else math.inf)
            inside = time[k:][time[k:] < end - on_grid]
            detect = events if beyond_root is None and self._indicators else None
            if end > t:
                self.statistics["integrations"] += 1
                solution = self._integrate(derivative, (t, end), X, method, [*inside, end], detect, rtol,
                                           atol, exact)
                if solution.status == -1:
                    raise UserError(f"the integration from t = {t!r} s failed: {solution.message}")
                # an event before the first point of t_eval leaves t and y empty lists
                times = np.asarray(solution.t, dtype=float)
                points = np.reshape(np.asarray(solution.y, dtype=float), (X.size, times.size))
                for t_k, X_k in zip(times, points.T):
                    if t_k < end - on_grid:
                        keep(float(t_k), X_k)
                if solution.status == 1:  # a root of an indicator, before end
                    t = float(min(e[0] for e in solution.t_events if e.size))
                    X = next(y[0] for e, y in zip(solution.t_events, solution.y_events)
                             if e.size and e[0] == t)
                    self.statistics["state events"] += 1
                    beyond_root = t + EVENT_HYSTERESIS
                    continue
                t, X = end, solution.y[:, -1]
            if t >= next_event or (beyond_root is not None and t >= beyond_root):
                self.statistics["time events"] += t >= next_event
                X, next_event = self._event(t, X, values)
                beyond_root = None
            if k <= n_steps and abs(t - time[k]) <= on_grid:
                keep(float(time[k]), X)
            if k <= n_steps:
                self._interrupted(interrupts, t)
