"""``python -m quadcosim``: the command line."""

import sys

from quadcosim.orchestrator.cli import main

if __name__ == "__main__":  # not on import (a documentation tool imports every module)
    sys.exit(main())
