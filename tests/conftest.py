"""Shared fixtures: the FMUs are built once per test session."""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from pathlib import Path

import pytest

from fmus import COMPONENTS
from orchestrator.component import Component
from orchestrator.experiments import ARCHIVE_NAME, build_system


@pytest.fixture(scope="session")
def build_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The six FMUs and quadcopter.ssp, built once."""
    out = tmp_path_factory.mktemp("build")
    build_system(out)
    return out


@pytest.fixture(scope="session")
def fmu_paths(build_dir: Path) -> dict[str, Path]:
    return {name: build_dir / f"{name}.fmu" for name in COMPONENTS}


@pytest.fixture(scope="session")
def archive(build_dir: Path) -> Path:
    return build_dir / ARCHIVE_NAME


class Opener:
    """Opens components that are closed at the end of the test."""

    def __init__(self, paths: Mapping[str, Path]) -> None:
        self.paths, self.opened = paths, []

    def __call__(self, component: str, parameters: Mapping[str, float] | None = None,
                 inputs: Mapping[str, float] | None = None, name: str | None = None,
                 start_time: float = 0.0, initialize: bool = True) -> Component:
        c = Component(self.paths[component], name or component)
        self.opened.append(c)
        c.setup(start_time, parameters=parameters)
        if inputs:
            c.set(inputs)
        if initialize:
            c.exit_initialization()
        return c


@pytest.fixture
def open_fmu(fmu_paths: dict[str, Path]) -> Iterator[Opener]:
    opener = Opener(fmu_paths)
    yield opener
    for c in opener.opened:
        c.close()
