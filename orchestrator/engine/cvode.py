"""The continuous-time master's compiled loop (``_continuous.c``), integrated by SUNDIALS CVODE.

CVODE is the integrator OMSimulator and FMPy run Model Exchange FMUs with.
It is taken from FMPy, a dependency already: FMPy ships SUNDIALS 7's shared
libraries (CVODE with its serial vector and dense matrix and solver) for
Linux, Windows and macOS and loads them with ctypes.  quadcosim passes the
addresses of the few functions it calls to its loop, which then runs
CVODE, the FMUs and the recording without returning to Python.  (sundials4py,
SUNDIALS' own binding, would serve Python callbacks; the point here is to
have none.)

The loop needs the C extension, as the compiled co-simulation loop does, and
a SUNDIALS library for the platform.  Where either is missing, `UNAVAILABLE`
says why, and the continuous-time master uses scipy's solve_ivp.
"""

from __future__ import annotations

import ctypes
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .compiled import WITHOUT_THEM, library
from .component import GET_DIRECTIONAL_DERIVATIVE
from .errors import ConfigurationError
from .stepping import Phase, Transfer, transfer

_LIBRARY = library("_continuous", keep_gil=True)
#: The major version of SUNDIALS whose types ``_continuous.c`` declares.
SUNDIALS_MAJOR = 7

#: The SUNDIALS functions the loop calls, in the order of ``_continuous.c``'s `Sundials`, with their libraries.
SUNDIALS_FUNCTIONS = (
    ("sundials_core", "SUNContext_Create"), ("sundials_core", "SUNContext_Free"),
    ("sundials_core", "SUNContext_ClearErrHandlers"), ("sundials_core", "SUNContext_PushErrHandler"),
    ("sundials_nvecserial", "N_VNew_Serial"), ("sundials_core", "N_VGetArrayPointer"),
    ("sundials_core", "N_VDestroy"), ("sundials_sunmatrixdense", "SUNDenseMatrix"),
    ("sundials_sunmatrixdense", "SUNDenseMatrix_Data"), ("sundials_core", "SUNMatDestroy"),
    ("sundials_sunlinsoldense", "SUNLinSol_Dense"), ("sundials_core", "SUNLinSolFree"),
    ("sundials_cvode", "CVodeCreate"), ("sundials_cvode", "CVodeInit"), ("sundials_cvode", "CVodeReInit"),
    ("sundials_cvode", "CVodeSStolerances"), ("sundials_cvode", "CVodeSetUserData"),
    ("sundials_cvode", "CVodeSetLinearSolver"), ("sundials_cvode", "CVodeSetJacFn"),
    ("sundials_cvode", "CVodeRootInit"), ("sundials_cvode", "CVodeSetNoInactiveRootWarn"),
    ("sundials_cvode", "CVodeSetStopTime"), ("sundials_cvode", "CVodeSetMaxNumSteps"), ("sundials_cvode", "CVode"),
    ("sundials_cvode", "CVodeGetDky"), ("sundials_cvode", "CVodeFree"), ("sundials_cvode", "CVodeGetNumLinSolvSetups"),
    ("sundials_cvode", "CVodeGetNumErrTestFails"), ("sundials_cvode", "CVodeSetMaxHnilWarns"),
    ("sundials_cvode", "SUNNonlinSol_FixedPoint"), ("sundials_cvode", "CVodeSetNonlinearSolver"),
    ("sundials_core", "SUNNonlinSolFree"), ("sundials_cvode", "CVodeSetInitStep"),
    ("sundials_cvode", "CVodeGetLastStep"))
#: The methods of the loop, as ``_continuous.c``'s METHOD_* values:
#:
#: - ``CVODE-BDF``: BDF with Newton's iteration on the loop's exact Jacobian (where a member with states or inputs
#:   gives no directional derivatives, CVODE differences the loop instead), for stiff loops too;
#: - ``CVODE-Adams``: Adams–Moulton with functional iteration, which needs no Jacobian, for loops that are not
#:   stiff; it restarts cheaper;
#: - ``CVODE``: either, segment by segment: Adams up to a time event less than `SHORT_SEGMENT` away, BDF up to one
#:   further away, and BDF from then on once an Adams segment has taken more than `ADAMS_STEPS_PER_SEGMENT` steps
#:   (the loop is stiff).
METHODS = ("CVODE-BDF", "CVODE-Adams", "CVODE")
#: ``CVODE``'s choice: measured on the shipped loop, Adams is 3 times faster than BDF between noise samples 1 ms
#: apart and 1.5 times at 30 ms, and BDF 4 to 6 times faster over the seconds between pushes with the noise off.
SHORT_SEGMENT = 0.1
ADAMS_STEPS_PER_SEGMENT = 5000
#: Results of `CvodeLoop.run`, as ``_continuous.c``'s RUN_* values.
(DONE, PAUSED, FMI_FAILED, DIVERGED, NOT_FINITE, INTEGRATOR_FAILED, EVENTS_PILE_UP, STUCK, NOT_SETTLED,
 TERMINATED) = range(10)


