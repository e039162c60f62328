"""The master's compiled inner loop (``_stepping.c``) and the plan it runs.

Python decides what moves where; C does the moving.  A `Member` is one FMU's
part of a communication point: the FMI functions to call and, for each of the
four phases the master module describes, the value references and the columns
of the signal vector they read from or write to.  `run` then advances the
system over many points in one call, with no Python per FMI call.
"""

from __future__ import annotations

import ctypes
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from orchestrator.compiled import library

# The run keeps the GIL: pythonfmu FMUs take it at every FMI call, which is then cheap,
# and the log callbacks need it too.
_LIBRARY = library("_stepping", keep_gil=True)

#: The FMI functions of a member, in the order of ``_stepping.c``'s CALL_* values.
CALLS = ("fmi2GetReal", "fmi2SetReal", "fmi2DoStep")
#: Results of `run`, as ``_stepping.c``'s RUN_* values.
DONE, FMI_FAILED, DIVERGED = 0, 1, 2

_index_pointer = ctypes.POINTER(ctypes.c_int64)
_double_pointer = ctypes.POINTER(ctypes.c_double)


class _Transfer(ctypes.Structure):
    _fields_ = [("n", ctypes.c_int64), ("refs", ctypes.POINTER(ctypes.c_uint)), ("columns", _index_pointer)]


class _Member(ctypes.Structure):
    _fields_ = [("instance", ctypes.c_void_p), ("get_real", ctypes.c_void_p), ("set_real", ctypes.c_void_p),
                ("do_step", ctypes.c_void_p), ("state", _Transfer), ("feed_inputs", _Transfer),
                ("feed", _Transfer), ("inputs", _Transfer)]


class Stop(ctypes.Structure):
    """Where `run` stopped: the point reached, the rows recorded and, on failure, why."""

    _fields_ = [("point", ctypes.c_int64), ("points", ctypes.c_int64), ("member", ctypes.c_int64),
                ("call", ctypes.c_int64), ("status", ctypes.c_int64), ("column", ctypes.c_int64)]


_run = _LIBRARY.quadcosim_run
_run.restype = ctypes.c_int
_run.argtypes = [ctypes.POINTER(_Member), ctypes.c_int64, _double_pointer, ctypes.c_int64, _double_pointer,
                 ctypes.c_int64, ctypes.c_int64, ctypes.c_int64, ctypes.c_double, ctypes.c_double,
                 ctypes.c_double, _double_pointer, _double_pointer, ctypes.POINTER(Stop)]

Phase = tuple[Sequence[int], Sequence[int]]
"""Value references, and the signal column each value comes from or goes to."""


@dataclass
class Member:
    """One FMU's share of a communication point.

    ``functions`` are the addresses of its fmi2GetReal, fmi2SetReal and
    fmi2DoStep; each phase pairs value references with signal columns.
    """

    instance: int
    functions: tuple[int, int, int]
    state: Phase
    feed_inputs: Phase
    feed: Phase
    inputs: Phase


class Loop:
    """A plan of `Member` s, in feed-through order, over a signal vector of ``n_columns``."""

    def __init__(self, members: Sequence[Member], n_columns: int) -> None:
        self.n_columns = n_columns
        self._keep: list[np.ndarray] = []  # the arrays the C structures point into
        self._members = (_Member * len(members))(*[self._member(m) for m in members])
        widest = max([len(p[0]) for m in members for p in (m.state, m.feed_inputs, m.feed, m.inputs)] + [1])
        self._scratch = np.zeros(widest)
        #: Seconds spent in each call, as ``seconds[member, CALLS.index(call)]``, if timed.
        self.seconds = np.zeros((len(members), len(CALLS)))

    def _transfer(self, phase: Phase) -> _Transfer:
        refs = np.ascontiguousarray(phase[0], dtype=np.uintc)
        columns = np.ascontiguousarray(phase[1], dtype=np.int64)
        self._keep += [refs, columns]
        return _Transfer(len(refs), refs.ctypes.data_as(ctypes.POINTER(ctypes.c_uint)),
                         columns.ctypes.data_as(_index_pointer))

    def _member(self, m: Member) -> _Member:
        return _Member(m.instance, *m.functions, self._transfer(m.state), self._transfer(m.feed_inputs),
                       self._transfer(m.feed), self._transfer(m.inputs))

    def run(self, values: np.ndarray, record: np.ndarray, k_begin: int, k_end: int, n_steps: int,
            t0: float, h: float, bound: float, timed: bool = False) -> tuple[int, Stop]:
        """Points ``k_begin`` to ``k_end`` of the loop; returns `DONE`, `FMI_FAILED` or `DIVERGED`.

        ``values`` (the signal vector) and ``record`` (one row per point) are
        float64 C-contiguous arrays, updated in place.
        """
        stop = Stop()
        seconds = self.seconds.ctypes.data_as(_double_pointer) if timed else None
        outcome = _run(self._members, len(self._members), values.ctypes.data_as(_double_pointer), self.n_columns,
                       record.ctypes.data_as(_double_pointer), k_begin, k_end, n_steps, t0, h, bound,
                       self._scratch.ctypes.data_as(_double_pointer), seconds, ctypes.byref(stop))
        return outcome, stop
