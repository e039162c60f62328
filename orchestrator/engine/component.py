"""One FMU instance: what the FMI 2.0 and 3.0 classes share (`fmi2.FMI2Component`, `fmi3.FMI3Component`).

A thin wrapper around fmpy's `FMU2Slave`, `FMU2Model`, `FMU3Slave` and `FMU3Model`:
variables by name, typed set and get, log messages collected and passed on
with the instance name, and FMI failures turned into `ComponentError`, which
names the component, the call, the time and the FMI status.  The rest of
quadcosim reads both versions alike, in FMI 2.0's type names (FMI 3.0's
Float64 is a Real, its Int32 an Integer).  `loading.open_component` opens an
FMU with the class of its version.
"""

from __future__ import annotations

import ctypes
import math
import shutil
from collections.abc import Callable, Iterable, Mapping, Sequence

import fmpy
import numpy as np
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Error
from fmpy.model_description import ModelDescription

from .errors import UserError

#: The statuses, without the prefix of their FMI version (fmi2, fmi3): the same values in both.
STATUS_NAMES = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")
#: FMI 2.0's names of FMI 3.0's types; the types of both are named so here.
FMI2_TYPES = {"Float64": "Real", "Int32": "Integer"}

#: The places of the Model Exchange functions in `Component.MODEL_EXCHANGE_CALLS`.
(SET_TIME, SET_STATES, GET_STATES, GET_DERIVATIVES, GET_EVENT_INDICATORS, GET_REAL, SET_REAL, ENTER_EVENT_MODE,
 UPDATE_DISCRETE_STATES, ENTER_CONTINUOUS_TIME_MODE, COMPLETED_INTEGRATOR_STEP, GET_DIRECTIONAL_DERIVATIVE) = range(12)
#: The most updates of the discrete states at one event (an FMU that never settles is refused).
MAX_EVENT_ITERATIONS = 100

#: Called with (instance name, FMI status, message) for every log message.
LogSink = Callable[[str, int, str], None]


def _doubles(values: np.ndarray) -> ctypes._Pointer:
    """A C pointer to the (contiguous, float64) array ``values``, which must outlive the call."""
    return values.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


class ComponentError(UserError, RuntimeError):
    """An FMI call that did not return OK or Warning."""

    def __init__(self, component: str, call: str, status: int, time: float | None,
                 detail: str = "", initializing: bool = False) -> None:
        at = f" at t = {time:.6g} s" if time is not None else ""
        prefix = call[:4]  # fmi2 or fmi3, the version of the call
        label = prefix + STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else str(status)
        if initializing and detail:  # the FMU's reason first: the call is only where it was found
            text = f"component {component}, at initialisation: {detail} ({call}{at} returned {label})"
        else:
            text = f"component {component}: {call}{at} returned {label}" + (f": {detail}" if detail else "")
        super().__init__(text)
        self.component, self.call, self.status, self.time = component, call, status, time


