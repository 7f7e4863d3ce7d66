"""A model that asks the whole run to end (cosim.unit.StopRequested): the instant is finished
as a stop instant, every unit is ended, the run ends `terminated` naming who, when and why;
a real error stays a UnitError."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from cosim.cli import main
from cosim.errors import UnitError
from cosim.execution import Execution
from cosim.observers.recorder import CsvRecorder
from cosim.recording import read_csv
from cosim.run import run_plan
from cosim.scenario.apply import plan_scenario
from cosim.system import Connection, SystemStructure
from cosim.unit import StopRequested
from tests.mock_units import MockUnit

MS = 1_000_000


class Stopping(MockUnit):
    """A mock unit whose model asks to end the run at the first step at or after `stop_at`."""

    def __init__(self, name: str, stop_at: float, at_ns=None, **kw):
        super().__init__(name, **kw)
        self.stop_at, self.at_ns = stop_at, at_ns

    def do_step(self, t_ns: int, dt_ns: int) -> None:
        super().do_step(t_ns, dt_ns)
        if t_ns / 1e9 >= self.stop_at - 1e-12:
            at = None if self.at_ns is None else self.at_ns(t_ns, dt_ns)
            raise StopRequested("model finished", at_ns=at)


def _time_plus_inputs(t, u):
    return {"y": np.array([t + sum(v[0] for v in u.values())])}


def chain(requester: str, at_ns=None):
    """src (feedthrough, 2 ms) -> plant (no feedthrough, 3 ms) -> ctrl (feedthrough, 1 ms).

    The requester asks to stop at its first step at or after 6 ms."""
    kinds = {
        "src": {"feedthrough": True},
        "plant": {"feedthrough": False, "inputs": {"u": 1}},
        "ctrl": {"feedthrough": True, "inputs": {"x": 1}},
    }
    units = {}
    for name, kw in kinds.items():
        cls = Stopping if name == requester else MockUnit
        extra = {"stop_at": 0.006, "at_ns": at_ns} if name == requester else {}
        units[name] = cls(name, fn=_time_plus_inputs, **kw, **extra)
    system = SystemStructure()
    for name, period in (("src", 2), ("plant", 3), ("ctrl", 1)):
        system.add(units[name], period * MS)
    system.connections += [
        Connection("src", "y", "plant", "u"),
        Connection("plant", "y", "ctrl", "x"),
    ]
    return system, units


def run_chain(tmp_path: Path, requester: str, at_ns=None):
    system, units = chain(requester, at_ns)
    csv = tmp_path / "rows.csv"
    rec = CsvRecorder(csv, [("src", "y"), ("plant", "y"), ("ctrl", "y")], 4 * MS)
    ex = Execution(system, 0, 20 * MS, [rec])
    ex.run()
    return ex, units, read_csv(csv)


def test_a_feedthrough_unit_ends_the_run_at_its_instant_and_the_instant_is_finished(tmp_path):
    ex, units, rec = run_chain(tmp_path, "src")
    stop = ex.terminated_by
    assert stop is not None
    assert (stop.unit, stop.t_ns, stop.reason) == ("src", 6 * MS, "model finished")
    assert stop.completed_ns == 8 * MS  # default: the step's end, t + dt
    # the instant 6 ms is finished as a stop: ctrl (feedthrough, after src) still steps at 6 ms;
    # the plant is due at 6 ms but never steps past the stop
    assert [t for t, _, _ in units["ctrl"].log][-1] == pytest.approx(0.006)
    assert [t for t, _, _ in units["plant"].log] == pytest.approx([0.0, 0.003])
    assert max(t for u in units.values() for t, _, _ in u.log) == pytest.approx(0.006)
    assert all(u.ended for u in units.values())
    # the last row is at 6 ms although 6 ms is off the 4 ms recording grid, and holds every
    # unit at 6 ms by the read rule: src at 6 ms, plant's state at 6 ms (its step 3->6 ms),
    # ctrl from that plant value at 6 ms
    assert list(rec.time) == pytest.approx([0.0, 0.004, 0.006])
    src, plant, ctrl = (rec.signal(f"{u}.y")[-1] for u in ("src", "plant", "ctrl"))
    assert src == pytest.approx(0.006)
    assert plant == pytest.approx(0.006 + 0.002)  # its step 3 -> 6 ms read src at 3 ms (2 ms)
    assert ctrl == pytest.approx(0.006 + plant)


def test_a_plant_asking_to_stop_mid_step_ends_the_run_at_its_instant(tmp_path):
    ex, units, rec = run_chain(tmp_path, "plant", at_ns=lambda t, dt: t + dt // 3)
    stop = ex.terminated_by
    assert stop is not None
    assert (stop.unit, stop.t_ns, stop.completed_ns) == ("plant", 6 * MS, 7 * MS)
    assert rec.time[-1] == pytest.approx(0.006)
    # every feedthrough unit due at 6 ms stepped before the plant (step order): the row holds
    # them at 6 ms, and the plant's value valid at 6 ms (its outputs after the step are later)
    assert rec.signal("ctrl.y")[-1] == pytest.approx(0.006 + rec.signal("plant.y")[-1])
    assert max(t for t, _, _ in units["ctrl"].log) == pytest.approx(0.006)
    assert all(u.ended for u in units.values())


def test_a_stop_outside_the_step_and_a_real_error_are_unit_errors(tmp_path):
    with pytest.raises(UnitError, match="outside its step"):
        run_chain(tmp_path, "plant", at_ns=lambda t, dt: t + 2 * dt)
    system, units = chain("none")
    units["ctrl"].fail_at = 0.005
    ex = Execution(system, 0, 20 * MS)
    with pytest.raises(UnitError, match="ctrl.*did not converge"):
        ex.run()
    assert ex.terminated_by is None and all(u.ended for u in units.values())


class StopsInStart(MockUnit):
    def start(self) -> None:
        raise StopRequested("too early")


def test_a_stop_requested_outside_do_step_is_a_failure():
    system = SystemStructure()
    system.add(StopsInStart("a"), MS)
    with pytest.raises(UnitError, match="StopRequested: too early"):
        Execution(system, 0, 5 * MS).run()


SCENARIO = """
name: stop_event
time: {stop: 2 s, step: 10 ms}
units:
  ref: {kind: sinusoid, parameters: {omega: 3}}
