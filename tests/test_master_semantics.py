"""The master's semantics at the edges of a run: the stop instant, initialisation, the stop
rule, whole-system state and failures that are not a unit's."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from cosim.errors import ObserverError, UnitError, WiringError
from cosim.execution import Execution
from cosim.observers.recorder import CsvRecorder
from cosim.recording import read_csv
from cosim.system import SystemStructure
from tests.mock_units import MockUnit

MS = 1_000_000


class Accumulator(MockUnit):
    """A stateful feedthrough controller: y(t_k) = sum of its inputs at t_0 .. t_k."""

    def __init__(self, name: str):
        super().__init__(name, inputs={"u": 1}, outputs={"y": 1})
        self.total = 0.0

    def do_step(self, t_ns: int, dt_ns: int) -> None:
        self.log.append((t_ns / 1e9, dt_ns / 1e9, {"u": self._u["u"].copy()}))
        self.total += float(self._u["u"][0])
        self._y = {"y": np.array([self.total])}


def loop_system() -> tuple[SystemStructure, dict[str, MockUnit]]:
    """
    source (1 ms, y = sin(100 t)) --> ctrl (1 ms, accumulates) --> plant (2 ms, no
    feedthrough, y(t + dt) = u(t) + t + dt)
    """
    src = MockUnit("source", fn=lambda t, u: {"y": np.array([np.sin(100.0 * t)])})
    ctrl = Accumulator("ctrl")
    plant = MockUnit(
        "plant",
        inputs={"u": 1},
        feedthrough=False,
        fn=lambda t, u: {"y": np.array([u["u"][0] + t])},
    )
    system = SystemStructure()
    for unit, period in ((plant, 2 * MS), (ctrl, MS), (src, MS)):
        system.add(unit, period)
    system.connect("source", "y", "ctrl", "u")
    system.connect("ctrl", "y", "plant", "u")
    return system, {"source": src, "ctrl": ctrl, "plant": plant}


SIGNALS = [("source", "y"), ("ctrl", "y"), ("plant", "y")]


def run_to(tmp_path, stop_ms: int):
    system, units = loop_system()
    path = tmp_path / f"run_{stop_ms}.csv"
    Execution(system, 0, stop_ms * MS, [CsvRecorder(path, SIGNALS, MS)]).run()
    return read_csv(path), units


def test_row_at_the_stop_holds_every_unit_at_the_stop_time(tmp_path):
    """The last row of a 10 ms run equals the 10 ms row of a 20 ms run, for a source, a
    stateful controller and a plant: every value is the one valid at the row's time."""
    short, units = run_to(tmp_path, 10)
    long, _ = run_to(tmp_path, 20)
    assert short.time[-1] == 0.01
    k = int(np.flatnonzero(np.isclose(long.time, 0.01))[0])
    for name in ("source.y", "ctrl.y", "plant.y"):
        assert short.signal(name)[-1, 0] == long.signal(name)[k, 0], name
    assert short.signal("source.y")[-1, 0] == np.sin(100.0 * 0.01)
    ctrl_inputs = [u["u"][0] for _, _, u in units["ctrl"].log]
    assert short.signal("ctrl.y")[-1, 0] == sum(ctrl_inputs)  # it saw the source at 10 ms
    assert units["ctrl"].log[-1][0] == 0.01
    assert units["plant"].log[-1][0] == 0.008  # the plant's last step ends AT the stop


