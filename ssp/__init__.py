"""The SSP system structure of Fig. 2 and one parameter set per experiment."""

from pathlib import Path

#: Folder holding `SystemStructure.ssd` and the experiments' `.ssv` files.
DIR = Path(__file__).resolve().parent

#: The experiment that an archive's ``SystemStructure.ssd`` binds, and so the one that an SSP tool
#: runs when it is told none: Fig. 7, the push that the admittance yields to and recovers from.
DEFAULT_EXPERIMENT = "fig7-force-k09"
