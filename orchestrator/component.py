"""One FMU instance, driven through fmpy with the FMI 2.0 or 3.0 co-simulation calling sequence, or FMI 2.0's
Model Exchange one.

A thin wrapper around `fmpy.fmi2.FMU2Slave`, `fmpy.fmi3.FMU3Slave` and `fmpy.fmi2.FMU2Model`:
variables by name, typed set and get, log messages collected and passed on
with the instance name, and FMI failures turned into `ComponentError`, which
names the component, the call, the time and the FMI status.  The FMI version
is the FMU's: the rest of quadcosim reads both alike, in FMI 2.0's type names
(FMI 3.0's Float64 is a Real, its Int32 an Integer).
"""

from __future__ import annotations

import ctypes
import itertools
import math
import shutil
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path

import fmpy
import numpy as np
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Model,
    FMU2Slave,
    defaultCallbacks,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Error,
)
from fmpy.fmi3 import FMU3Slave
from fmpy.logging import addLoggerProxy

from ..atomic import scratch_folder
from .errors import UserError

#: The statuses, without the prefix of their FMI version (fmi2, fmi3): the same values in both.
STATUS_NAMES = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")
#: FMI 2.0's names of FMI 3.0's types; the types of both are named so here.
FMI2_TYPES = {"Float64": "Real", "Int32": "Integer"}
#: By FMI version: the functions of the master's loop (`stepping.CALLS`), and how the set of each type is named.
LOOP_CALLS = {2: ("fmi2GetReal", "fmi2SetReal", "fmi2DoStep"), 3: ("fmi3GetFloat64", "fmi3SetFloat64", "fmi3DoStep")}
_SET_CALLS = {2: {"Real": "fmi2SetReal", "Integer": "fmi2SetInteger", "Boolean": "fmi2SetBoolean",
                  "String": "fmi2SetString"},
              3: {"Real": "fmi3SetFloat64", "Integer": "fmi3SetInt32", "Boolean": "fmi3SetBoolean",
                  "String": "fmi3SetString"}}

#: The most fmi2NewDiscreteStates calls of one event (an FMU that never settles is refused).
_MAX_EVENT_ITERATIONS = 100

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


def _dispatch(env: int | None, instance: bytes, status: int, category: bytes, message: bytes) -> None:
    component = _LOGGING.get(env or 0)
    if component is not None:
        component.on_log(status, message.decode("utf-8", "replace"))


# fmpy's native logger proxy formats the variadic message and calls one Python
# logger per process, so one dispatcher routes messages by componentEnvironment.
_LOGGING: dict[int, Component] = {}
_LOGGER = fmi2CallbackLoggerTYPE(_dispatch)
_keys = itertools.count(1)


