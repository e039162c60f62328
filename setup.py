"""The orchestrator's optional C extensions (see orchestrator/engine/compiled.py); all else is in pyproject.toml.

Without a C compiler (or Python's headers) they are skipped, with one line
saying so, and quadcosim runs its plain-Python loop and CSV writer instead.
"""

import sys

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext
from setuptools.errors import CCompilerError, CompileError, ExecError, LinkError, PlatformError


class OptionalBuildExt(build_ext):
    """build_ext that skips an extension it cannot compile, and says so once."""

    def run(self) -> None:
        self.skipped = []
        try:
            super().run()
        except PlatformError:  # no compiler at all
            self.skipped = [ext.name for ext in self.extensions]
        if self.skipped:
            print(f"quadcosim: no working C compiler, so {', '.join(self.skipped)} were skipped: runs will use "
                  "the plain-Python master loop, which is slower (docs/performance.md measures by how much), and "
                  "native FMUs cannot be built", file=sys.stderr)

    def build_extension(self, ext: Extension) -> None:
        try:
            super().build_extension(ext)
        except (CCompilerError, CompileError, ExecError, LinkError, PlatformError):
            self.skipped.append(ext.name)


setup(ext_modules=[
    Extension("quadcosim.orchestrator.engine._stepping", ["orchestrator/engine/_stepping.c"],
              depends=["orchestrator/engine/_transfer.h"], extra_compile_args=["-O2"]),
    Extension("quadcosim.orchestrator.engine._continuous", ["orchestrator/engine/_continuous.c"],
              depends=["orchestrator/engine/_transfer.h"], extra_compile_args=["-O2"]),
    Extension("quadcosim.orchestrator.engine._csv_writer", ["orchestrator/engine/_csv_writer.c"],
              depends=["orchestrator/engine/_powers_of_ten.h"], extra_compile_args=["-O2", "-pthread"],
              extra_link_args=["-pthread"]),
], cmdclass={"build_ext": OptionalBuildExt})
