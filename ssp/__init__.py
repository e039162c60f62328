"""The SSP system structure of Fig. 2 and one parameter set per experiment."""

from pathlib import Path

#: Folder holding `SystemStructure.ssd` and the experiments' `.ssv` files.
DIR = Path(__file__).resolve().parent
