"""quadcosim's FMU sources: an FMU per block of Fig. 2 and per source of the experiments, in two builds.

`declarations` declares every FMU's interface (the records of `interface`), and
`model_description` writes its FMI 2.0 and 3.0 model descriptions; `model` holds
the mathematics every build shares.  The pythonfmu build is a slave class per FMU
(`slave` is their base, `build` makes the FMUs, `shim` their binary); the native
build (`native`) is C that needs no Python, for FMI 2.0 and 3.0, co-simulation and
Model Exchange.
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