def test_initial_values_propagate_before_start_in_dependency_order():
    """
        source (y = 5 + t) --> ctrl (feedthrough) --> sink (feedthrough)
        plant (no feedthrough, y = 7 at start) --^

    Before any step, start() of each unit sees its connected inputs at the start time: the
    source's value, the plant's initial output, the controller's output after its start (the
    mock computes it from the inputs it started with, as an FMU does in initialisation mode);
    the plant, started last, gets the controller's start-time output too.
    """
    src = MockUnit("source", fn=lambda t, u: {"y": np.array([5.0 + t])})
    plant = MockUnit("plant", inputs={"u": 1}, feedthrough=False, fn=lambda t, u: {"y": [7.0]})
    ctrl = MockUnit("ctrl", inputs={"a": 1, "b": 1}, fn=lambda t, u: {"y": u["a"] + 10 * u["b"]})
    sink = MockUnit("sink", inputs={"u": 1})
    system = SystemStructure()
    for unit in (sink, plant, ctrl, src):  # scenario order is not the dependency order
        system.add(unit, MS)
    system.connect("source", "y", "ctrl", "a")
    system.connect("plant", "y", "ctrl", "b")
    system.connect("ctrl", "y", "sink", "u")
    system.connect("ctrl", "y", "plant", "u")
    Execution(system, 2 * MS, 3 * MS).run()
    assert ctrl.started_with is not None and sink.started_with is not None
    assert ctrl.started_with["a"][0] == 5.002 and ctrl.started_with["b"][0] == 7.0
    assert plant.started_with is not None
    assert sink.started_with["u"][0] == 5.002 + 70.0
    assert sink.log[0][2]["u"][0] == 5.002 + 70.0  # the first step agrees with the start
    assert plant.started_with["u"][0] == plant.log[0][2]["u"][0] == 5.002 + 70.0


def test_a_plant_whose_period_does_not_divide_the_run_ends_its_last_step_at_the_stop(tmp_path):
    """robot (3 ms, no feedthrough) over 10 ms: steps at 0, 3, 6 ms and a 1 ms step at 9 ms,
    never past the stop; the last row holds its value at 10 ms."""
    robot = MockUnit("robot", feedthrough=False)  # y = t + dt after a step
    sensor = MockUnit("sensor")  # feedthrough, 3 ms: holds its value of 9 ms at the stop
    system = SystemStructure()
    system.add(robot, 3 * MS)
    system.add(sensor, 3 * MS)
    path = tmp_path / "ts.csv"
    Execution(system, 0, 10 * MS, [CsvRecorder(path, [("robot", "y"), ("sensor", "y")], MS)]).run()
    assert [(round(t * 1e3), round(dt * 1e3)) for t, dt, _ in robot.log] == [
        (0, 3),
        (3, 3),
        (6, 3),
        (9, 1),
    ]
    rec = read_csv(path)
    assert rec.time[-1] == 0.01 and rec.signal("robot.y")[-1, 0] == pytest.approx(0.01, abs=1e-15)
    assert rec.signal("sensor.y")[-1, 0] == 0.009


def test_a_fixed_step_plant_that_cannot_land_on_the_stop_is_refused():
    class FixedStep(MockUnit):
        def describe(self):
            return replace(super().describe(), fixed_step=True)

    system = SystemStructure()
    system.add(FixedStep("robot", feedthrough=False), 3 * MS)
    system.add(MockUnit("sensor"), 3 * MS)  # feedthrough: holds its last value, allowed
    with pytest.raises(WiringError) as err:
        Execution(system, 0, 10 * MS)
    message = str(err.value)
    assert "'robot'" in message and "3 ms" in message and "9 ms, 12 ms" in message
    assert "sensor" not in message
    Execution(system, 0, 9 * MS).run()


def test_an_observer_failure_is_not_blamed_on_a_unit():
    class Broken:
        name = "plotter"

        def start(self, execution):
            pass

        def observe(self, t_ns, execution):
            if t_ns >= 5 * MS:
                raise OSError(28, "No space left on device")

        def finish(self, execution, error):
            pass

    system = SystemStructure()
    robot = MockUnit("robot", feedthrough=False)
    system.add(robot, MS)
    with pytest.raises(ObserverError) as err:
        Execution(system, 0, 20 * MS, [Broken()]).run()
    assert not isinstance(err.value, UnitError)
    assert err.value.observer == "plotter" and err.value.time_s == 0.005
    assert "robot" not in str(err.value) and "No space left" in str(err.value)
    assert robot.ended


