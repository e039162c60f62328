"""quadcosim's FMU sources: one pythonfmu `Fmi2Slave` per block of Fig. 2.

`model` holds the mathematics they share; `slave` the base class; `build`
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


def slave_class(component: str) -> type:
    """The pythonfmu slave class of a component."""
    module = importlib.import_module(f"fmus.{COMPONENTS[component]}")
    return next(v for v in vars(module).values() if isinstance(v, type) and v.__module__ == module.__name__)
