"""``python -m quadcosim``: the command line."""

import sys

from quadcosim.orchestrator.cli import main

sys.exit(main())