def test_whole_system_save_and_restore_replays_the_same_values():
    class StatefulMock(MockUnit):
        supports_state = True

        def save_state(self):
            return {k: v.copy() for k, v in self._y.items()}, list(self.log)

        def restore_state(self, state):
            self._y = {k: v.copy() for k, v in state[0].items()}
            self.log = list(state[1])

    def integrate(t, u):
        return {"y": np.array([u["u"][0] * t])}

    src = StatefulMock("src", fn=lambda t, u: {"y": np.array([np.cos(50 * t)])})
    plant = StatefulMock("plant", inputs={"u": 1}, feedthrough=False, fn=integrate)
    system = SystemStructure()
    system.add(src, MS)
    system.add(plant, MS)
    system.connect("src", "y", "plant", "u")
    execution = Execution(system, 0, 10 * MS)
    execution.start()
    execution.advance_to(4 * MS)
    snapshot = execution.save_state()
    execution.advance_to(8 * MS)
    first = execution.value("plant", "y").copy()
    execution.restore_state(snapshot)
    execution.advance_to(8 * MS)
    assert execution.value("plant", "y")[0] == first[0]
    execution.advance_to(10 * MS)
    execution.close()
    assert plant.ended


def partition_parts():
    """
    computer 1                     |  computer 2 (behind the queue)
    ref (1 ms) --> ctrl (1 ms) ----+--> arm (1 ms, no feedthrough) --> y
                    ^--------------+------ arm.y
                    ^--------------+------ cart.y  <-- cart (2 ms, no feedthrough)
    """
    ref = MockUnit("ref", fn=lambda t, u: {"y": np.array([np.sin(30 * t)])})
    ctrl = MockUnit(
        "ctrl",
        inputs={"r": 1, "y": 1, "c": 1},
        fn=lambda t, u: {"u": np.array([5.0 * (u["r"][0] - u["y"][0]) - u["c"][0]])},
        outputs={"u": 1},
    )
    state = {"arm": 0.0, "cart": 0.0}

    def arm(t, u):
        state["arm"] += 0.001 * u["u"][0] if t > 0 else 0.0
        return {"y": np.array([state["arm"]])}

    def cart(t, u):
        state["cart"] += 0.002 * u["u"][0] if t > 0 else 0.0
        return {"y": np.array([state["cart"]])}

    arm_u = MockUnit("arm", inputs={"u": 1}, fn=arm, feedthrough=False)
    cart_u = MockUnit("cart", inputs={"u": 1}, fn=cart, feedthrough=False)
    return ref, ctrl, arm_u, cart_u


def test_half_a_system_behind_a_queue_gives_the_same_numbers():
    from tests.queue_partition import QueuePartition

    ref, ctrl, arm, cart = partition_parts()
    whole = SystemStructure()
    for unit, period in ((ref, MS), (ctrl, MS), (arm, MS), (cart, 2 * MS)):
        whole.add(unit, period)
    whole.connect("ref", "y", "ctrl", "r")
    whole.connect("arm", "y", "ctrl", "y")
    whole.connect("cart", "y", "ctrl", "c")
    whole.connect("ctrl", "u", "arm", "u")
    whole.connect("ctrl", "u", "cart", "u")
    Execution(whole, 0, 40 * MS).run()
    expected = [u for _, _, u in ctrl.log]

    ref, ctrl, arm, cart = partition_parts()
    remote = SystemStructure()
    remote.add(arm, MS)
    remote.add(cart, 2 * MS)
    proxy = QueuePartition(
        "computer2",
        remote,
        inputs={"u": [("arm", "u"), ("cart", "u")]},
        outputs={"arm_y": ("arm", "y"), "cart_y": ("cart", "y")},
    )
    local = SystemStructure()
    local.add(ref, MS)
    local.add(ctrl, MS)
    local.add(proxy, MS)  # lockstep at the link period
    local.connect("ref", "y", "ctrl", "r")
    local.connect("computer2", "arm_y", "ctrl", "y")
    local.connect("computer2", "cart_y", "ctrl", "c")
    local.connect("ctrl", "u", "computer2", "u")
    Execution(local, 0, 40 * MS).run()
    seen = [u for _, _, u in ctrl.log]
    assert len(seen) == len(expected) == 41
    for a, b in zip(seen, expected, strict=True):
        assert {k: v.tolist() for k, v in a.items()} == {k: v.tolist() for k, v in b.items()}
    assert arm.ended and cart.ended and proxy.messages > 80