events:
  high:
    when: ref.y >= 0.5
    action: stop
metrics:
  early: {signal: ref.y, window: [0 s]}
  late: {signal: ref.y, window: [1.5 s]}
"""


def test_an_event_with_action_stop_terminates_the_run_at_its_instant(tmp_path, capsys):
    path = tmp_path / "s.yaml"
    path.write_text(SCENARIO)
    out = tmp_path / "out"
    assert main(["run", str(path), "-o", str(out), "-q"]) == 0  # a normal end
    m = json.loads((out / "manifest.json").read_text())
    t_k = next(k * 0.01 for k in range(200) if np.sin(3 * k * 0.01) >= 0.5)  # first grid instant
    printed = capsys.readouterr().out
    assert f"terminated at t = {t_k:g} s by high: event high (ref.y >= 0.5)" in printed
    assert f"simulated {t_k:g} s" in printed and "metric 'late' skipped" in printed
    assert m["status"] == "terminated"
    assert m["terminated_by"]["unit"] == "high"
    assert m["terminated_by"]["time_s"] == pytest.approx(t_k, abs=1e-12)
    assert "ref.y >= 0.5" in m["terminated_by"]["reason"]
    assert m["events"] == {"high": m["terminated_by"]["time_s"]}
    rec = read_csv(out / "timeseries.csv")
    assert rec.time[-1] == pytest.approx(t_k, abs=1e-12)
    assert list(rec.signal("high.raised")[-2:].ravel()) == [0, 1]
    assert m["analysis"]["status"] == "completed"  # analysed like a completed run
    metrics = json.loads((out / "metrics.json").read_text())
    assert "early" in json.dumps(metrics) and "late" not in json.dumps(metrics)
    assert any("late" in line and "early stop" in line for line in m["skipped"])


def test_an_unknown_event_action_is_refused_with_its_key_path(tmp_path, capsys):
    path = tmp_path / "s.yaml"
    path.write_text(SCENARIO.replace("action: stop", "action: halt"))
    assert main(["validate", str(path)]) == 1
    assert "events.high.action" in capsys.readouterr().err


def test_run_plan_returns_for_a_terminated_run(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(SCENARIO)
    result = run_plan(plan_scenario(path), tmp_path / "o", progress=False)
    assert result.csv.exists() and "early" in json.dumps(result.metrics)
