"""The ``quadcosim`` command line."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from fmus.build import build_fmus


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="quadcosim", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    build = commands.add_parser("build", help="build the six FMUs")
    build.add_argument("--out", type=Path, default=Path("build/fmus"), help="output folder")
    args = parser.parse_args(argv)
    if args.command == "build":
        for name, path in build_fmus(args.out).items():
            print(f"{name}: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
