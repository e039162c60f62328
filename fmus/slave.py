"""The base class of quadcosim's pythonfmu FMUs.

pythonfmu's `Fmi2Slave` gives the FMI calling sequence.  `QuadcosimSlave` adds
what a complete, self-describing FMU needs and pythonfmu does not do:

* the variables registered from the FMU's declared `Interface`
  (``declarations.py``), and the model description written from it
  (`interface.model_description`: units, ranges, the true dependencies);
* validation of every parameter when initialisation ends and of every
  tunable one set after it, and of every input before a step, with a log
  message naming the variable and its value; a fixed parameter set after
  initialisation is refused;
* a deep copy of the whole instance in `fmi2GetFMUstate` and its restore, so a
  master can roll a step back and redo it bit for bit; a state restores only
  into the FMU it came from, and serialises as plain data (``state.py``);
* the Python half of the binary's fast path (``shim/status_shim.c``): every
  variable's value lives in buffers shared with the binary, so a
  communication step costs one or two calls into Python instead of one per
  FMI call, whichever variables a host reads.

A subclass names its `Interface`, computes its outputs in `outputs`, what
depends on the parameters in `start`, and integrates over one communication
step in `advance`.
"""

from __future__ import annotations

import copy
import ctypes
import math
import sys
import threading
from types import SimpleNamespace
from typing import Any
from xml.etree.ElementTree import Element

import numpy as np
from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Integer, Real
from pythonfmu import __version__ as PYTHONFMU
from pythonfmu.enums import Fmi2Status, Fmi2Variability

from . import model, protocol
from . import state as fmu_state
from .interface import Interface, ParameterError, Variable
from .model_description import model_description

_KINDS = {"Real": Real, "Integer": Integer, "Boolean": Boolean}
#: How pythonfmu's setters' values become a parameter's, by kind (as its get_real, get_integer and get_boolean do).
_CONVERSIONS = {"Real": float, "Integer": int, "Boolean": bool}


def give_back_reference(namespace: dict[str, Any]) -> None:
    """Add one reference to ``namespace``, the globals of an FMU's entry script (``build.entry_script``).

    pythonfmu's lookup of the slave class, on every fmi2Instantiate, ends by
    releasing the script module's ``__dict__``, a reference it borrowed and
    never took; the script gives it back as it runs, or the dict would be freed
    under its module.
    """
    ctypes.pythonapi.Py_IncRef(ctypes.py_object(namespace))


