"""The settings of one run, as one frozen object validated once, when it is made.

`RunOptions` travels from the command line or the API through the study to the
engine's `simulate` and its masters unchanged; `dataclasses.replace` makes a
changed copy, validated again.  This module imports nothing but the standard
library, so that the command line builds its parser (and answers ``--version``
and ``--help``) from the choices below without loading what only a run needs.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from .errors import ConfigurationError

#: The FMI interfaces a system runs through: co-simulation, or Model Exchange under the continuous-time master.
INTERFACES = ("cs", "me")
#: The fixed-step master's algorithms (`quadcosim.orchestrator.engine.cosimulation`): ordered, or Jacobi as ecos
#: and libcosim step.
ALGORITHMS = ("ordered", "jacobi")
DEFAULT_ALGORITHM = "ordered"
#: The fixed-step master's inner loops: compiled where pip built it, and plain Python.
LOOPS = ("compiled", "python")
#: The continuous-time master's integration methods.  In the compiled loop, SUNDIALS CVODE
#: (`quadcosim.orchestrator.engine.cvode.METHODS`): ``CVODE``, the default, runs each stretch between two events
#: with the one of CVODE's integrators that suits it (Adams–Moulton for short ones, BDF with the loop's exact
#: Jacobian for long or stiff ones); ``CVODE-BDF`` and ``CVODE-Adams`` run one of them throughout.  In Python,
#: scipy's solve_ivp methods: implicit ones, LSODA, which switches to one where the loop is stiff, and two explicit
#: ones.  Where the compiled loop cannot run (no C compiler at install), Radau is the default: the only solve_ivp
#: method that runs every experiment at its pace (LSODA and BDF crawl on fig. 4's spiral).
INTEGRATION_METHODS = ("CVODE", "CVODE-BDF", "CVODE-Adams", "Radau", "BDF", "LSODA", "RK45", "DOP853")
#: The methods that run in the compiled loop (`quadcosim.orchestrator.engine.cvode`).
CVODE_METHODS = ("CVODE", "CVODE-BDF", "CVODE-Adams")
DEFAULT_INTEGRATION_METHOD = "CVODE"
#: Relative and absolute tolerances of the continuous-time master's integration (CVODE's, solve_ivp's).
DEFAULT_RTOL, DEFAULT_ATOL = 1e-8, 1e-10
#: The file formats a run can be written in, by their name's ending.
FORMATS = ("csv", "csv.gz", "parquet", "mat")
#: Default bound on every recorded signal; beyond it the run is stopped.
DIVERGENCE_BOUND = 1e6


@dataclass(frozen=True)
class RunOptions:
    """How one run goes: its time grid, its master, its bound and what is written of it.

    A field left None takes the system's own value (the SSD's start time and
    step, the parameter set's stop time) or the engine's default.

    Attributes
    ----------
    start_time, stop_time, step_size : float, optional
        The run covers t_k = t0 + k·h, k = 0 … n, up to the stop time.
    output_interval : float, optional
        What is written holds a point every ``output_interval`` seconds, a whole
        number of steps; by default every step.
    outputs : sequence of str, optional
        What is written holds the outputs matching these glob patterns; by default every output.
    file_format : {"csv", "csv.gz", "parquet"}
        The format what is written is in.
    interface : {"cs", "me"}
        ``"cs"``: the fixed-step co-simulation at step h.  ``"me"``: the continuous-time master,
        which integrates the FMUs' Model Exchange interface and records at every h.
    algorithm : {"ordered", "jacobi"}
        The co-simulation's algorithm (`quadcosim.orchestrator.engine.cosimulation.CoSimulation.run`).
    loop : {"compiled", "python"}, optional
        The co-simulation's inner loop, by default the compiled one where it was built.
    method : str, optional
        The continuous-time master's integration method, one of `INTEGRATION_METHODS`
        (default `DEFAULT_INTEGRATION_METHOD`).
    rtol, atol : float, optional
        The continuous-time master's tolerances (default `DEFAULT_RTOL`, `DEFAULT_ATOL`).
    bound : float
        Every recorded signal must stay finite and within ±bound, or the run stops.
    progress : bool, optional
        Progress shown on a terminal for long runs, as lines off one (None); always (True); never (False).
    label : str, optional
        What the progress is labelled with.
    """

    start_time: float | None = None
    stop_time: float | None = None
    step_size: float | None = None
    output_interval: float | None = None
    outputs: Sequence[str] | None = None
    file_format: str = "csv"
    interface: str = "cs"
    algorithm: str = DEFAULT_ALGORITHM
    loop: str | None = None
    method: str | None = None
    rtol: float | None = None
    atol: float | None = None
    bound: float = DIVERGENCE_BOUND
    progress: bool | None = None
    label: str | None = None

    def __post_init__(self) -> None:
        if self.file_format not in FORMATS:
            raise ConfigurationError(f"unknown format {self.file_format!r}; the formats are {', '.join(FORMATS)}")
        if self.algorithm not in ALGORITHMS:
            raise ConfigurationError(f"unknown algorithm {self.algorithm!r}; the algorithms are "
                                     f"{', '.join(ALGORITHMS)}")
        if not (math.isfinite(self.bound) and self.bound > 0):
            raise ConfigurationError(f"bound {self.bound!r} is refused: it must be finite and > 0")
        if self.interface not in INTERFACES:
            raise ConfigurationError(f"unknown interface {self.interface!r}; the interfaces are "
                                     f"{', '.join(INTERFACES)}")
        if self.loop is not None and self.loop not in LOOPS:
            raise ConfigurationError(f"unknown loop {self.loop!r}; the loops are {', '.join(LOOPS)}")
        if self.interface == "me":
            if self.loop is not None or self.algorithm != DEFAULT_ALGORITHM:
                raise ConfigurationError("loop and algorithm choose how a co-simulation steps: the continuous-time "
                                         "master (interface 'me') has neither")
        elif (self.method, self.rtol, self.atol) != (None, None, None):
            raise ConfigurationError("integration settings are for the continuous-time master (interface 'me')")
        if self.method is not None and self.method not in INTEGRATION_METHODS:
            raise ConfigurationError(f"unknown integration method {self.method!r}; the methods are "
                                     f"{', '.join(INTEGRATION_METHODS)}")
        for name in ("rtol", "atol"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value > 0):
                raise ConfigurationError(f"{name} {value!r} is refused: it must be > 0")
        if self.step_size is not None:
            check_step_size(self.step_size)
        if self.output_interval is not None and not (math.isfinite(self.output_interval)
                                                     and self.output_interval > 0):
            raise ConfigurationError(f"output interval {self.output_interval!r} is refused: it must be a whole "
                                     "number of steps")
        if self.outputs is not None:
            object.__setattr__(self, "outputs", tuple(self.outputs))

    @property
    def integration(self) -> dict[str, object]:
        """The continuous-time master's method and tolerances, with the defaults filled in."""
        return {"method": self.method or DEFAULT_INTEGRATION_METHOD,
                "rtol": DEFAULT_RTOL if self.rtol is None else self.rtol,
                "atol": DEFAULT_ATOL if self.atol is None else self.atol}


def check_step_size(step_size: float) -> None:
    """Refuse a communication step that is not finite and > 0."""
    if not (math.isfinite(step_size) and step_size > 0):
        raise ConfigurationError(f"step size {step_size!r} is refused: it must be > 0")


#: The options of a run that sets none.
DEFAULT_OPTIONS = RunOptions()
