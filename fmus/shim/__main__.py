"""``python -m quadcosim.fmus.shim [OUT]``: recompile the status shim."""

import sys
from pathlib import Path

from . import BINARY, compile_shim

print(compile_shim(Path(sys.argv[1]) if len(sys.argv) > 1 else BINARY))
