"""The master's inner loop and the plan it runs: compiled (``_stepping.c``), or in plain Python.

Python decides what moves where; the loop does the moving.  A `Member` is one
FMU's part of a communication point: the FMI functions to call and, for each
of the four phases the master module describes, the value references and the
columns of the signal vector they read from or write to.

Two loops run a plan, with the same calls in the same order, so their results
are the same to the bit:

- `CompiledLoop` advances the system over many points in one call of C, with
  no Python per FMI call.  It needs the C extension, which pip builds where it
  finds a C compiler.
- `PythonLoop` makes the same calls through ctypes, one at a time.
"""

from __future__ import annotations

import ctypes
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from fmpy.fmi2 import fmi2Warning

from .compiled import WITHOUT_THEM, library
from .errors import ConfigurationError

# Both loops keep the GIL: pythonfmu FMUs take it at every FMI call, which is then cheap,
# and the log callbacks need it too.
_LIBRARY = library("_stepping", keep_gil=True)
#: The loop run where none is named (`LOOPS`): the compiled one where it was built.
DEFAULT_LOOP = "compiled" if _LIBRARY is not None else "python"

#: The FMI functions of a member, in the order of ``_stepping.c``'s CALL_* values (FMI 3.0's are
#: fmi3GetFloat64, fmi3SetFloat64 and fmi3DoStep).
CALLS = ("fmi2GetReal", "fmi2SetReal", "fmi2DoStep")
#: Results of `run`, as ``_stepping.c``'s RUN_* values.
DONE, FMI_FAILED, DIVERGED = 0, 1, 2

_index_pointer = ctypes.POINTER(ctypes.c_int64)
_double_pointer = ctypes.POINTER(ctypes.c_double)


class Transfer(ctypes.Structure):
    """One phase of one FMU, as the C loops read it: value references and their signal columns."""

    _fields_ = [("n", ctypes.c_int64), ("refs", ctypes.POINTER(ctypes.c_uint)), ("columns", _index_pointer)]


class _Member(ctypes.Structure):
    _fields_ = [("instance", ctypes.c_void_p), ("get_real", ctypes.c_void_p), ("set_real", ctypes.c_void_p),
                ("do_step", ctypes.c_void_p), ("state", Transfer), ("feed_inputs", Transfer),
                ("feed", Transfer), ("inputs", Transfer), ("fmi_version", ctypes.c_int64)]


class Stop(ctypes.Structure):
    """Where `run` stopped: the point reached, the rows recorded and, on failure, why."""

    _fields_ = [("point", ctypes.c_int64), ("points", ctypes.c_int64), ("member", ctypes.c_int64),
                ("call", ctypes.c_int64), ("status", ctypes.c_int64), ("column", ctypes.c_int64)]


if _LIBRARY is not None:
    _run = _LIBRARY.quadcosim_run
    _run.restype = ctypes.c_int
    _run.argtypes = [ctypes.POINTER(_Member), ctypes.c_int64, _double_pointer, ctypes.c_int64, _double_pointer,
                     ctypes.c_int64, ctypes.c_int64, ctypes.c_int64, _double_pointer, ctypes.c_double,
                     ctypes.c_double, _double_pointer, _double_pointer, ctypes.POINTER(Stop)]

Phase = tuple[Sequence[int], Sequence[int]]
"""Value references, and the signal column each value comes from or goes to."""


def transfer(phase: Phase, keep: list[np.ndarray]) -> Transfer:
    """``phase`` as a `Transfer`; the arrays it points into are appended to ``keep``, which must outlive it."""
    refs = np.ascontiguousarray(phase[0], dtype=np.uintc)
    columns = np.ascontiguousarray(phase[1], dtype=np.int64)
    keep += [refs, columns]
    return Transfer(len(refs), refs.ctypes.data_as(ctypes.POINTER(ctypes.c_uint)),
                    columns.ctypes.data_as(_index_pointer))


@dataclass
class Member:
    """One FMU's share of a communication point.

    ``functions`` are the addresses of its fmi2GetReal, fmi2SetReal and
    fmi2DoStep, or in FMI 3.0 (``fmi_version`` 3) of fmi3GetFloat64,
    fmi3SetFloat64 and fmi3DoStep; each phase pairs value references with
    signal columns.
    """

    instance: int
    functions: tuple[int, int, int]
    state: Phase
    feed_inputs: Phase
    feed: Phase
    inputs: Phase
    fmi_version: int = 2