class Component:
    """An instantiated co-simulation FMU.

    Parameters
    ----------
    fmu : path of the ``.fmu`` file
    name : instance name
    log : where log messages go, besides `messages`
    logging : the ``loggingOn`` the FMU is instantiated with; the FMUs of
        quadcosim log their errors either way
    interface : ``"cs"`` (co-simulation) or ``"me"`` (Model Exchange, FMI 2.0)
    """

    def __init__(self, fmu: Path | str, name: str, log: LogSink | None = None, logging: bool = True,
                 interface: str = "cs") -> None:
        self.name = name
        self.log = log
        self.messages: list[tuple[int, str]] = []
        self.unzip_dir = fmpy.extract(str(fmu), str(scratch_folder("quadcosim-fmu")))
        self.description = read_model_description(self.unzip_dir)
        #: The FMI version, 2 or 3.
        self.fmi_version = int(self.description.fmiVersion.split(".")[0])
        kind = self.description.modelExchange if interface == "me" else self.description.coSimulation
        if kind is None or (interface == "me" and self.fmi_version != 2):
            what = "an FMI 2.0 Model Exchange" if interface == "me" else "a co-simulation"
            shutil.rmtree(self.unzip_dir, ignore_errors=True)
            raise UserError(f"component {name}: FMU {fmu} is not {what} FMU")
        self._fmi = f"fmi{self.fmi_version}"
        for v in self.description.modelVariables:
            v.type = FMI2_TYPES.get(v.type, v.type)
        self.variables = {v.name: v for v in self.description.modelVariables if v.causality != "independent"}
        self._states = np.zeros(self.n_states)  # what set_states passes (Model Exchange)
        self._states_pointer = _doubles(self._states)
        self._key = next(_keys)
        self.time: float | None = None
        self.initializing = False  # between EnterInitializationMode and ExitInitializationMode
        identifier = kind.modelIdentifier
        if self.fmi_version == 3:
            # FMI 3.0's logger takes the message as it is, and fmpy passes no instance environment: one per instance
            self.fmu = FMU3Slave(guid=self.description.guid, unzipDirectory=self.unzip_dir,
                                 modelIdentifier=identifier, instanceName=name)
            self._call("fmi3InstantiateCoSimulation", lambda: self.fmu.instantiate(
                loggingOn=logging, logMessage=lambda env, status, category, message: self.on_log(
                    status, message.decode("utf-8", "replace"))))
            return
        _LOGGING[self._key] = self
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = _LOGGER
        self._callbacks.allocateMemory = defaultCallbacks.allocateMemory
        self._callbacks.freeMemory = defaultCallbacks.freeMemory
        self._callbacks.componentEnvironment = self._key
        addLoggerProxy(ctypes.byref(self._callbacks))
        self.fmu = (FMU2Model if interface == "me" else FMU2Slave)(
            guid=self.description.guid, unzipDirectory=self.unzip_dir, modelIdentifier=identifier, instanceName=name)
        self._call("fmi2Instantiate", lambda: self.fmu.instantiate(callbacks=self._callbacks, loggingOn=logging))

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
        errors = [m for s, m in self.messages[first_message:] if s >= fmi2Error]
        return ComponentError(self.name, call, status, self.time, errors[0] if errors else "", self.initializing)

    # -- what the master's compiled loop calls -------------------------------
    @property
    def instance(self) -> int:
        """The address of the instance (fmi2Component, fmi3Instance)."""
        return self.fmu.component

    @property
    def loop_calls(self) -> tuple[str, str, str]:
        """The names of the functions the master's loop calls, in the order of `stepping.CALLS`."""
        return LOOP_CALLS[self.fmi_version]

    def addresses(self, functions: Iterable[str]) -> tuple[int, ...]:
        """The addresses of the FMI ``functions`` in the FMU's binary."""
        return tuple(ctypes.cast(getattr(self.fmu.dll, f), ctypes.c_void_p).value for f in functions)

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
        fmu = self.fmu
        setters = ({"Real": fmu.setFloat64, "Integer": fmu.setInt32, "Boolean": fmu.setBoolean,
                    "String": fmu.setString} if self.fmi_version == 3 else
                   {"Real": fmu.setReal, "Integer": fmu.setInteger, "Boolean": fmu.setBoolean,
                    "String": fmu.setString})
        for kind, (refs, vals) in by_type.items():
            if kind == "Integer":
                vals = [int(v) for v in vals]
            elif kind == "Boolean":
                vals = [bool(v) for v in vals]
            self._call(_SET_CALLS[self.fmi_version][kind], lambda s=setters[kind], r=refs, v=vals: s(r, v))

    def get(self, names: Iterable[str]) -> list[float]:
        """Get Real variables by name."""
        refs = [self.variable(n).valueReference for n in names]
        if self.fmi_version == 3:
            return self._call("fmi3GetFloat64", lambda: self.fmu.getFloat64(refs))
        return self._call("fmi2GetReal", lambda: self.fmu.getReal(refs))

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
        return np.array(self._call(f"{self._fmi}GetDirectionalDerivative",
                                   lambda: self.fmu.getDirectionalDerivative(rows, columns, seed)))

    # -- calling sequence ---------------------------------------------------
    def setup(self, start_time: float, stop_time: float | None = None,
              parameters: Mapping[str, float | int | bool] | None = None) -> None:
        """setupExperiment (FMI 2.0), parameters, then enterInitializationMode (which FMI 3.0 gives the times)."""
        self.time = start_time
        if self.fmi_version == 2:
            self._call("fmi2SetupExperiment",
                       lambda: self.fmu.setupExperiment(startTime=start_time, stopTime=stop_time))
        if parameters:
            self.set(parameters)
        if self.fmi_version == 3:
            self._call("fmi3EnterInitializationMode",
                       lambda: self.fmu.enterInitializationMode(startTime=start_time, stopTime=stop_time))
        else:
            self._call("fmi2EnterInitializationMode", self.fmu.enterInitializationMode)
        self.initializing = True

    def exit_initialization(self) -> None:
        self._call(f"{self._fmi}ExitInitializationMode", self.fmu.exitInitializationMode)
        self.initializing = False

    def step(self, t: float, h: float) -> None:
        self.time = t
        self._call(f"{self._fmi}DoStep", lambda: self.fmu.doStep(currentCommunicationPoint=t,
                                                                  communicationStepSize=h))

    def reset(self) -> None:
        """Reset: back to the state after instantiation, for another run of the same instance."""
        self.messages.clear()
        self.initializing = False
        self._call(f"{self._fmi}Reset", self.fmu.reset)

    def get_state(self) -> object:
        if self.fmi_version == 3:
            return self._call("fmi3GetFMUState", self.fmu.getFMUState)
        return self._call("fmi2GetFMUstate", self.fmu.getFMUstate)

    def set_state(self, state: object) -> None:
        if self.fmi_version == 3:
            self._call("fmi3SetFMUState", lambda: self.fmu.setFMUState(state))
        else:
            self._call("fmi2SetFMUstate", lambda: self.fmu.setFMUstate(state))

    # -- Model Exchange (FMI 2.0) --------------------------------------------
    @property
    def n_states(self) -> int:
        """The number of continuous states (Model Exchange)."""
        return len(self.description.derivatives)

    @property
    def n_event_indicators(self) -> int:
        return self.description.numberOfEventIndicators

    def _direct(self, call: str, *arguments: object) -> None:
        """Call the FMU's function ``call`` on the instance straight through ctypes (fmpy set its argument types),
        without fmpy's per-call wrapping: the continuous-time master makes dozens per derivative."""
        first = len(self.messages)
        status = getattr(self.fmu.dll, call)(self.fmu.component, *arguments)
        if status >= fmi2Error:
            raise self._failure(call, status, first)

    def real_reader(self, names: list[str]) -> Callable[[], np.ndarray]:
        """A function reading the Real variables ``names`` (FMI 2.0) into an array that it reuses."""
        refs = (ctypes.c_uint * len(names))(*(self.variable(n).valueReference for n in names))
        values = np.zeros(len(names))
        pointer = _doubles(values)

        def read() -> np.ndarray:
            if names:
                self._direct("fmi2GetReal", refs, len(names), pointer)
            return values
        return read

    def real_writer(self, names: list[str]) -> Callable[[np.ndarray], None]:
        """A function setting the Real variables ``names`` (FMI 2.0) to the values it is given."""
        refs = (ctypes.c_uint * len(names))(*(self.variable(n).valueReference for n in names))
        buffer = np.zeros(len(names))
        pointer = _doubles(buffer)

        def write(values: np.ndarray) -> None:
            if names:
                buffer[:] = values
                self._direct("fmi2SetReal", refs, len(names), pointer)
        return write

    def set_time(self, t: float) -> None:
        self.time = t
        self._direct("fmi2SetTime", t)

    def set_states(self, x: np.ndarray) -> None:
        self._states[:] = x
        self._direct("fmi2SetContinuousStates", self._states_pointer, self._states.size)

    def _read(self, call: str, n: int) -> np.ndarray:
        values = np.empty(n)
        self._direct(call, _doubles(values), n)
        return values

    def states(self) -> np.ndarray:
        return self._read("fmi2GetContinuousStates", self.n_states)

    def derivatives(self) -> np.ndarray:
        return self._read("fmi2GetDerivatives", self.n_states)

    def event_indicators(self) -> np.ndarray:
        return self._read("fmi2GetEventIndicators", self.n_event_indicators)

    def event_update(self, at_initialisation: bool = False) -> float:
        """Handle an event at the current time (after initialisation, the first): event mode, discrete states
        updated until the FMU needs no more, continuous-time mode.  Returns the next time event (inf: none)."""
        if not at_initialisation:
            self._call("fmi2EnterEventMode", self.fmu.enterEventMode)
        for _ in range(_MAX_EVENT_ITERATIONS):
            needed, terminate, _, _, defined, next_time = self._call("fmi2NewDiscreteStates",
                                                                     self.fmu.newDiscreteStates)
            if not needed:
                break
        else:
            raise UserError(f"component {self.name}: at t = {self.time!r} s its discrete states did not settle in "
                            f"{_MAX_EVENT_ITERATIONS} iterations of fmi2NewDiscreteStates")
        if terminate:
            raise UserError(f"component {self.name}: the FMU asked to terminate the simulation at t = {self.time!r} s")
        self._call("fmi2EnterContinuousTimeMode", self.fmu.enterContinuousTimeMode)
        return next_time if defined else math.inf

    def close(self) -> None:
        """terminate (if it still can) and freeInstance, then remove the unpacked files."""
        try:
            self.fmu.terminate()
        except FMICallException:
            pass
        self.fmu.freeInstance()
        _LOGGING.pop(self._key, None)
        shutil.rmtree(self.unzip_dir, ignore_errors=True)

    def __enter__(self) -> Component:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