class Component:
    """An instantiated FMU, of the version of its subclass.

    Parameters
    ----------
    unzip_dir : the folder the FMU is unpacked in, which the instance removes when closed
    description : its model description
    name : instance name
    log : where log messages go, besides `messages`
    logging : the ``loggingOn`` the FMU is instantiated with; the FMUs of
        quadcosim log their errors either way
    interface : ``"cs"`` (co-simulation) or ``"me"`` (Model Exchange)
    """

    #: The version's prefix of its calls' names, ``"fmi2"`` or ``"fmi3"``.
    PREFIX = ""
    #: The version, 2 or 3.
    fmi_version = 0
    #: The functions of the master's loop, in the order of `stepping.CALLS`.
    LOOP_CALLS: tuple[str, str, str] = ("", "", "")
    #: The FMI function that sets each type, and fmpy's method that calls it.
    SETTERS: dict[str, tuple[str, str]] = {}
    #: The FMI function that gets Reals, and fmpy's method that calls it.
    REAL_GETTER: tuple[str, str] = ("", "")
    #: The FMI functions that get and set the FMU state, and fmpy's methods that call them.
    STATE_CALLS: tuple[tuple[str, str], tuple[str, str]] = (("", ""), ("", ""))
    #: The interfaces this version's class runs: co-simulation, and Model Exchange where it says so.
    INTERFACES = ("cs",)
    #: Model Exchange: the version's functions of the continuous-time loop, in the order of ``_continuous.c``'s
    #: CALL_* values (`SET_TIME`, ...).
    MODEL_EXCHANGE_CALLS: tuple[str, ...] = ()
    #: The FMI function that updates the discrete states at an event, and fmpy's method that calls it.
    DISCRETE_STATES: tuple[str, str] = ("", "")

    def __init__(self, unzip_dir: str, description: ModelDescription, name: str, log: LogSink | None = None,
                 logging: bool = True, interface: str = "cs") -> None:
        self.name = name
        self.log = log
        self.messages: list[tuple[int, str]] = []
        self.unzip_dir = unzip_dir
        self.description = description
        kind = description.modelExchange if interface == "me" else description.coSimulation
        for v in description.modelVariables:
            v.type = FMI2_TYPES.get(v.type, v.type)
        self.variables = {v.name: v for v in description.modelVariables if v.causality != "independent"}
        self.time: float | None = None
        self.initializing = False  # between EnterInitializationMode and ExitInitializationMode
        self.running = False  # initialised, and no call failed since: Terminate is allowed
        self.fmu = self._instantiate(kind.modelIdentifier, interface, logging)

    def _instantiate(self, identifier: str, interface: str, logging: bool) -> object:
        """fmpy's object for the instance, instantiated."""
        raise NotImplementedError

    def on_log(self, status: int, text: str) -> None:
        """Keep a message of this instance and pass it on to `log`."""
        self.messages.append((status, text))
        if self.log is not None:
            self.log(self.name, status, text)

    def _call(self, call: str, action: Callable[[], object]) -> object:
        first = len(self.messages)
        try:
            return action()
        except FMICallException as error:
            raise self._failure(call, error.status, first) from None

    def _failure(self, call: str, status: int, first_message: int) -> ComponentError:
        self.running = False  # FMI: an error leaves the instance Terminated
        errors = [m for s, m in self.messages[first_message:] if s >= fmi2Error]
        return ComponentError(self.name, call, status, self.time, errors[0] if errors else "", self.initializing)

    def _fmpy(self, call: tuple[str, str], *arguments: object, **keywords: object) -> object:
        """fmpy's method ``call[1]`` for the FMI function ``call[0]``, its failure a `ComponentError`."""
        return self._call(call[0], lambda: getattr(self.fmu, call[1])(*arguments, **keywords))

    # -- what the master's compiled loop calls -------------------------------
    @property
    def instance(self) -> int:
        """The address of the instance (fmi2Component, fmi3Instance)."""
        return self.fmu.component

    @property
    def loop_calls(self) -> tuple[str, str, str]:
        """The names of the functions the master's loop calls, in the order of `stepping.CALLS`."""
        return self.LOOP_CALLS

    def addresses(self, functions: Iterable[str], missing_ok: bool = False) -> tuple[int, ...]:
        """The addresses of the FMI ``functions`` in the FMU's binary; with ``missing_ok``, 0 for one it lacks."""
        return tuple(ctypes.cast(getattr(self.fmu.dll, f), ctypes.c_void_p).value if not missing_ok or
                     hasattr(self.fmu.dll, f) else 0 for f in functions)

    def failure(self, call: str, status: int, time: float, first_message: int) -> ComponentError:
        """The error for ``call`` at ``time``, with the first error logged since message ``first_message``."""
        self.time = time
        return self._failure(call, status, first_message)

    # -- variables --------------------------------------------------------
    def names(self, causality: str, kind: str | None = None) -> list[str]:
        """The names of the variables of ``causality`` ("input", "output", ...), and of FMI type ``kind`` if
        given ("Real", ...), in model order."""
        return [v.name for v in self.description.modelVariables
                if v.causality == causality and kind in (None, v.type)]

    def variable(self, name: str) -> fmpy.model_description.ScalarVariable:
        """The variable ``name``; `KeyError` naming the component if it has none."""
        try:
            return self.variables[name]
        except KeyError:
            raise KeyError(f"component {self.name} has no variable {name!r}") from None

    def set(self, values: Mapping[str, float | int | bool]) -> None:
        """Set variables by name, each with its own FMI type."""
        by_type: dict[str, tuple[list[int], list]] = {}
        for name, value in values.items():
            v = self.variable(name)
            refs, vals = by_type.setdefault(v.type, ([], []))
            refs.append(v.valueReference)
            vals.append(value)
        for kind, (refs, vals) in by_type.items():
            if kind == "Integer":
                vals = [int(v) for v in vals]
            elif kind == "Boolean":
                vals = [bool(v) for v in vals]
            self._fmpy(self.SETTERS[kind], refs, vals)

    def get(self, names: Iterable[str]) -> list[float]:
        """Get Real variables by name."""
        return self._fmpy(self.REAL_GETTER, [self.variable(n).valueReference for n in names])

    def directional_derivative(self, unknowns: Sequence[str], knowns: Sequence[str],
                               seed: Sequence[float]) -> np.ndarray:
        """J seed, for J the partial derivatives of ``unknowns`` (outputs, state derivatives) by ``knowns``
        (inputs, states), by name (``fmi2GetDirectionalDerivative``, ``fmi3GetDirectionalDerivative``)."""
        return self._directional(self._references(unknowns), self._references(knowns), list(seed))

    def jacobian(self, unknowns: Sequence[str], knowns: Sequence[str]) -> np.ndarray:
        """J itself: a column per known, the directional derivative along its unit seed."""
        rows, J = self._references(unknowns), np.zeros((len(unknowns), len(knowns)))
        for k, known in enumerate(self._references(knowns)):
            J[:, k] = self._directional(rows, [known], [1.0])
        return J

    def _references(self, names: Sequence[str]) -> list[int]:
        return [self.variable(n).valueReference for n in names]

    def _directional(self, rows: list[int], columns: list[int], seed: list[float]) -> np.ndarray:
        return np.array(self._fmpy((f"{self.PREFIX}GetDirectionalDerivative", "getDirectionalDerivative"),
                                   rows, columns, seed))

    # -- Model Exchange --------------------------------------------------------
    @property
    def n_states(self) -> int:
        """The number of continuous states (Model Exchange)."""
        return len(self.description.derivatives)

    @property
    def n_event_indicators(self) -> int:
        return self.description.numberOfEventIndicators

    @property
    def provides_directional_derivatives(self) -> bool:
        """Whether its Model Exchange interface gives directional derivatives."""
        return self.description.modelExchange.providesDirectionalDerivative

    def _direct(self, call: int, *arguments: object) -> None:
        """Call the FMU's function ``MODEL_EXCHANGE_CALLS[call]`` on the instance straight through ctypes (fmpy set
        its argument types), without fmpy's per-call wrapping: the continuous-time master makes dozens per
        derivative."""
        first = len(self.messages)
        name = self.MODEL_EXCHANGE_CALLS[call]
        status = getattr(self.fmu.dll, name)(self.fmu.component, *arguments)
        if status >= fmi2Error:
            raise self._failure(name, status, first)

    def _reals(self, call: int, names: list[str]) -> tuple[np.ndarray, Callable[[], None]]:
        """A buffer for the Real variables ``names``, and a function that gets (`GET_REAL`) or sets (`SET_REAL`)
        them from it in one call of the version's function."""
        refs = (ctypes.c_uint * len(names))(*(self.variable(n).valueReference for n in names))
        values = np.zeros(len(names))
        pointer = _doubles(values)
        extra = (len(names),) if self.fmi_version == 3 else ()  # FMI 3.0's: the number of values, again

        def transfer() -> None:
            if names:
                self._direct(call, refs, len(names), pointer, *extra)
        return values, transfer

    def real_reader(self, names: list[str]) -> Callable[[], np.ndarray]:
        """A function reading the Real variables ``names`` into an array that it reuses."""
        values, get = self._reals(GET_REAL, names)

        def read() -> np.ndarray:
            get()
            return values
        return read

    def real_writer(self, names: list[str]) -> Callable[[np.ndarray], None]:
        """A function setting the Real variables ``names`` to the values it is given."""
        buffer, set_ = self._reals(SET_REAL, names)

        def write(values: np.ndarray) -> None:
            buffer[:] = values
            set_()
        return write

    def set_time(self, t: float) -> None:
        self.time = t
        self._direct(SET_TIME, t)

    def set_states(self, x: np.ndarray) -> None:
        states = np.ascontiguousarray(x, dtype=float)
        self._direct(SET_STATES, _doubles(states), states.size)

    def _read(self, call: int, n: int) -> np.ndarray:
        values = np.empty(n)
        self._direct(call, _doubles(values), n)
        return values

    def states(self) -> np.ndarray:
        return self._read(GET_STATES, self.n_states)

    def derivatives(self) -> np.ndarray:
        return self._read(GET_DERIVATIVES, self.n_states)

    def event_indicators(self) -> np.ndarray:
        return self._read(GET_EVENT_INDICATORS, self.n_event_indicators)

    def event_update(self, at_initialisation: bool = False) -> float:
        """Handle an event at the current time (after initialisation, the first): event mode, discrete states
        updated until the FMU needs no more, continuous-time mode.  Returns the next time event (inf: none)."""
        if not at_initialisation:
            self._fmpy((self.MODEL_EXCHANGE_CALLS[ENTER_EVENT_MODE], "enterEventMode"))
        for _ in range(MAX_EVENT_ITERATIONS):
            needed, terminate, _, _, defined, next_time = self._fmpy(self.DISCRETE_STATES)
            if not needed:
                break
        else:
            raise self.event_failure(terminated=False)
        if terminate:
            raise self.event_failure(terminated=True)
        self._fmpy((self.MODEL_EXCHANGE_CALLS[ENTER_CONTINUOUS_TIME_MODE], "enterContinuousTimeMode"))
        return next_time if defined else math.inf

    def event_failure(self, terminated: bool, time: float | None = None) -> UserError:
        """The error of an event at ``time`` (by default the FMU's) that did not end: the FMU asked to terminate,
        or its discrete states did not settle."""
        t = self.time if time is None else time
        if terminated:
            return UserError(f"component {self.name}: the FMU asked to terminate the simulation at t = {t!r} s")
        return UserError(f"component {self.name}: at t = {t!r} s its discrete states did not settle in "
                         f"{MAX_EVENT_ITERATIONS} iterations of {self.DISCRETE_STATES[0]}")

    # -- calling sequence ---------------------------------------------------
    def setup(self, start_time: float, stop_time: float | None = None,
              parameters: Mapping[str, float | int | bool] | None = None) -> None:
        """Set the parameters and enter initialisation mode, at ``start_time``, in the version's sequence."""
        raise NotImplementedError

    def exit_initialization(self) -> None:
        self._fmpy((f"{self.PREFIX}ExitInitializationMode", "exitInitializationMode"))
        self.initializing, self.running = False, True

    def step(self, t: float, h: float) -> None:
        self.time = t
        self._fmpy((f"{self.PREFIX}DoStep", "doStep"), currentCommunicationPoint=t, communicationStepSize=h)

    def reset(self) -> None:
        """Reset: back to the state after instantiation, for another run of the same instance."""
        self.messages.clear()
        self.initializing = self.running = False
        self._fmpy((f"{self.PREFIX}Reset", "reset"))

    def get_state(self) -> object:
        return self._fmpy(self.STATE_CALLS[0])

    def set_state(self, state: object) -> None:
        self._fmpy(self.STATE_CALLS[1], state)

    def close(self) -> None:
        """terminate (where FMI allows it: initialised, and no error since) and freeInstance, then remove the
        unpacked files."""
        if self.running:
            try:
                self.fmu.terminate()
            except FMICallException:
                pass
        self.fmu.freeInstance()
        self._forget()
        shutil.rmtree(self.unzip_dir, ignore_errors=True)

    def _forget(self) -> None:
        """What the version keeps of an instance beyond its life: nothing, unless it says so."""

    def __enter__(self) -> Component:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
