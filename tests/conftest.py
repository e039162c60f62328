"""Shared fixtures: the FMUs are built once per test session."""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from pathlib import Path

import pytest

from fmus.build import build_fmus
from orchestrator.component import Component


@pytest.fixture(scope="session")
def fmu_paths(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    return build_fmus(tmp_path_factory.mktemp("fmus"))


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
