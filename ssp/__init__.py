"""The SSP system structure of Fig. 2 and one parameter set per experiment.

``SystemStructure.ssd`` holds the components, the wiring of Fig. 2 and the
tools' annotations.  It declares no connector: each archive's copy gets every
component's connectors (its FMU's inputs, outputs and parameters) and the
units they use from the FMUs' model descriptions, which come from the
declared interfaces (``orchestrator/structure.py``, `write_ssd`).
"""

from pathlib import Path

#: Folder holding `SystemStructure.ssd` and the experiments' `.ssv` files.
DIR = Path(__file__).resolve().parent

#: The experiment that an archive's ``SystemStructure.ssd`` binds, and so the one that an SSP tool
#: runs when it is told none: Fig. 7, the push that the admittance yields to and recovers from.
DEFAULT_EXPERIMENT = "fig7-force-k09"
