"""A run that fails on the link says what happened: `peer_lost` (the peer is gone),
`link_timeout` (a value did not come while the peer was there), `link_error` (a protocol or
setup error). Each is raised by the link's own code (an Exchange whose peer never answers or
is lost, the strict wire decoder), inside a unit of a real run."""

from __future__ import annotations

import json
from collections.abc import Callable

import numpy as np
import pytest

from cosim.errors import LinkError, LinkTimeout
from cosim.links import wire
from cosim.links.exchange import Crossing, Exchange, PeerLost
from cosim.run import run_plan
from cosim.scenario.apply import plan_scenario
from cosim.unit import Port, Unit, UnitDescription

SCENARIO = """
name: link_states
time: {stop: 20 ms, step: 1 ms}
units:
  ref: {kind: sinusoid}
"""


class Reader(Unit):
    """Reads a remote unit's values through an Exchange at each step (as a proxy does)."""

    def __init__(self, read: Callable[[], object]):
        super().__init__("reader")
        self.read = read

    def describe(self) -> UnitDescription:
        return UnitDescription(outputs=(Port("y"),), kind="test")

    def setup(self, parameters, start_ns: int) -> None:
        pass

    def set_inputs(self, values) -> None:
        pass

    def do_step(self, t_ns: int, dt_ns: int) -> None:
        if t_ns >= 5_000_000:
            self.read()

    def get_outputs(self) -> dict[str, np.ndarray]:
        return {"y": np.zeros(1)}


def silent_peer(wait_s: float = 0.2) -> Exchange:
    """This partition reads `far` of partition `other`, whose answers never come."""
    crossing = Crossing("far", "other", [("y", 1)], ["here"])
    return Exchange("here", "run", [crossing], lambda key, data: None, wait_s)


def lost_peer() -> Exchange:
    ex = silent_peer(wait_s=60.0)
    ex.peer_lost("other", "its liveliness token went away")
    return ex


def garbage() -> None:
    wire.decode(b"AF\x01\x07" + bytes(20))  # kind 7 does not exist


CASES = [
    (lambda: silent_peer().fetch("far", 0), LinkTimeout, "link_timeout", "no value of far"),
    (lambda: lost_peer().fetch("far", 0), PeerLost, "peer_lost", "peer partition 'other' lost"),
    (garbage, wire.WireError, "link_error", "kind"),
]


@pytest.mark.parametrize(("read", "kind", "status", "text"), CASES)
def test_each_link_failure_is_labelled_with_its_cause(tmp_path, read, kind, status, text):
    path = tmp_path / "s.yaml"
    path.write_text(SCENARIO)
    plan = plan_scenario(path)
    plan.system.add(Reader(read), 1_000_000)
    with pytest.raises(kind):
        run_plan(plan, tmp_path / "out", progress=False)
    m = json.loads((tmp_path / "out" / "manifest.json").read_text())
    assert m["status"] == status and text in m["error"], m["error"]
    assert issubclass(kind, LinkError) and kind.final_state == status