class CompiledLoop:
    """A plan of `Member` s, in feed-through order, over a signal vector of ``n_columns``, run in C."""

    def __init__(self, members: Sequence[Member], n_columns: int, timed: bool = False) -> None:
        if _LIBRARY is None:
            raise ConfigurationError("the compiled loop (_stepping.c) was not built: " + WITHOUT_THEM)
        self.n_columns = n_columns
        self._keep: list[np.ndarray] = []  # the arrays the C structures point into
        self._members = (_Member * len(members))(*[self._member(m) for m in members])
        widest = max([len(p[0]) for m in members for p in (m.state, m.feed_inputs, m.feed, m.inputs)] + [1])
        self._scratch = np.zeros(widest)
        #: Seconds spent in each call, as ``seconds[member, CALLS.index(call)]``, if timed.
        self.seconds = np.zeros((len(members), len(CALLS)))
        self.timed = timed

    def _member(self, m: Member) -> _Member:
        return _Member(m.instance, *m.functions, *[transfer(p, self._keep) for p in (m.state, m.feed_inputs,
                                                                                      m.feed, m.inputs)],
                       m.fmi_version)

    def run(self, values: np.ndarray, record: np.ndarray, time: np.ndarray, k_begin: int, k_end: int,
            n_steps: int, h: float, bound: float) -> tuple[int, Stop]:
        """Points ``k_begin`` to ``k_end`` of the loop, point k at ``time[k]`` and each step ``h``; returns `DONE`,
        `FMI_FAILED` or `DIVERGED`.

        ``values`` (the signal vector) and ``record`` (one row per point) are
        float64 C-contiguous arrays, updated in place.
        """
        stop = Stop()
        seconds = self.seconds.ctypes.data_as(_double_pointer) if self.timed else None
        outcome = _run(self._members, len(self._members), values.ctypes.data_as(_double_pointer), self.n_columns,
                       record.ctypes.data_as(_double_pointer), k_begin, k_end, n_steps,
                       time.ctypes.data_as(_double_pointer), h, bound,
                       self._scratch.ctypes.data_as(_double_pointer), seconds, ctypes.byref(stop))
        return outcome, stop


# fmi2GetReal and fmi2SetReal have the same C signature; the pointers are passed as addresses.
_TRANSFER_FUNCTION = ctypes.PYFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t,
                                       ctypes.c_void_p)
_DO_STEP_FUNCTION = ctypes.PYFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double,
                                      ctypes.c_int)
# FMI 3.0's: the number of values after the values, and doStep's four results
_TRANSFER3_FUNCTION = ctypes.PYFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t,
                                        ctypes.c_void_p, ctypes.c_size_t)
_DO_STEP3_FUNCTION = ctypes.PYFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double,
                                       ctypes.c_bool, *[ctypes.POINTER(ctypes.c_bool)] * 3,
                                       ctypes.POINTER(ctypes.c_double))
_GET, _SET, _STEP = range(len(CALLS))


def _python_functions(m: Member) -> tuple[Callable[..., int], ...]:
    """The member's FMI functions, each called with FMI 2.0's arguments."""
    if m.fmi_version == 2:
        return (_TRANSFER_FUNCTION(m.functions[_GET]), _TRANSFER_FUNCTION(m.functions[_SET]),
                _DO_STEP_FUNCTION(m.functions[_STEP]))
    get, set_ = _TRANSFER3_FUNCTION(m.functions[_GET]), _TRANSFER3_FUNCTION(m.functions[_SET])
    do_step = _DO_STEP3_FUNCTION(m.functions[_STEP])
    # quadcosim asks for no event mode and no early return: doStep's results are not read
    event, terminate, early, reached = ctypes.c_bool(), ctypes.c_bool(), ctypes.c_bool(), ctypes.c_double()

    def step(instance: int, t: float, h: float, no_set_prior: int) -> int:
        return do_step(instance, t, h, bool(no_set_prior), event, terminate, early, reached)
    return (lambda instance, refs, n, values: get(instance, refs, n, values, n),
            lambda instance, refs, n, values: set_(instance, refs, n, values, n), step)


class _PythonTransfer:
    """One phase of one member, ready to call: its references, and a buffer for the values moved.

    Outputs bound for consecutive columns are read straight into the signal
    vector (`direct`), with no copy.
    """

    def __init__(self, phase: Phase) -> None:
        self.refs = np.ascontiguousarray(phase[0], dtype=np.uintc)
        self.columns = np.asarray(phase[1], dtype=np.intp)
        self.buffer = np.zeros(len(self.refs))
        self.n, self.refs_address, self.buffer_address = len(self.refs), self.refs.ctypes.data, self.buffer.ctypes.data
        first = int(self.columns[0]) if self.n else 0
        self.direct = bool(self.n) and np.array_equal(self.columns, np.arange(first, first + self.n))
        self.offset = first * self.buffer.itemsize


