"""quadcosim's FMU sources: one pythonfmu `Fmi2Slave` per block of Fig. 2.

`declarations` declares every FMU's interface (the records of `interface`);
`model` holds the mathematics they share; `slave` is the base class; `build`
turns the sources into FMUs, and `native` into C FMUs that need no Python.
"""

import importlib

#: Instance name of each block, and the module that implements it.
COMPONENTS = {
    "plant": "plant",
    "estimator": "estimator",
    "admittance": "admittance",
    "controller": "controller",
    "trajectory": "trajectory",
    "human": "human",
}
#: Every FMU quadcosim builds, by name, and its module: the components' and the nonlinear vehicle.
FMUS = {**COMPONENTS, "plant_nonlinear": "plant_nonlinear"}
#: The vehicles that can run as the instance ``plant``, by the CLI's ``--plant`` name: their FMU.
PLANTS = {"linear": "plant", "nonlinear": "plant_nonlinear"}


def slave_class(fmu: str) -> type:
    """The pythonfmu slave class of an FMU of `FMUS`."""
    module = importlib.import_module(f".{FMUS[fmu]}", __name__)
    return next(v for v in vars(module).values() if isinstance(v, type) and v.__module__ == module.__name__)
