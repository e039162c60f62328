"""An FMI 2.0 FMU instance, co-simulation or Model Exchange (fmpy's `FMU2Slave` and `FMU2Model`)."""

from __future__ import annotations

import ctypes
import itertools
from collections.abc import Mapping

from fmpy.fmi2 import (
    FMU2Model,
    FMU2Slave,
    defaultCallbacks,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.logging import addLoggerProxy

from .component import Component


def _dispatch(env: int | None, instance: bytes, status: int, category: bytes, message: bytes) -> None:
    component = _LOGGING.get(env or 0)
    if component is not None:
        component.on_log(status, message.decode("utf-8", "replace"))


# fmpy's native logger proxy formats the variadic message and calls one Python
# logger per process, so one dispatcher routes messages by componentEnvironment.
_LOGGING: dict[int, FMI2Component] = {}
_LOGGER = fmi2CallbackLoggerTYPE(_dispatch)
_keys = itertools.count(1)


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
    MODEL_EXCHANGE_CALLS = ("fmi2SetTime", "fmi2SetContinuousStates", "fmi2GetContinuousStates", "fmi2GetDerivatives",
                            "fmi2GetEventIndicators", "fmi2GetReal", "fmi2SetReal", "fmi2EnterEventMode",
                            "fmi2NewDiscreteStates", "fmi2EnterContinuousTimeMode", "fmi2CompletedIntegratorStep",
                            "fmi2GetDirectionalDerivative")
    DISCRETE_STATES = ("fmi2NewDiscreteStates", "newDiscreteStates")

    def _instantiate(self, identifier: str, interface: str, logging: bool) -> FMU2Slave | FMU2Model:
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
