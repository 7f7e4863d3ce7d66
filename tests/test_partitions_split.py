"""Split runs as real processes over Zenoh on loopback: byte-identical to one process.

Multi-rate topology (signal units, fast), crossings both ways, one delayed, events::

    left                                          right
    sine  (sinusoid, 1 ms)  -- rise: sine.y >= 0.5 (29 Hz event) --> tab.start (2 ms table)
    sine.y --------------------------------------------------------> late: tab.y + sine.y >= 1
    rise.raised ---------------------------------------------------> seen (29 Hz event)
    tab2.start (5 ms table) <--(delay)-- fall: tab.y[0] >= 0.5 (10 ms event)
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from link_testlib import ROOT, free_port, on_port, run_split

from cosim.cli import main
from cosim.recording import read_csv

P29 = 34_483_000


def topology(tmp: Path) -> Path:
    (tmp / "ramp.csv").write_text("t,a,b\n0,0,1\n0.2,1,0\n0.4,1,1\n")
    text = f"""
name: multirate
time: {{start: 0 s, stop: 0.6 s, step: 1 ms}}
units:
  sine: {{kind: sinusoid, period: 1 ms, parameters: {{omega: 4.0}}}}
  tab: {{kind: table, period: 2 ms, options: {{file: ramp.csv, start_input: true}}}}
  tab2: {{kind: table, period: 5 ms, options: {{file: ramp.csv, start_input: true}}}}
events:
  rise: {{when: "sine.y >= 0.5", period: {P29} ns}}
  fall: {{when: "tab.y[0] >= 0.5", period: 10 ms}}
  late: {{when: "tab.y[1] + sine.y >= 1.2", period: 3 ms, at: 0.1 s}}
  seen: {{when: "rise.raised >= 0.5", period: {P29} ns}}
connections:
  - rise.raised -> tab.start
  - {{src: fall.raised, dst: tab2.start, delay: true}}
partitions:
  left: [sine, rise, tab2]
  right: [tab, fall, late, seen]
record: {{period: 1 ms}}
"""
    path = tmp / "multirate.yaml"
    path.write_text(text)
    return path


def one_process(scenario: Path, folder: Path, *extra: str) -> Path:
    assert main(["run", str(scenario), "-q", "-o", str(folder), *extra]) == 0
    return folder / "timeseries.csv"


def test_multirate_split_is_byte_identical_and_events_cross_at_their_instant(tmp_path):
    base = topology(tmp_path)
    port = free_port()
    scenario = on_port(tmp_path, base, port)
    ref = one_process(base, tmp_path / "one")
    codes, outs = run_split(scenario, tmp_path / "split", ["left", "right"], timeout=90)
    assert codes == [0, 0], outs
    merged = tmp_path / "split" / "timeseries.csv"
    assert merged.read_bytes() == ref.read_bytes()

    rec = read_csv(ref)
    k = next(k for k in range(100) if math.sin(4.0 * k * P29 / 1e9) >= 0.5)
    t_k = k * P29 / 1e9
    raised = rec.signal("rise.raised")[:, 0]
    first = rec.time[np.argmax(raised > 0.5)]
    assert rec.signal("rise.at")[-1, 0] == t_k  # raised at the 29 Hz instant itself
    assert rec.signal("seen.at")[-1, 0] == t_k  # and read on the other side at that instant
    assert first == pytest.approx(math.ceil(t_k * 1000) / 1000, abs=1e-12)  # next 1 ms row
    # The 2 ms table on the other side started at the first of its instants >= t_k.
    start = math.ceil(t_k / 0.002) * 0.002
    moving = rec.time[np.argmax(rec.signal("tab.y")[:, 0] > 0)]
    assert moving == pytest.approx(start + 0.002, abs=1e-9)
    manifest = json.loads((tmp_path / "split" / "manifest.json").read_text())
    assert manifest["status"] == "completed"
    assert manifest["events"]["rise"] == t_k
    one = json.loads((tmp_path / "one" / "manifest.json").read_text())
    assert one["events"] == manifest["events"] and one["events"]["rise"] == t_k
    left = json.loads((tmp_path / "split" / "left" / "manifest.json").read_text())
    assert left["events"] == {"rise": t_k}  # each partition names the events it raised
    for part in ("left", "right"):
        m = json.loads((tmp_path / "split" / part / "manifest.json").read_text())
        assert m["status"] == "completed" and m["link"]["messages_sent"] > 0
        assert m["link"]["decode_errors"] == {}


@pytest.mark.slow
def test_pbvs_split_over_zenoh_is_byte_identical_to_one_process(tmp_path):
    base = ROOT / "scenarios" / "pbvs_split.yaml"
    scenario = on_port(tmp_path, base, free_port())
    ref = one_process(base, tmp_path / "one", "--stop", "0.3 s")
    codes, outs = run_split(
        scenario, tmp_path / "split", ["computer1", "computer2"], "--stop", "0.3 s"
    )
    assert codes == [0, 0], outs
    assert (tmp_path / "split" / "timeseries.csv").read_bytes() == ref.read_bytes()
    m = json.loads((tmp_path / "split" / "manifest.json").read_text())
    c1 = m["partitions_run"]["computer1"]
    # 9 camera instants in 0.3 s and the initial values propagated before the first step (the
    # camera starts with the robot's pose, the controller with the AKF's estimate): one request
    # + one sample per crossing unit per read
    assert m["status"] == "completed" and c1["messages_sent"] == 2 * 10