class _PythonMember(NamedTuple):
    instance: int
    functions: tuple[Callable[..., int], ...]  # in the order of CALLS
    state: _PythonTransfer
    feed_inputs: _PythonTransfer
    feed: _PythonTransfer
    inputs: _PythonTransfer


def _timed(function: Callable[..., int], seconds: np.ndarray, member: int, call: int) -> Callable[..., int]:
    """``function``, adding the wall time of each call to ``seconds[member, call]``."""
    clock = time.perf_counter

    def timed_call(*arguments: object) -> int:
        started = clock()
        status = function(*arguments)
        seconds[member, call] += clock() - started
        return status
    return timed_call


class PythonLoop:
    """The loop of `CompiledLoop`, in plain Python: the same FMI calls, in the same order, through ctypes."""

    def __init__(self, members: Sequence[Member], n_columns: int, timed: bool = False) -> None:
        self.n_columns, self.timed = n_columns, timed
        self._members = [_PythonMember(m.instance, _python_functions(m),
                                       *[_PythonTransfer(p) for p in (m.state, m.feed_inputs, m.feed, m.inputs)])
                         for m in members]
        self.seconds = np.zeros((len(members), len(CALLS)))

    def run(self, values: np.ndarray, record: np.ndarray, time: np.ndarray, k_begin: int, k_end: int,
            n_steps: int, h: float, bound: float) -> tuple[int, Stop]:
        """As `CompiledLoop.run`."""
        stop = Stop(point=k_begin, points=k_begin)
        base = values.ctypes.data

        def target(transfer: _PythonTransfer) -> int:
            return base + transfer.offset if transfer.direct else transfer.buffer_address

        def function(j: int, call: int) -> Callable[..., int]:
            plain = self._members[j].functions[call]
            return _timed(plain, self.seconds, j, call) if self.timed else plain

        members = list(enumerate(self._members))
        state = [(j, m.instance, function(j, _GET), m.state, target(m.state)) for j, m in members if m.state.n]
        feed = [(j, m.instance, function(j, _GET), function(j, _SET), m.feed_inputs, m.feed, target(m.feed))
                for j, m in members if m.feed.n]
        inputs = [(j, m.instance, function(j, _SET), m.inputs) for j, m in members if m.inputs.n]
        steps = [(j, m.instance, function(j, _STEP)) for j, m in members]

        def failed(j: int, call: int, status: int) -> tuple[int, Stop]:
            stop.member, stop.call, stop.status = j, call, status
            return FMI_FAILED, stop

        for k in range(k_begin, k_end + 1):
            t = float(time[k])
            stop.point = k
            for j, instance, get_real, transfer, address in state:
                status = get_real(instance, transfer.refs_address, transfer.n, address)
                if not transfer.direct:
                    values[transfer.columns] = transfer.buffer
                if status > fmi2Warning:
                    return failed(j, _GET, status)
            for j, instance, get_real, set_real, feed_inputs, outputs, address in feed:
                if feed_inputs.n:
                    values.take(feed_inputs.columns, out=feed_inputs.buffer)
                    status = set_real(instance, feed_inputs.refs_address, feed_inputs.n, feed_inputs.buffer_address)
                    if status > fmi2Warning:
                        return failed(j, _SET, status)
                status = get_real(instance, outputs.refs_address, outputs.n, address)
                if not outputs.direct:
                    values[outputs.columns] = outputs.buffer
                if status > fmi2Warning:
                    return failed(j, _GET, status)
            record[k] = values
            stop.points = k + 1
            within = np.abs(values) <= bound  # false for NaN too
            if not within.all():
                stop.column = int(np.argmin(within))
                return DIVERGED, stop
            if k == n_steps:
                break
            for j, instance, set_real, transfer in inputs:
                values.take(transfer.columns, out=transfer.buffer)
                status = set_real(instance, transfer.refs_address, transfer.n, transfer.buffer_address)
                if status > fmi2Warning:
                    return failed(j, _SET, status)
            for j, instance, do_step in steps:
                status = do_step(instance, t, h, 1)
                if status > fmi2Warning:
                    return failed(j, _STEP, status)
        return DONE, stop


def make_loop(members: Sequence[Member], n_columns: int, loop: str | None = None,
              timed: bool = False) -> CompiledLoop | PythonLoop:
    """The loop named ``loop`` (one of `LOOPS`; by default `DEFAULT_LOOP`) over a plan; ``timed``: it keeps the
    seconds spent in each FMI call (``seconds``)."""
    loop = loop or DEFAULT_LOOP
    return (CompiledLoop if loop == "compiled" else PythonLoop)(members, n_columns, timed)
