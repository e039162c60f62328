"""An FMI 3.0 FMU instance, co-simulation or Model Exchange (fmpy's `FMU3Slave` and `FMU3Model`)."""

from __future__ import annotations

import functools
from collections.abc import Mapping
from pathlib import Path

from fmpy.fmi3 import FMU3Model, FMU3Slave
from lxml import etree

from .component import Component


class FMI3Component(Component):
    """An instantiated FMI 3.0 FMU, for co-simulation or Model Exchange (`Component`'s parameters)."""

    PREFIX = "fmi3"
    fmi_version = 3
    LOOP_CALLS = ("fmi3GetFloat64", "fmi3SetFloat64", "fmi3DoStep")
    SETTERS = {"Real": ("fmi3SetFloat64", "setFloat64"), "Integer": ("fmi3SetInt32", "setInt32"),
               "Boolean": ("fmi3SetBoolean", "setBoolean"), "String": ("fmi3SetString", "setString")}
    REAL_GETTER = ("fmi3GetFloat64", "getFloat64")
    STATE_CALLS = (("fmi3GetFMUState", "getFMUState"), ("fmi3SetFMUState", "setFMUState"))
    INTERFACES = ("cs", "me")
    MODEL_EXCHANGE_CALLS = ("fmi3SetTime", "fmi3SetContinuousStates", "fmi3GetContinuousStates",
                            "fmi3GetContinuousStateDerivatives", "fmi3GetEventIndicators", "fmi3GetFloat64",
                            "fmi3SetFloat64", "fmi3EnterEventMode", "fmi3UpdateDiscreteStates",
                            "fmi3EnterContinuousTimeMode", "fmi3CompletedIntegratorStep",
                            "fmi3GetDirectionalDerivative")
    DISCRETE_STATES = ("fmi3UpdateDiscreteStates", "updateDiscreteStates")

    def _instantiate(self, identifier: str, interface: str, logging: bool) -> FMU3Slave | FMU3Model:
        # FMI 3.0's logger takes the message as it is, and fmpy passes no instance environment: one per instance
        fmu = (FMU3Model if interface == "me" else FMU3Slave)(
            guid=self.description.guid, unzipDirectory=self.unzip_dir, modelIdentifier=identifier,
            instanceName=self.name)
        call = "fmi3InstantiateModelExchange" if interface == "me" else "fmi3InstantiateCoSimulation"
        self._call(call, lambda: fmu.instantiate(
            loggingOn=logging, logMessage=lambda env, status, category, message: self.on_log(
                status, message.decode("utf-8", "replace"))))
        return fmu

    @functools.cached_property
    def provides_directional_derivatives(self) -> bool:
        """Read from the model description itself: fmpy (0.3.32) leaves FMI 3.0's attribute out."""
        root = etree.parse(str(Path(self.unzip_dir) / "modelDescription.xml")).getroot()
        return root.find("ModelExchange").get("providesDirectionalDerivatives") == "true"

    def setup(self, start_time: float, stop_time: float | None = None,
              parameters: Mapping[str, float | int | bool] | None = None) -> None:
        """The parameters, then fmi3EnterInitializationMode, which takes the times."""
        self.time = start_time
        if parameters:
            self.set(parameters)
        self._fmpy(("fmi3EnterInitializationMode", "enterInitializationMode"), startTime=start_time,
                   stopTime=stop_time)
        self.initializing = True
