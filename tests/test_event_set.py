"""`action: set`: an event changes a unit's parameter, or an unconnected input, from its
raising instant on; checked before the run with key paths; across partitions the same
numbers, byte for byte."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from link_testlib import free_port, on_port, run_split
from test_partitions_split import one_process, topology

from cosim.cli import main
from cosim.recording import read_csv

SCENARIO = """
name: event_set
time: {stop: 0.5 s, step: 10 ms}
units:
  ref: {kind: sinusoid, parameters: {omega: 3}}
  tab: {kind: table, options: {file: ramp.csv, start_input: true}}
  tab_wired: {kind: table, options: {file: ramp.csv, start_input: true}}
events:
  grow:
    at: 0.25 s
    action: set
    set: {ref.amplitude: 3, ref.offset: [0.5], tab.start: 1}
  go: {at: 0.25 s}
connections:
  - go.raised -> tab_wired.start
"""


def write(tmp: Path, text: str = SCENARIO) -> Path:
    (tmp / "ramp.csv").write_text("t,a\n0,0\n0.1,1\n")
    path = tmp / "s.yaml"
    path.write_text(text)
    return path


def test_a_parameter_and_an_input_change_at_the_event_instant(tmp_path):
    csv = one_process(write(tmp_path), tmp_path / "out")
    rec = read_csv(csv)
    t, y = rec.time, rec.signal("ref.y")[:, 0]
    before, after = t < 0.25 - 1e-9, t >= 0.25 - 1e-9
    tol = 1e-5  # the CSV's printed digits
    assert np.allclose(y[before], np.sin(3 * t[before]), rtol=0, atol=tol)  # amplitude 1
    assert np.allclose(y[after], 0.5 + 3 * np.sin(3 * t[after]), rtol=0, atol=tol)
    k = int(np.argmax(after))
    assert t[k] == 0.25 and y[k] == pytest.approx(0.5 + 3 * math.sin(0.75), abs=tol)
    # setting the unconnected `start` input does what a connection from the event does
    assert np.array_equal(rec.signal("tab.y"), rec.signal("tab_wired.y"))
    assert rec.signal("tab.y")[-1, 0] > 0
    m = json.loads((tmp_path / "out" / "manifest.json").read_text())
    assert m["status"] == "completed" and m["events"]["grow"] == 0.25


@pytest.mark.parametrize(
    ("change", "path", "text"),
    [
        ({"nosuch.amplitude": 1}, "events.grow.set.nosuch.amplitude", "unit.parameter or"),
        ({"ref.colour": 1}, "events.grow.set.ref.colour", "no parameter or input 'colour'"),
        ({"tab_wired.start": 1}, "events.grow.set.tab_wired.start", "is connected (from go"),
        ({"ref.amplitude": [1, 2]}, "events.grow.set.ref.amplitude", "1 or 1 values, got 2"),
        ({"stage.inertia": 2}, "events.grow.set.stage.inertia", "cannot change its parameters"),
    ],
)
def test_a_bad_set_is_refused_before_running_with_its_key_path(
    tmp_path, capsys, change, path, text
):
    data = yaml.safe_load(SCENARIO)
    data["units"]["stage"] = {"kind": "drive"}  # parameters, not tunable while running
    data["events"]["grow"]["set"] = change
    assert main(["validate", str(write(tmp_path, yaml.safe_dump(data)))]) == 1
    err = capsys.readouterr().err
    assert path in err and text in err, err


def test_set_and_action_must_go_together(tmp_path, capsys):
    data = yaml.safe_load(SCENARIO)
    data["events"]["grow"].pop("action")
    data["events"]["go"]["action"] = "set"
    assert main(["validate", str(write(tmp_path, yaml.safe_dump(data)))]) == 1
    err = capsys.readouterr().err
    assert "events.grow.action" in err and "events.go.set" in err, err


def test_an_event_on_one_computer_changes_a_parameter_on_the_other(tmp_path):
    data = yaml.safe_load(topology(tmp_path).read_text())
    data["units"]["amp"] = {"kind": "sinusoid", "period": "2 ms", "parameters": {"omega": 5}}
    data["events"]["boost"] = {
        "at": "0.2 s",
        "period": "2 ms",
        "action": "set",
        "set": {"amp.amplitude": 2},
    }
    data["partitions"]["left"].append("boost")
    data["partitions"]["right"].append("amp")
    base = tmp_path / "boost.yaml"
    base.write_text(yaml.safe_dump(data, sort_keys=False))
    ref = one_process(base, tmp_path / "one")
    rec = read_csv(ref)
    k = int(np.argmin(np.abs(rec.time - 0.2)))
    amp = rec.signal("amp.y")[:, 0]
    assert rec.time[k] == 0.2  # recorded every 1 ms; amp steps every 2 ms, boost too
    assert amp[k] == pytest.approx(2 * math.sin(1.0), abs=1e-5)  # at the raising instant
    assert amp[k - 2] == pytest.approx(math.sin(5 * 0.198), abs=1e-5)  # before it
    scenario = on_port(tmp_path, base, free_port())
    codes, outs = run_split(scenario, tmp_path / "split", ["left", "right"])
    assert codes == [0, 0], outs
    assert (tmp_path / "split" / "timeseries.csv").read_bytes() == ref.read_bytes()
