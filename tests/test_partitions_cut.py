"""The partition cut, in-process: every partition's master runs the global schedule, proxies
fetch on demand, and every unit sees exactly the inputs it sees in one process.

Topology (periods in ms; F = feedthrough, P = no feedthrough, (d) = delay)::

    part a                           part b
    src   F 1    --------------->    ctl  F 34.483 --(d)--> back F 5 ---> src2 P 2 (in a)
    plant P 1  <-- ctl ----------    ctl
    plant      ----------------->    obs  F 3
    src2  P 2  ----------------->    obs

Crossings in both directions, a feedthrough crossing at the same instant (src -> ctl), a
delayed one (ctl -> back), plants read across at their own rate, and non-commensurate periods.
"""

from __future__ import annotations

import threading

import numpy as np
from mock_units import MockUnit

from cosim.execution import Execution
from cosim.links.exchange import Exchange
from cosim.links.loopback import LoopbackBus
from cosim.links.partition import crossings, cut
from cosim.scenario.partitions import Layout, LinkConfig
from cosim.system import SystemStructure

MS = 1_000_000


def _sum(u: dict) -> float:
    return float(sum(float(np.sum(v)) for v in u.values()))


def build() -> SystemStructure:
    s = SystemStructure()

    def fn(k: float):
        return lambda t, u: {"y": np.array([np.sin(k * t) + 0.5 * _sum(u), k * t])}

    s.add(MockUnit("src", outputs={"y": 2}, fn=fn(3.0)), 1 * MS)
    s.add(MockUnit("ctl", inputs={"a": 2, "b": 2}, outputs={"y": 2}, fn=fn(1.5)), 34_483_000)
    s.add(MockUnit("back", inputs={"c": 2}, outputs={"y": 2}, fn=fn(0.7)), 5 * MS)
    s.add(MockUnit("obs", inputs={"p": 2, "q": 2}, outputs={"y": 2}, fn=fn(0.3)), 3 * MS)
    plant = MockUnit("plant", inputs={"u": 2}, outputs={"y": 2}, fn=fn(2.0), feedthrough=False)
    s.add(plant, 1 * MS)
    src2 = MockUnit("src2", inputs={"w": 2}, outputs={"y": 2}, fn=fn(5.0), feedthrough=False)
    s.add(src2, 2 * MS)
    s.connect("src", "y", "ctl", "a")
    s.connect("plant", "y", "ctl", "b")
    s.connect("ctl", "y", "plant", "u")
    s.connect("ctl", "y", "back", "c", delay=True)
    s.connect("back", "y", "src2", "w")
    s.connect("plant", "y", "obs", "p")
    s.connect("src2", "y", "obs", "q")
    return s


OWNER = {"src": "a", "plant": "a", "src2": "a", "ctl": "b", "back": "b", "obs": "b"}


class Capture:
    """Observer keeping every value of the given units at every instant."""

    def __init__(self, units):
        self.units = units
        self.rows: list = []

    def start(self, execution):
        pass

    def observe(self, t, execution):
        self.rows.append((t, [execution.value(u, "y").tolist() for u in self.units]))

    def finish(self, execution, error):
        pass


def inputs_seen(system: SystemStructure, units) -> dict:
    return {
        u: [(t, dt, {k: v.tolist() for k, v in i.items()}) for t, dt, i in system.units[u].unit.log]
        for u in units
    }


def test_split_in_threads_gives_the_same_inputs_and_values_as_one_process():
    stop = 300 * MS
    ref = build()
    cap = Capture(list(OWNER))
    Execution(ref, 0, stop, [cap]).run()

    whole = build()
    layout = Layout(
        {"a": ["src", "plant", "src2"], "b": ["ctl", "back", "obs"]}, OWNER, LinkConfig(), base=None
    )  # type: ignore[arg-type]
    xs = crossings(whole, OWNER)
    bus = LoopbackBus()
    runs, caps, errors, exchanges = {}, {}, [], {}
    for part in ("a", "b"):
        ex = exchanges[part] = Exchange(part, "test", xs, send=lambda k, d: None, wait_s=20)
        bus.attach(ex)
        local = cut(whole, layout, part, ex)
        caps[part] = Capture([u for u in OWNER if OWNER[u] == part])
        runs[part] = Execution(local, 0, stop, [caps[part]])

    def go(part):
        try:
            runs[part].run()
        except Exception as e:  # reported below
            errors.append(e)

    threads = [threading.Thread(target=go, args=(p,)) for p in runs]
    try:
        for t in threads:
            t.start()
        for t in threads:
            t.join(timeout=60)
    finally:
        bus.close()
    assert not errors and not any(t.is_alive() for t in threads)
    for part, c in caps.items():
        names = c.units
        idx = [list(OWNER).index(u) for u in names]
        expected = [(t, [vals[i] for i in idx]) for t, vals in cap.rows]
        assert c.rows == expected, part
    assert inputs_seen(whole, OWNER) == inputs_seen(ref, OWNER)
    # Only values that are read cross: the 1 ms plant is read by a 3 ms and a 29 Hz unit.
    plant_steps = len(whole.units["plant"].unit.log)
    samples = len(exchanges["b"].stats.by_unit["plant"])
    assert plant_steps == 300 and 100 <= samples <= 115
    assert exchanges["a"].decoder.rejected == exchanges["b"].decoder.rejected == 0


def test_crossings_name_ports_and_readers():
    xs = {x.unit: x for x in crossings(build(), OWNER)}
    assert set(xs) == {"src", "plant", "src2", "ctl", "back"}
    assert xs["plant"].readers == ["b"] and xs["ctl"].readers == ["a"]
    assert xs["ctl"].ports == [("y", 2)] and xs["back"].owner == "b"
