"""quadcosim's FMU sources: one pythonfmu `Fmi2Slave` per block of Fig. 2.

`model` holds the mathematics they share; `slave` the base class; `build`
turns the sources into FMUs.
"""

#: Instance name of each block, and the module that implements it.
COMPONENTS = {
    "plant": "plant",
    "estimator": "estimator",
    "admittance": "admittance",
    "controller": "controller",
    "trajectory": "trajectory",
    "human": "human",
}
