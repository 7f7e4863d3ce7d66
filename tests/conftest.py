"""Shared fixtures."""

from __future__ import annotations

import pytest
from fmu_testlib import step_functions

from fmus.build import build_fmu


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
