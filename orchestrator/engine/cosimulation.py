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

Python plans the loop; the loop itself (`quadcosim.orchestrator.engine.stepping`) runs compiled,
calling each FMU's fmi2GetReal, fmi2SetReal and fmi2DoStep directly, or, where
quadcosim was installed without a C compiler, in plain Python with the same
calls and results.
"""

from __future__ import annotations

import signal

import numpy as np

from .errors import UserError
from .grid import communication_points
from .interrupts import Interrupts
from .options import DEFAULT_OPTIONS, RunOptions
from .progress import run_progress
from .result import Result
from .stepping import DIVERGED, FMI_FAILED, CompiledLoop, Member, PythonLoop, make_loop
from .system import Divergence, Interrupted, System, check_memory

#: Communication points per call of the loop, between progress updates.
_CHUNK = 1000


class CoSimulation(System):
    """A system of co-simulation FMUs, ready to run once at a fixed communication step."""

    INTERFACE = "cs"

    def _plan(self, loop: str | None, algorithm: str, timed: bool) -> tuple[list[str], CompiledLoop | PythonLoop]:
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
        jacobi = algorithm == "jacobi"
        order, depends = (list(self.components), None) if jacobi else self._order(initial=False)
        sources = self._sources()
        members = []
        for name in order:
            c = self.components[name]
            outputs = c.names("output", "Real")
            # inputs that feed an output are set in step 2, before the outputs they feed are read
            state, feed, feed_inputs, inputs = ((outputs, [], [], sorted(sources[name])) if jacobi
                                                else self._phases(name, depends, sources))
            # where each output goes, and where each input comes from
            column = {**{o: self.column[f"{name}.{o}"] for o in outputs}, **sources[name]}
            phase = [([c.variable(v).valueReference for v in names], [column[v] for v in names])
                     for names in (state, feed_inputs, feed, inputs)]
            members.append(Member(c.instance, c.addresses(c.loop_calls), *phase, c.fmi_version))
        return order, make_loop(members, len(self.columns), loop, timed)

    # -- the run ------------------------------------------------------------------
    def run(self, start_time: float, step_size: float, n_steps: int, options: RunOptions = DEFAULT_OPTIONS,
            timed: bool = False) -> Result:
        """Step the initialised system ``n_steps`` times and record every output at every point.

        Of ``options``, ``loop`` chooses the inner loop (`quadcosim.orchestrator.engine.stepping`),
        ``algorithm`` the order of the calls (see `_plan`), and ``bound``, ``progress`` and ``label``
        what they say.  With ``timed``, `call_seconds` then holds the wall time spent in each
        component's FMI calls, by (component, call).
        """
        check_memory(n_steps + 1, len(self.columns))
        bound = options.bound
        order, plan = self._plan(options.loop, options.algorithm, timed)
        record = np.empty((n_steps + 1, len(self.columns)))  # rows are exposed only once written
        time = communication_points(start_time, step_size, n_steps)
        values = np.zeros(len(self.columns))
        bar = run_progress(n_steps, step_size, options.progress, options.label)
        k, points = 0, 0
        try:
            with Interrupts() as interrupts:
                while k <= n_steps:
                    end = min(k + _CHUNK - 1, n_steps)
                    first = {name: len(c.messages) for name, c in self.components.items()}
                    outcome, stop = plan.run(values, record, time, k, end, n_steps, step_size, bound)
                    points = stop.points
                    if outcome == FMI_FAILED:
                        name = order[stop.member]
                        raise self.components[name].failure(self.components[name].loop_calls[stop.call], stop.status,
                                                            float(time[stop.point]), first[name])
                    if outcome == DIVERGED:
                        raise Divergence.of(self.columns[stop.column], values[stop.column],
                                            time[stop.point], bound)
                    if bar is not None:
                        bar.update(end - k + 1)
                    k = end + 1
                    if interrupts.received is not None and k <= n_steps:
                        raise Interrupted(f"interrupted by {signal.Signals(interrupts.received).name} at "
                                          f"t = {time[k - 1]:.6g} s", interrupts.received)
        except UserError as error:
            raise self._stopped(error, time, record, points) from None
        finally:
            if bar is not None:
                bar.close()
            self.call_seconds = {(name, call): float(plan.seconds[j, i]) for j, name in enumerate(order)
                                 for i, call in enumerate(self.components[name].loop_calls)}
        return self._result(time, record, step_size)
