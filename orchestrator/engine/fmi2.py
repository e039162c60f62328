"""An FMI 2.0 FMU instance, co-simulation or Model Exchange (fmpy's `FMU2Slave` and `FMU2Model`)."""

from __future__ import annotations

import ctypes
import itertools
import math
from collections.abc import Callable, Mapping

import numpy as np
from fmpy.fmi2 import (
    FMU2Model,
    FMU2Slave,
    defaultCallbacks,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Error,
)
from fmpy.logging import addLoggerProxy

from .component import Component
from .errors import UserError

#: The most fmi2NewDiscreteStates calls of one event (an FMU that never settles is refused).
MAX_EVENT_ITERATIONS = 100


def _dispatch(env: int | None, instance: bytes, status: int, category: bytes, message: bytes) -> None:
    component = _LOGGING.get(env or 0)
    if component is not None:
        component.on_log(status, message.decode("utf-8", "replace"))


# fmpy's native logger proxy formats the variadic message and calls one Python
# logger per process, so one dispatcher routes messages by componentEnvironment.
_LOGGING: dict[int, FMI2Component] = {}
_LOGGER = fmi2CallbackLoggerTYPE(_dispatch)
_keys = itertools.count(1)


def _doubles(values: np.ndarray) -> ctypes._Pointer:
    """A C pointer to the (contiguous, float64) array ``values``, which must outlive the call."""
    return values.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


class FMI2Component(Component):
    """An instantiated FMI 2.0 FMU, for co-simulation or Model Exchange (`Component`'s parameters)."""

    PREFIX = "fmi2"
    fmi_version = 2
    LOOP_CALLS = ("fmi2GetReal", "fmi2SetReal", "fmi2DoStep")
    SETTERS = {"Real": ("fmi2SetReal", "setReal"), "Integer": ("fmi2SetInteger", "setInteger"),
               "Boolean": ("fmi2SetBoolean", "setBoolean"), "String": ("fmi2SetString", "setString")}
    REAL_GETTER = ("fmi2GetReal", "getReal")
    STATE_CALLS = (("fmi2GetFMUstate", "getFMUstate"), ("fmi2SetFMUstate", "setFMUstate"))
    INTERFACES = ("cs", "me")

    def _instantiate(self, identifier: str, interface: str, logging: bool) -> FMU2Slave | FMU2Model:
        self._states = np.zeros(self.n_states)  # what set_states passes (Model Exchange)
        self._states_pointer = _doubles(self._states)
        self._key = next(_keys)
        _LOGGING[self._key] = self
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = _LOGGER
        self._callbacks.allocateMemory = defaultCallbacks.allocateMemory
        self._callbacks.freeMemory = defaultCallbacks.freeMemory
        self._callbacks.componentEnvironment = self._key
        addLoggerProxy(ctypes.byref(self._callbacks))
        fmu = (FMU2Model if interface == "me" else FMU2Slave)(
            guid=self.description.guid, unzipDirectory=self.unzip_dir, modelIdentifier=identifier,
            instanceName=self.name)
        self._call("fmi2Instantiate", lambda: fmu.instantiate(callbacks=self._callbacks, loggingOn=logging))
        return fmu

    def _forget(self) -> None:
        _LOGGING.pop(self._key, None)

    def setup(self, start_time: float, stop_time: float | None = None,
              parameters: Mapping[str, float | int | bool] | None = None) -> None:
        """fmi2SetupExperiment, the parameters, then fmi2EnterInitializationMode."""
        self.time = start_time
        self._fmpy(("fmi2SetupExperiment", "setupExperiment"), startTime=start_time, stopTime=stop_time)
        if parameters:
            self.set(parameters)
        self._fmpy(("fmi2EnterInitializationMode", "enterInitializationMode"))
        self.initializing = True

    # -- Model Exchange --------------------------------------------------------
    def event_failure(self, terminated: bool, time: float | None = None) -> UserError:
        """The error of an event at ``time`` (by default the FMU's) that did not end: the FMU asked to terminate,
        or its discrete states did not settle."""
        t = self.time if time is None else time
        if terminated:
            return UserError(f"component {self.name}: the FMU asked to terminate the simulation at t = {t!r} s")
        return UserError(f"component {self.name}: at t = {t!r} s its discrete states did not settle in "
                         f"{MAX_EVENT_ITERATIONS} iterations of fmi2NewDiscreteStates")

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
        """A function reading the Real variables ``names`` into an array that it reuses."""
        refs = (ctypes.c_uint * len(names))(*(self.variable(n).valueReference for n in names))
        values = np.zeros(len(names))
        pointer = _doubles(values)

        def read() -> np.ndarray:
            if names:
                self._direct("fmi2GetReal", refs, len(names), pointer)
            return values
        return read

    def real_writer(self, names: list[str]) -> Callable[[np.ndarray], None]:
        """A function setting the Real variables ``names`` to the values it is given."""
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
            self._fmpy(("fmi2EnterEventMode", "enterEventMode"))
        for _ in range(MAX_EVENT_ITERATIONS):
            needed, terminate, _, _, defined, next_time = self._fmpy(("fmi2NewDiscreteStates", "newDiscreteStates"))
            if not needed:
                break
        else:
            raise self.event_failure(terminated=False)
        if terminate:
            raise self.event_failure(terminated=True)
        self._fmpy(("fmi2EnterContinuousTimeMode", "enterContinuousTimeMode"))
        return next_time if defined else math.inf