def _sundials() -> tuple[ctypes.Array | None, ctypes.CDLL | None, str | None]:
    """The addresses of `SUNDIALS_FUNCTIONS`, CVODE's library and None; or None, None and why they are missing."""
    if _LIBRARY is None:
        return None, None, "the compiled continuous-time loop (_continuous.c) was not built: " + WITHOUT_THEM
    try:
        from fmpy.sundials import libraries
    except (ImportError, OSError) as error:  # no SUNDIALS of FMPy's for this platform
        return None, None, f"FMPy has no SUNDIALS library for this platform ({error})"
    version = [ctypes.c_int() for _ in range(3)]
    label = ctypes.create_string_buffer(32)
    libraries.sundials_core.SUNDIALSGetVersionNumber(*map(ctypes.byref, version), label, len(label))
    if version[0].value != SUNDIALS_MAJOR:  # the loop declares SUNDIALS 7's types
        return None, None, (f"FMPy's SUNDIALS is version {'.'.join(str(v.value) for v in version)}; the loop needs "
                            f"{SUNDIALS_MAJOR}.x: upgrade FMPy")
    addresses = [ctypes.cast(getattr(getattr(libraries, lib), name), ctypes.c_void_p).value
                 for lib, name in SUNDIALS_FUNCTIONS]
    return (ctypes.c_void_p * len(addresses))(*addresses), libraries.sundials_cvode, None


_FUNCTIONS, _CVODE, UNAVAILABLE = _sundials()
#: The number of a member's functions: its version's `Component.MODEL_EXCHANGE_CALLS
#: <quadcosim.orchestrator.engine.component.Component.MODEL_EXCHANGE_CALLS>`, the last being the directional
#: derivative's.
_CALLS = GET_DIRECTIONAL_DERIVATIVE + 1
"""Why the CVODE loop cannot run here, or None."""


class _Member(ctypes.Structure):
    _fields_ = [("instance", ctypes.c_void_p), ("functions", ctypes.c_void_p * _CALLS),
                ("fmi_version", ctypes.c_int64), ("n_states", ctypes.c_int64), ("n_indicators", ctypes.c_int64),
                ("completed_step", ctypes.c_int64), ("for_indicators", ctypes.c_int64), ("free", Transfer),
                ("feed_inputs", Transfer), ("fed", Transfer), ("rest", Transfer),
                ("linearised", ctypes.c_int64), ("unknowns", ctypes.POINTER(ctypes.c_uint)), ("knowns", Transfer)]


class Stop(ctypes.Structure):
    """Where `CvodeLoop.run` stopped and, on failure, why (see ``_continuous.c``)."""

    _fields_ = [("points", ctypes.c_int64), ("time", ctypes.c_double), ("member", ctypes.c_int64),
                ("call", ctypes.c_int64), ("status", ctypes.c_int64), ("column", ctypes.c_int64),
                ("message", ctypes.c_char * 400)]


class _Statistics(ctypes.Structure):
    _fields_ = [(name, ctypes.c_int64) for name in ("derivatives", "jacobians", "time_events", "state_events",
                                                     "step_events", "steps", "adams_steps", "setups",
                                                     "error_test_failures")]


if _LIBRARY is not None:
    _new = _LIBRARY.quadcosim_continuous_new
    _new.restype = ctypes.c_void_p
    _new.argtypes = [ctypes.c_void_p, ctypes.POINTER(_Member), ctypes.c_int64, ctypes.c_int64,
                     ctypes.POINTER(ctypes.c_double), ctypes.c_double, ctypes.POINTER(ctypes.c_double),
                     ctypes.c_double, ctypes.c_int64, ctypes.c_double, ctypes.c_double, ctypes.c_double, ctypes.c_int64,
                     ctypes.c_int64, ctypes.c_bool, ctypes.c_int, ctypes.c_double, ctypes.c_int64,
                     ctypes.POINTER(Stop)]
    _run = _LIBRARY.quadcosim_continuous_run
    _run.restype = ctypes.c_int
    _run.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_double), ctypes.c_int64, ctypes.c_int64,
                     ctypes.c_int64, ctypes.POINTER(_Statistics)]
    _free = _LIBRARY.quadcosim_continuous_free
    _free.argtypes = [ctypes.c_void_p]
    _jacobian = _LIBRARY.quadcosim_continuous_jacobian
    _jacobian.restype = ctypes.c_int
    _jacobian.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.POINTER(ctypes.c_double),
                          ctypes.POINTER(ctypes.c_double)]
if _CVODE is not None:
    _CVODE.CVodeGetReturnFlagName.restype = ctypes.c_char_p
    _CVODE.CVodeGetReturnFlagName.argtypes = [ctypes.c_long]


