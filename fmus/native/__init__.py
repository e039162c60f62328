"""Native FMUs: C FMUs that need no Python, for FMI 2.0 and 3.0, co-simulation and Model Exchange.

Each component's model is a C file of this folder (``plant.c``, ``estimator.c``, ...), over the
instance's life they share (``runtime.c``) and the FMI 2.0 and 3.0 entry points (``fmi2.c``,
``fmi3.c``); what comes from the component's declaration and from `quadcosim.fmus.model` is
generated into two headers (``generate.py``), and ``build.py`` compiles and packs the FMUs.
"""
