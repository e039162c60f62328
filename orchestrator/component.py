"""One FMU instance, driven through fmpy with the FMI 2.0 or 3.0 co-simulation calling sequence.

A thin wrapper around `fmpy.fmi2.FMU2Slave` and `fmpy.fmi3.FMU3Slave`:
variables by name, typed set and get, log messages collected and passed on
with the instance name, and FMI failures turned into `ComponentError`, which
names the component, the call, the time and the FMI status.  The FMI version
is the FMU's: the rest of quadcosim reads both alike, in FMI 2.0's type names
(FMI 3.0's Float64 is a Real, its Int32 an Integer).
"""

from __future__ import annotations

import ctypes
import itertools
import shutil
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path

import fmpy
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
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

#: Called with (instance name, FMI status, message) for every log message.
LogSink = Callable[[str, int, str], None]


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
    """

    def __init__(self, fmu: Path | str, name: str, log: LogSink | None = None, logging: bool = True) -> None:
        self.name = name
        self.log = log
        self.messages: list[tuple[int, str]] = []
        self.unzip_dir = fmpy.extract(str(fmu), str(scratch_folder("quadcosim-fmu")))
        self.description = read_model_description(self.unzip_dir)
        if self.description.coSimulation is None:
            raise ValueError(f"component {name}: {fmu} is not a co-simulation FMU")
        #: The FMI version, 2 or 3.
        self.fmi_version = int(self.description.fmiVersion.split(".")[0])
        self._fmi = f"fmi{self.fmi_version}"
        for v in self.description.modelVariables:
            v.type = FMI2_TYPES.get(v.type, v.type)
        self.variables = {v.name: v for v in self.description.modelVariables if v.causality != "independent"}
        self._key = next(_keys)
        self.time: float | None = None
        self.initializing = False  # between EnterInitializationMode and ExitInitializationMode
        identifier = self.description.coSimulation.modelIdentifier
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
        self.fmu = FMU2Slave(guid=self.description.guid, unzipDirectory=self.unzip_dir, modelIdentifier=identifier,
                             instanceName=name)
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
