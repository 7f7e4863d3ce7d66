"""The master's own logic: step instants, step order, sample-and-hold, loops and failures."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.algorithms.ordering import AlgebraicLoopError, step_order
from cosim.errors import UnitError
from cosim.execution import Execution
from cosim.observers.recorder import CsvRecorder
from cosim.recording import read_csv
from cosim.system import SystemStructure
from tests.mock_units import MockUnit

MS = 1_000_000
SLOW = 34_483_000  # 29 Hz, not a multiple of 1 ms


def test_multi_rate_instants_and_inputs():
    """
        clock (1 ms, feedthrough, y = t) ----> sensor (34.483 ms, feedthrough)
        plant (1 ms, no feedthrough, y = t + dt) --^

    The sensor steps exactly at k * 34.483 ms and sees, sample-and-hold, the clock's value of
    the last 1 ms instant <= t and the plant's value at its last time <= t (never the future).
    """
    clock = MockUnit("clock")
    plant = MockUnit("plant", feedthrough=False)
    sensor = MockUnit("sensor", inputs={"a": 1, "b": 1})
    system = SystemStructure()
    system.add(sensor, SLOW)
    system.add(clock, MS)
    system.add(plant, MS)
    system.connect("clock", "y", "sensor", "a")
    system.connect("plant", "y", "sensor", "b")
    Execution(system, 0, 200 * MS).run()

    times = [round(t * 1e9) for t, _, _ in sensor.log]
    assert times == [k * SLOW for k in range(6)]  # 0, 34.483, ..., 172.415 ms
    assert all(abs(dt - 0.034483) < 1e-15 for _, dt, _ in sensor.log)
    for t, _, u in sensor.log:
        last_ms = np.floor(t * 1000 + 1e-9) / 1000  # last 1 ms grid instant <= t
        assert u["a"][0] == pytest.approx(last_ms, abs=1e-12)
        assert u["b"][0] == pytest.approx(last_ms, abs=1e-12)
    # the clock (feedthrough) is also evaluated at the stop instant, the plant never steps past it
    assert len(clock.log) == 201 and len(plant.log) == 200
    assert clock.ended and plant.ended and sensor.ended


def test_gauss_seidel_controller_before_plant():
    """
        ctrl (feedthrough: u = 2 * x) ----> plant (no feedthrough: x(t+dt) = x(t) + u dt)
              ^---------------------------------'

    The loop is broken by the plant. At every instant the controller reads the plant's value
    at t, and the plant reads the controller's output computed at the same t (no extra delay).
    """
    state = {"x": 1.0}

    def plant_fn(t, u):
        state["x"] += u["u"][0] * 0.001 if t > 0 else 0.0
        return {"x": np.array([state["x"]])}

    ctrl = MockUnit("ctrl", inputs={"x": 1}, outputs={"u": 1}, fn=lambda t, u: {"u": 2 * u["x"]})
    plant = MockUnit("plant", inputs={"u": 1}, outputs={"x": 1}, fn=plant_fn, feedthrough=False)
    system = SystemStructure()
    system.add(plant, MS)
    system.add(ctrl, MS)
    system.connect("plant", "x", "ctrl", "x")
    system.connect("ctrl", "u", "plant", "u")
    assert step_order(system) == ["ctrl", "plant"]
    Execution(system, 0, 10 * MS).run()
    expected_x = 1.0
    assert len(ctrl.log) == len(plant.log) + 1  # the controller is evaluated at the stop too
    for (_, _, cu), (_, _, pu) in zip(ctrl.log, plant.log, strict=False):
        assert cu["x"][0] == expected_x  # controller saw x(t)
        assert pu["u"][0] == 2 * expected_x  # plant saw u(t) of the same instant
        expected_x += 2 * expected_x * 0.001
    assert ctrl.log[-1][2]["x"][0] == expected_x  # at the stop: x(t_stop)


def test_algebraic_loop_is_named_and_delay_breaks_it():
    a = MockUnit("a", inputs={"u": 1})
    b = MockUnit("b", inputs={"u": 1})
    c = MockUnit("c", inputs={"u": 1})
    system = SystemStructure()
    for unit in (a, b, c):
        system.add(unit, MS)
    system.connect("a", "y", "b", "u")
    system.connect("b", "y", "c", "u")
    system.connect("c", "y", "a", "u")
    with pytest.raises(AlgebraicLoopError) as err:
        step_order(system)
    assert set(err.value.loop) == {"a", "b", "c"}
    assert "a" in str(err.value) and "delay" in str(err.value)
    system.connections[-1] = type(system.connections[-1])("c", "y", "a", "u", delay=True)
    assert step_order(system) == ["a", "b", "c"]


def test_delay_connection_reads_previous_instant():
    src = MockUnit("src")  # y = t
    dst = MockUnit("dst", inputs={"u": 1})
    system = SystemStructure()
    system.add(src, MS)
    system.add(dst, MS)
    system.connect("src", "y", "dst", "u", delay=True)
    Execution(system, 0, 5 * MS).run()
    seen = [u["u"][0] for _, _, u in dst.log]
    assert seen == pytest.approx([0.0, 0.0, 0.001, 0.002, 0.003, 0.004])  # 5 ms: the stop


def test_failing_unit_stops_run_and_keeps_the_record(tmp_path):
    ok = MockUnit("ok")
    bad = MockUnit("robot", inputs={"u": 1}, feedthrough=False, fail_at=0.0075)
    system = SystemStructure()
    system.add(ok, MS)
    system.add(bad, MS)
    system.connect("ok", "y", "robot", "u")
    csv = tmp_path / "ts.csv"
    recorder = CsvRecorder(csv, [("ok", "y"), ("robot", "y")], MS)
    with pytest.raises(UnitError) as err:
        Execution(system, 0, 20 * MS, [recorder]).run()
    assert err.value.unit == "robot"
    assert err.value.time_s == pytest.approx(0.008)
    assert "solver did not converge" in str(err.value)
    assert ok.ended and bad.ended  # every unit ended after the failure
    rec = read_csv(csv)
    assert rec.time.tolist() == pytest.approx([k * 0.001 for k in range(8)])
    assert rec.signal("ok.y")[:, 0] == pytest.approx(rec.time)


def test_size_mismatch_and_unknown_port_are_rejected():
    system = SystemStructure()
    system.add(MockUnit("a", outputs={"y": 3}), MS)
    system.add(MockUnit("b", inputs={"u": 2}), MS)
    with pytest.raises(ValueError, match="size mismatch"):
        system.connect("a", "y", "b", "u")
    with pytest.raises(ValueError, match="no input named 'v'"):
        system.connect("a", "y", "b", "v")


def test_recorder_is_bit_exact_and_deterministic(tmp_path):
    def run(path):
        f = lambda t, u: {"y": np.array([np.sin(1e3 * t) / 3.0, np.exp(t) * 1e-300])}  # noqa: E731
        system = SystemStructure()
        system.add(MockUnit("u", outputs={"y": 2}, fn=f), MS)
        Execution(system, 0, 50 * MS, [CsvRecorder(path, [("u", "y")], MS)]).run()
        return path.read_bytes()

    first = run(tmp_path / "a.csv")
    assert first == run(tmp_path / "b.csv")
    rec = read_csv(tmp_path / "a.csv")
    y = rec.signal("u.y")[:, 0]
    assert np.array_equal(y, np.sin(1e3 * rec.time) / 3.0)  # round trip is exact
    assert rec.time[-1] == 0.05 and y[-1] == np.sin(1e3 * 0.05) / 3.0  # the value AT the stop
