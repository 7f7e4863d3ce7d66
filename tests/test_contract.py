"""The contract at the bottom of cosim: one exception tree, one port-naming helper, and the
setup time kept out of the real-time factor."""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import time

import pytest

from cosim.errors import CosimError
from cosim.execution import Execution
from cosim.portnames import element_names, group_names, split_name
from cosim.system import SystemStructure
from tests.mock_units import MockUnit

TOOLKIT = ("afp_cell", "cosim", "controllers", "plant_exudyn", "fmus", "planning")


def toolkit_modules():
    """Every module of every package of the toolkit (errors raised by plants, controllers and
    the planner reach the CLI too, so they belong to the same tree)."""
    for package in TOOLKIT:
        root = importlib.import_module(package)
        yield root
        for info in pkgutil.walk_packages(root.__path__, f"{package}."):
            try:
                yield importlib.import_module(info.name)
            except ImportError:  # an optional extra not installed here
                continue


def test_every_error_the_toolkit_defines_derives_from_cosim_error():
    outside = []
    for module in toolkit_modules():
        for name, cls in inspect.getmembers(module, inspect.isclass):
            if cls.__module__ != module.__name__ or not issubclass(cls, Exception):
                continue
            if issubclass(cls, Warning):  # warnings are not errors
                continue
            if not issubclass(cls, CosimError):
                outside.append(f"{module.__name__}.{name}")
            if issubclass(cls, KeyError):  # a typo must not look like a missing dict key
                outside.append(f"{module.__name__}.{name} (a KeyError)")
    assert outside == []


def test_structured_names_are_written_and_parsed_in_one_place():
    names = ["time", *element_names("robot.q", 3), "t", *element_names("tau", 2)]
    assert names == ["time", "robot.q[1]", "robot.q[2]", "robot.q[3]", "t", "tau[1]", "tau[2]"]
    assert group_names(names) == [("time", 1), ("robot.q", 3), ("t", 1), ("tau", 2)]
    assert split_name("a[1, 2]") == ("a", (1, 2)) and split_name("y") == ("y", ())
    with pytest.raises(ValueError, match="start at"):
        group_names(["q[2]", "q[3]"])
    with pytest.raises(ValueError, match="repeated"):
        group_names(["q", "q"])


def test_the_setup_time_is_kept_out_of_the_simulation_time():
    """A unit whose setup takes 0.2 s (an FMU build): the stepping's wall time excludes it."""

    class SlowSetup(MockUnit):
        def setup(self, parameters, start_ns):
            time.sleep(0.2)
            super().setup(parameters, start_ns)

    system = SystemStructure()
    system.add(SlowSetup("fmu"), 1_000_000)
    execution = Execution(system, 0, 50_000_000)
    t0 = time.perf_counter()
    execution.run()
    total = time.perf_counter() - t0
    assert execution.setup_wall_s >= 0.2
    assert 0 < execution.run_wall_s <= total - execution.setup_wall_s