def flag_name(flag: int) -> str:
    """CVODE's name of its return ``flag`` (``CV_TOO_MUCH_WORK``, ...)."""
    return _CVODE.CVodeGetReturnFlagName(flag).decode()


@dataclass
class Member:
    """One FMU in the loop: its instance, the addresses of its FMI version's Model Exchange functions (in the
    order of ``Component.MODEL_EXCHANGE_CALLS``), and what it moves.

    ``completed_step``: it needs fmi2CompletedIntegratorStep after every step; ``for_indicators``: the event
    indicators need it evaluated (it has some, or its outputs reach the inputs of one that does).
    The phases are those of the co-simulation's `stepping.Member`; ``unknowns``
    are the value references of its free and fed outputs and its state
    derivatives, and ``knowns`` those of its states and connected inputs with
    the inputs' source columns, for the Jacobian (None: it gives no
    directional derivatives, or need not).
    """

    instance: int
    functions: Sequence[int]
    n_states: int
    n_indicators: int
    completed_step: bool
    for_indicators: bool
    free: Phase
    feed_inputs: Phase
    fed: Phase
    rest: Phase
    unknowns: Sequence[int] | None = None
    knowns: Phase | None = None
    fmi_version: int = 2


class CvodeLoop:
    """The loop over `Member` s (in feed-through order), its CVODE set up at ``time[0]`` from the states ``X0``.

    ``next_event`` is the first time event; the outputs are recorded at
    the points ``time``, t_k for k = 0..n_steps, ``h`` apart.  ``method`` is one of `METHODS`.  With
    ``exact_jacobian`` (every member with states or connected inputs gives
    directional derivatives) BDF takes the loop's Jacobian from them; without,
    CVODE differences the loop.
    """

    def __init__(self, members: Sequence[Member], n_columns: int, X0: np.ndarray, next_event: float,
                 time: np.ndarray, h: float, rtol: float, atol: float, bound: float, max_events: int,
                 max_evaluations: int, method: str = "CVODE", exact_jacobian: bool = True) -> None:
        if UNAVAILABLE is not None:
            raise ConfigurationError(f"CVODE cannot run: {UNAVAILABLE}")
        self._keep: list[np.ndarray] = []  # the arrays the C structures point into
        self._members = (_Member * len(members))(*[self._member(m) for m in members])
        exact = exact_jacobian and sum(m.n_states for m in members) > 0
        self.stop = Stop()
        self.statistics = _Statistics()
        self._X0 = np.ascontiguousarray(X0, dtype=float)
        self._time = np.ascontiguousarray(time, dtype=float)
        self._loop = _new(_FUNCTIONS, self._members, len(members), n_columns,
                          self._X0.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), next_event,
                          self._time.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), h, len(self._time) - 1,
                          rtol, atol, bound, max_events, max_evaluations, exact, METHODS.index(method),
                          SHORT_SEGMENT, ADAMS_STEPS_PER_SEGMENT, ctypes.byref(self.stop))
        if not self._loop:
            raise ConfigurationError(f"CVODE could not be set up: {self.stop.message.decode() or 'out of memory'} "
                                     f"(flag {self.stop.status})")

    def _member(self, m: Member) -> _Member:
        unknowns = np.ascontiguousarray(m.unknowns if m.unknowns is not None else [], dtype=np.uintc)
        self._keep.append(unknowns)
        return _Member(m.instance, (ctypes.c_void_p * _CALLS)(*m.functions), m.fmi_version, m.n_states,
                       m.n_indicators, m.completed_step, m.for_indicators,
                       *[transfer(p, self._keep) for p in (m.free, m.feed_inputs, m.fed, m.rest)],
                       m.unknowns is not None, unknowns.ctypes.data_as(ctypes.POINTER(ctypes.c_uint)),
                       transfer(m.knowns or ([], []), self._keep))

    def run(self, record: np.ndarray, k_end: int, max_steps: int, max_iterations: int) -> int:
        """Integrate until point ``k_end`` is recorded into ``record`` (`DONE`), for at most ``max_steps`` steps
        (`PAUSED`), or to a failure (another result; `stop` says where)."""
        return _run(self._loop, record.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), k_end, max_steps,
                    max_iterations, ctypes.byref(self.statistics))

    def jacobian(self, t: float, X: np.ndarray) -> np.ndarray:
        """The loop's Jacobian dẊ/dX at (t, X), as CVODE is given it (X in the members' order)."""
        X = np.ascontiguousarray(X, dtype=float)
        J = np.zeros((X.size, X.size))
        pointer = ctypes.POINTER(ctypes.c_double)
        if _jacobian(self._loop, t, X.ctypes.data_as(pointer), J.ctypes.data_as(pointer)):
            raise ConfigurationError(f"the loop's Jacobian failed at t = {t!r} s")
        return J.T  # C filled it column by column

    def close(self) -> None:
        if self._loop:
            _free(self._loop)
            self._loop = None
