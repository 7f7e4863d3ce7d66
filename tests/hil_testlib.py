"""Shared pieces of the HIL tests: free loopback ports, bridge/ECU files, bounded waits.

Waits are on conditions; their timeout only bounds a hang (HANG_S), it is no performance
limit: a loaded machine may take long, a stuck one fails the test instead of the suite."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import yaml

from cosim.hil.launch import free_port

__all__ = ["free_port"]  # for the tests that pick loopback ports

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "scenarios" / "hil"
COMMAND, POSITION, STATUS = (
    "afp-cosim/hil/stage/command",
    "afp-cosim/hil/stage/position",
    "afp-cosim/hil/stage/status",
)


HANG_S = 120.0  # the bound on any wait in these tests: only a hang reaches it


def write_yaml(path: Path, data: dict[str, Any]) -> Path:
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def example(name: str, **changes: Any) -> dict[str, Any]:
    """An example file of scenarios/hil/ with top-level keys replaced."""
    data = yaml.safe_load((EXAMPLES / name).read_text())
    data.update(changes)
    return data


def wait_until(predicate, timeout: float, what: str, poll: float = 0.005):
    """Poll until predicate() is truthy; fail the test (AssertionError) after timeout."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")
        time.sleep(poll)
