"""An FMI 3.0 FMU instance, for co-simulation (fmpy's `FMU3Slave`)."""

from __future__ import annotations

from collections.abc import Mapping

from fmpy.fmi3 import FMU3Slave

from .component import Component


class FMI3Component(Component):
    """An instantiated FMI 3.0 co-simulation FMU (`Component`'s parameters)."""

    PREFIX = "fmi3"
    fmi_version = 3
    LOOP_CALLS = ("fmi3GetFloat64", "fmi3SetFloat64", "fmi3DoStep")
    SETTERS = {"Real": ("fmi3SetFloat64", "setFloat64"), "Integer": ("fmi3SetInt32", "setInt32"),
               "Boolean": ("fmi3SetBoolean", "setBoolean"), "String": ("fmi3SetString", "setString")}
    REAL_GETTER = ("fmi3GetFloat64", "getFloat64")
    STATE_CALLS = (("fmi3GetFMUState", "getFMUState"), ("fmi3SetFMUState", "setFMUState"))

    def _instantiate(self, identifier: str, interface: str, logging: bool) -> FMU3Slave:
        # FMI 3.0's logger takes the message as it is, and fmpy passes no instance environment: one per instance
        fmu = FMU3Slave(guid=self.description.guid, unzipDirectory=self.unzip_dir, modelIdentifier=identifier,
                        instanceName=self.name)
        self._call("fmi3InstantiateCoSimulation", lambda: fmu.instantiate(
            loggingOn=logging, logMessage=lambda env, status, category, message: self.on_log(
                status, message.decode("utf-8", "replace"))))
        return fmu

    def setup(self, start_time: float, stop_time: float | None = None,
              parameters: Mapping[str, float | int | bool] | None = None) -> None:
        """The parameters, then fmi3EnterInitializationMode, which takes the times."""
        self.time = start_time
        if parameters:
            self.set(parameters)
        self._fmpy(("fmi3EnterInitializationMode", "enterInitializationMode"), startTime=start_time,
                   stopTime=stop_time)
        self.initializing = True
