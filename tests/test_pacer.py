"""Real-time pacing: it waits for the wall clock, counts overruns, and changes no number."""

from __future__ import annotations

import time

import numpy as np

from cosim.execution import Execution
from cosim.observers.pacer import RealTimePacer
from cosim.observers.recorder import CsvRecorder
from cosim.system import SystemStructure
from tests.mock_units import MockUnit

MS = 1_000_000


def system(slow_s: float = 0.0) -> SystemStructure:
    def fn(t, u):
        if slow_s:
            time.sleep(slow_s)
        return {"y": np.array([np.sin(t)])}

    s = SystemStructure()
    s.add(MockUnit("u", fn=fn), MS)
    return s


def test_paced_run_follows_the_clock_and_gives_the_same_numbers(tmp_path):
    free, paced = tmp_path / "free.csv", tmp_path / "paced.csv"
    Execution(system(), 0, 100 * MS, [CsvRecorder(free, [("u", "y")], MS)]).run()
    pacer = RealTimePacer(1.0)
    t0 = time.perf_counter()
    Execution(system(), 0, 100 * MS, [CsvRecorder(paced, [("u", "y")], MS), pacer]).run()
    assert time.perf_counter() - t0 >= 0.1  # it waited for the wall clock (a lower bound)
    assert free.read_bytes() == paced.read_bytes()
    assert pacer.stats.instants == 101


def test_a_unit_slower_than_real_time_is_counted_as_overruns():
    pacer = RealTimePacer(1.0)
    Execution(system(slow_s=0.003), 0, 20 * MS, [pacer]).run()  # 3 ms of work per 1 ms step
    stats = pacer.stats.as_dict()
    assert stats["overruns"] >= 15 and stats["worst_lateness_s"] > 0.02
