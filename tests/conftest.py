"""Shared fixtures."""

from __future__ import annotations

import os

import pytest
from fmu_testlib import step_functions
from hypothesis import settings

from fmus.build import build_fmu

# Generated inputs: no per-example wall-clock deadline (a loaded machine is not a failure), and
# under CI the same examples on every run (a red CI run is then reproducible, not luck); on a
# developer's machine hypothesis keeps exploring new examples and remembers failing ones.
settings.register_profile("dev", deadline=None)
settings.register_profile("ci", deadline=None, derandomize=True, database=None)
settings.load_profile("ci" if os.environ.get("CI") else "dev")


@pytest.fixture(scope="session")
def built():
    """(name, version) -> (StepFunction, path) of the test controller and every registry
    controller, built once per test run through the default FMU cache."""
    steps = step_functions()
    cache: dict = {}

    def get(name: str, version: int):
        if (name, version) not in cache:
            step = steps[name]()
            cache[name, version] = (step, build_fmu(step, version))
        return cache[name, version]

    return get
