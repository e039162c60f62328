"""The orchestrator's C extensions (see orchestrator/compiled.py); all else is in pyproject.toml."""

from setuptools import Extension, setup

setup(ext_modules=[
    Extension("orchestrator._stepping", ["orchestrator/_stepping.c"], extra_compile_args=["-O2"]),
    Extension("orchestrator._csv", ["orchestrator/_csv.c"], extra_compile_args=["-O2", "-pthread"],
              extra_link_args=["-pthread"]),
])