class QuadcosimSlave(Fmi2Slave):
    """Base of the FMUs; see the module docstring.

    A subclass names its `Interface` in ``interface``; its variables are
    registered from it, each parameter an attribute of the instance and each
    input an element of its array.
    """

    interface: Interface

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.modelName = self.interface.model_name
        # Everything under _meta is fixed by the interface or derived from fixed parameters, so it is not part of
        # the FMU state.
        self._meta = SimpleNamespace(input_slots={}, output_slots={}, get_plans={}, set_plans={},
                                     inputs_finite=False)
        self.time = 0.0
        # Where the FMI state machine is, which the binary enforces (fmi_states.h) and learns from here when an
        # FMU state is restored: initialisation has begun, has ended, the instance is terminated.
        self.initializing = self.initialized = self.terminated = False
        self.stale = True
        #: Counts parameter changes, so that what depends on tunable parameters can be cached.
        self.parameter_changes = 0
        for attribute, names in self.interface.input_arrays.items():
            setattr(self, attribute, np.zeros(len(names)))
        for v in self.interface.variables:
            self._register(v)
        # The FMU's binary takes the instance from here as pythonfmu creates it (see `_shim_exchange`).
        sys.__dict__.setdefault(protocol.NEW_SLAVES, {})[threading.get_ident()] = self

    def _register(self, v: Variable) -> None:
        """Register ``v`` with pythonfmu, with the getter and setter its causality needs."""
        name = v.name
        if v.causality == "parameter":
            convert = _CONVERSIONS[v.kind]
            setattr(self, name, convert(v.start))
            getter, setter = (lambda: getattr(self, name)), (lambda value: self._set_parameter(name, convert(value)))
        elif v.causality == "input":
            i = self.interface.input_arrays[v.array].index(name)
            self._meta.input_slots[len(self.vars)] = (v.array, i)
            getter = lambda: float(getattr(self, v.array)[i])
            setter = lambda value: self._set_input(v.array, i, value)
        else:
            index = len(self._meta.output_slots)
            self._meta.output_slots[len(self.vars)] = index
            getter, setter = (lambda: float(self.outputs()[index])), None
        self.register_variable(_KINDS[v.kind](name, causality=Fmi2Causality[v.causality],
                                              variability=Fmi2Variability[v.variability],
                                              description=v.description, getter=getter, setter=setter))

    def outputs(self) -> np.ndarray:
        """Every output, in the order declared, from the current state and inputs."""
        raise NotImplementedError

    # -- values -----------------------------------------------------------
    def _set_parameter(self, name: str, value: Any) -> None:
        if self.initialized:  # checked now: no later call would
            if not self.interface[name].tunable:
                self.refuse(f"parameter {name} = {value!r} is refused: {name} is fixed once initialisation has "
                            "ended")
                return
            try:
                self.interface.check(name, value)
            except ParameterError as error:
                self.refuse(str(error))
                return
        setattr(self, name, value)
        self.stale = True
        self.parameter_changes += 1

    def _set_input(self, attribute: str, index: int, value: float) -> None:
        getattr(self, attribute)[index] = value
        if not self.initialized:
            self.stale = True

    def get_real(self, vrs: list[int]) -> list[float]:
        if not vrs:  # the binary's way to have pythonfmu pass on the log messages
            return []
        # Before initialisation ends, outputs follow the parameters and inputs set so far.
        if not self.initialized and self.stale:
            try:
                self._start_checked()
            except ParameterError as error:
                self.refuse(str(error))
                return [math.nan] * len(vrs)
        # Outputs come from one evaluation of `outputs` per call, not one per variable.
        key = tuple(vrs)
        plan = self._meta.get_plans.get(key)
        if plan is None:
            slots = self._meta.output_slots
            plan = self._meta.get_plans[key] = (np.array([slots[v] for v in vrs])
                                                if all(v in slots for v in vrs) else False)
        if plan is False:
            return super().get_real(vrs)
        return self.outputs()[plan].tolist()

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        if not vrs:  # FMI allows setting no variables
            return
        key = tuple(vrs)
        plan = self._meta.set_plans.get(key)
        if plan is None:
            slots = [self._meta.input_slots.get(v) for v in vrs]
            same = all(s is not None and s[0] == slots[0][0] for s in slots)
            plan = self._meta.set_plans[key] = (slots[0][0], np.array([s[1] for s in slots])) if same else False
        if plan is False:
            super().set_real(vrs, values)
            return
        getattr(self, plan[0])[plan[1]] = values
        if not self.initialized:
            self.stale = True

    def _start_checked(self) -> None:
        self.validate()
        self.derive()
        self.start()
        self.stale = False

    def validate(self) -> None:
        """Raise `ParameterError` for the first inadmissible parameter."""
        self.interface.validate(vars(self))  # each parameter is an attribute of its name

    def derive(self) -> None:
        """Compute what depends on the fixed parameters alone, into ``_meta`` (not part of the FMU state, so a
        restored state derives it again)."""

    def start(self) -> None:
        """Set the initial state."""

    def advance(self, t: float, h: float) -> None:
        """Integrate over [t, t + h] with the inputs held."""

    def refuse(self, message: str) -> None:
        """Log ``message`` with status fmi2Error.

        The FMU's binary (``shim/status_shim.c``) then returns fmi2Error from
        the current FMI call, which leaves the instance terminated.  No Python
        exception is raised: pythonfmu would turn it into fmi2Fatal and discard
        the instance.
        """
        self.log(message, Fmi2Status.error)
        self.terminated = True

    # -- FMI calling sequence: the binary has checked that each call is allowed in the state it is made in ---
    def setup_experiment(self, start_time: float, stop_time: float | None = None,
                         tolerance: float | None = None) -> None:
        if not math.isfinite(start_time):
            self.refuse(f"fmi2SetupExperiment is refused: start time {float(start_time)!r} must be finite")
            return
        self.time = float(start_time)

    def terminate(self) -> None:
        self.terminated = True  # fmi2Reset makes a new instance

    def enter_initialization_mode(self) -> None:
        self.initializing = True

    def exit_initialization_mode(self) -> None:
        try:
            self._start_checked()
        except ParameterError as error:
            self.refuse(str(error))
            return
        self.initializing, self.initialized = False, True

    def do_step(self, current_time: float, step_size: float) -> bool:
        problem = self._step_problem(current_time, step_size)
        if problem:
            self.refuse(problem)
            return False
        self.advance(current_time, step_size)
        self.time = current_time + step_size
        return True

    def _step_problem(self, t: float, h: float) -> str | None:
        if not math.isfinite(t):
            return f"communication point {t!r} is refused: it must be finite"
        if abs(t - self.time) > model.time_tolerance(t, model.EDGE_TOLERANCE, self.time):
            return (f"communication point {t!r} is refused: the FMU is at t = {self.time!r}, where its last step "
                    "ended (or its initialisation)")
        if not (math.isfinite(h) and h > 0):
            return f"communication step size {h!r} is refused: it must be > 0"
        order = self.interface.order_problem(vars(self))  # tunable ones may have changed since
        if order:
            return str(order)
        if self._meta.inputs_finite:  # checked by the binary (see `_shim_exchange`)
            return None
        for attribute, names in self.interface.input_arrays.items():
            values = getattr(self, attribute)
            if not np.all(np.isfinite(values)):
                i = int(np.flatnonzero(~np.isfinite(values))[0])
                return f"input {names[i]} = {float(values[i])!r} at t = {t!r} is refused: it must be finite"
        return None

    # -- the binary's fast path (shim/status_shim.c, with the bits of protocol.py) ---------------------------
    def _shim_groups(self) -> list[list[int]]:
        """The value references the binary serves from its buffers, in buffer order.

        Real inputs, Real outputs, Real parameters, Integer parameters and
        Boolean parameters: every variable the FMUs have.  Any other the binary
        forwards to Python.
        """
        index = self.interface.index
        return [list(self._meta.input_slots), list(self._meta.output_slots),
                *([index[v.name] for v in self.interface.of("parameter", kind)] for kind in _KINDS)]

    def _shim_layout(self) -> bytes:
        """uint32: the size of each of the five `_shim_groups`, their value references, then for each
        output 1 if it depends on an input (feed-through), else 0."""
        groups = self._shim_groups()
        feedthrough = [int(bool(self.interface.variables[vr].depends)) for vr in groups[1]]
        return np.array([*map(len, groups), *(vr for group in groups for vr in group), *feedthrough],
                        dtype=np.uint32).tobytes()

    def _shim_attach(self, reals: memoryview, integers: memoryview, booleans: memoryview) -> None:
        """Keep the binary's buffers.

        ``reals`` holds the Real inputs, outputs and parameters, in that order;
        the input arrays become views of it, as declared.  ``integers`` and
        ``booleans`` hold the Integer and Boolean parameters, as fmi2Integer and
        fmi2Boolean (C ``int``).
        """
        # pythonfmu put the resources folder first on sys.path to import this FMU's modules, as it does on every
        # instantiation; they are imported, so it comes off again (sys.path would grow by one an instance).
        if sys.path and sys.path[0] == self.resources:
            del sys.path[0]
        meta = self._meta
        inputs, outputs, *parameters = self._shim_groups()
        buffer, start = np.frombuffer(reals), 0
        for attribute, names in self.interface.input_arrays.items():
            view = buffer[start:start + len(names)]
            view[:] = getattr(self, attribute)
            setattr(self, attribute, view)
            start += len(names)
        meta.shim_outputs = buffer[len(inputs):len(inputs) + len(outputs)]
        arrays = (buffer[len(inputs) + len(outputs):], np.frombuffer(integers, dtype=np.intc),
                  np.frombuffer(booleans, dtype=np.intc))
        # as pythonfmu's get_real, get_integer and get_boolean convert them
        meta.shim_parameters = [(array, [self.vars[vr].getter for vr in group], convert)
                                for array, group, convert in zip(arrays, parameters, (float, int, bool))]

    def _shim_exchange(self, what: int, t: float, h: float, flags: int) -> int:
        """One call from the binary: what it asks, as `protocol.EXCHANGE_STEP`, ``EXCHANGE_OUTPUTS`` and
        ``EXCHANGE_PARAMETERS`` bits.

        ``flags`` may say that the inputs are all finite (``FLAG_INPUTS_FINITE``:
        a step need not check them).  The answer's bits are ``ANSWER_REFUSED``
        (the step was, and the outputs were not refreshed), ``ANSWER_LOGGED``
        (messages wait) and ``ANSWER_INITIALIZED``.
        """
        meta = self._meta
        answer = 0
        if what & protocol.EXCHANGE_STEP:
            meta.inputs_finite = bool(flags & protocol.FLAG_INPUTS_FINITE)
            if not self.do_step(t, h):
                answer, what = protocol.ANSWER_REFUSED, 0
            meta.inputs_finite = False
        if what & protocol.EXCHANGE_OUTPUTS:
            meta.shim_outputs[:] = self.outputs()
        if what & protocol.EXCHANGE_PARAMETERS:
            for array, getters, convert in meta.shim_parameters:
                array[:] = [convert(get()) for get in getters]
        return (answer | (protocol.ANSWER_LOGGED if self.log_queue else 0)
                | (protocol.ANSWER_INITIALIZED if self.initialized else 0)
                | (protocol.ANSWER_TERMINATED if self.terminated else 0)
                | (protocol.ANSWER_INITIALIZING if self.initializing else 0))

    # -- deep state save and restore ------------------------------------------
    # pythonfmu's identity of the instance, and what is fixed by the declarations, are not state.
    _NOT_STATE = frozenset({"vars", "log_queue", "_meta", "instance_name", "resources", "guid", "author", "license",
                            "version", "copyright", "modelName", "description", "default_experiment", "visible"})
    _IDENTITY_KEY = "__fmu__"

    @classmethod
    def identity(cls) -> str:
        """Names the FMU and, through its package's name, the digest of its sources (see fmus/build.py).

        A state is restored only into the same.
        """
        return f"{cls.__name__} {__name__.rpartition('.')[0]}"

    def _get_fmu_state(self) -> dict[str, Any]:
        state = {key: copy.deepcopy(value) for key, value in self.__dict__.items() if key not in self._NOT_STATE}
        state[self._IDENTITY_KEY] = self.identity()
        return state

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        theirs = state.get(self._IDENTITY_KEY) if isinstance(state, dict) else None
        if theirs != self.identity():
            self.refuse(f"fmi2SetFMUstate is refused: the state is of FMU {theirs!r}, not of this one "
                        f"({self.identity()})")
            return
        inputs = set(self.interface.input_arrays)
        for key, value in state.items():
            if key == self._IDENTITY_KEY:
                continue
            if key in inputs:  # in place: the binary may share the array (see `_shim_attach`)
                getattr(self, key)[:] = value
            else:
                setattr(self, key, copy.deepcopy(value))
        if self.initialized:  # what the restored fixed parameters imply, which the state does not hold
            self.derive()

    def _shim_check_state(self, data: memoryview) -> int:
        """1 (and a refusal) unless ``data`` is a serialised state of this FMU, of the shapes this instance
        holds and with admissible parameters; called by the binary."""
        try:
            problem = self._state_problem(fmu_state.from_bytes(self.identity(), bytes(data)))
        except fmu_state.StateError as error:
            problem = str(error)
        if problem:
            self.refuse(f"fmi2DeSerializeFMUstate is refused: {problem}")
            return 1
        return 0

    def _state_problem(self, state: dict[str, Any]) -> str | None:
        """What makes ``state`` no state of this FMU: an attribute that is not state, an array of another shape
        or type than this instance's, or a parameter its rule refuses."""
        own = {key: value for key, value in self.__dict__.items() if key not in self._NOT_STATE}
        for key, value in state.items():
            if key == self._IDENTITY_KEY:
                continue
            if key in self._NOT_STATE or key.startswith("_"):
                return f"the serialised state holds {key!r}, which is no FMU state"
            if isinstance(own.get(key), np.ndarray) and not (
                    isinstance(value, np.ndarray) and value.shape == own[key].shape and value.dtype == own[key].dtype):
                return (f"the serialised state's {key} is not an array of shape {own[key].shape} of "
                        f"{own[key].dtype}")
        try:
            self.interface.validate({**own, **state})
        except ParameterError as error:
            return str(error)
        return None

    @classmethod
    def _fmu_state_to_bytes(cls, state: dict[str, Any]) -> bytes:
        return fmu_state.to_bytes(cls.identity(), state)

    @classmethod
    def _fmu_state_from_bytes(cls, data: bytes) -> dict[str, Any]:
        # the binary has checked the bytes (`_shim_check_state`)
        state = fmu_state.from_bytes(cls.identity(), data)
        state[cls._IDENTITY_KEY] = cls.identity()
        return state

    # -- model description ------------------------------------------------------
    def to_xml(self, model_options: dict[str, str] | None = None) -> Element:
        """The model description of `interface` (pythonfmu's builder writes it into the FMU)."""
        return model_description(self.interface, guid=str(self.guid), generation_tool=f"PythonFMU {PYTHONFMU}",
                                 needs_execution_tool=True)
