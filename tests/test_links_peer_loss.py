"""Peer loss: a partition killed (kill -9) or hung (SIGSTOP) mid-run. The other side stops
by itself (liveliness: a closed connection at once, a hung one after its 1 s lease), keeps a
readable CSV and writes `status: peer_lost` naming the lost partition and the last common
instant. Waits are bounded and every child is killed, whatever happens."""

from __future__ import annotations

import json
import os
import signal
import time

from link_testlib import cosim, finish, free_port, on_port
from test_partitions_split import topology

from cosim.recording import read_csv


def _wait_running(folder, parts, procs, timeout=60.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        # a run writes into <folder>.partial/ until it ends (cosim.results_folder)
        if all((folder / f"{p}.partial" / "timeseries.csv").exists() for p in parts):
            time.sleep(1.0)  # well into the run
            return
        assert all(p.poll() is None for p in procs), [p.communicate()[0] for p in procs]
        time.sleep(0.1)
    raise AssertionError("the partitions did not start")


def _start(tmp_path):
    scenario = on_port(tmp_path, topology(tmp_path), free_port())
    folder = tmp_path / "split"
    args = ("--stop", "120 s", "--realtime", "-q", "-o", str(folder))
    left = cosim("run", str(scenario), "--part", "left", *args)
    right = cosim("run", str(scenario), "--part", "right", *args)
    return folder, left, right


def _lost(folder, part, peer) -> dict:
    manifest = json.loads((folder / part / "manifest.json").read_text())
    assert manifest["status"] == "peer_lost", manifest.get("error")
    lost = manifest["peer_lost"]
    assert lost["partition"] == peer
    assert 0 < lost["last_common_s"] < 120
    rec = read_csv(folder / part / "timeseries.csv")  # readable, ends near the common instant
    assert len(rec) > 100 and rec.time[-1] >= lost["last_common_s"] - 0.1
    return manifest


def test_killed_peer_stops_the_other_side(tmp_path):
    folder, left, right = _start(tmp_path)
    try:
        _wait_running(folder, ["left", "right"], [left, right])
        os.kill(right.pid, signal.SIGKILL)
        killed = time.monotonic()
        (out,) = finish([left], timeout=30)
        detected = time.monotonic() - killed
    finally:
        finish([left, right], timeout=5)
    assert left.returncode == 1, out
    m = _lost(folder, "left", "right")
    assert "liveliness" in m["peer_lost"]["how"]
    print(f"kill -9: left stopped {detected:.2f} s after the kill")
    # the killed side could not swap its folder in: its rows stay readable in right.partial/
    read_csv(folder / "right.partial" / "timeseries.csv")


def test_hung_peer_is_lost_after_its_lease_and_both_sides_stop(tmp_path):
    folder, left, right = _start(tmp_path)
    try:
        _wait_running(folder, ["left", "right"], [left, right])
        os.kill(right.pid, signal.SIGSTOP)
        stopped = time.monotonic()
        (out,) = finish([left], timeout=30)
        detected = time.monotonic() - stopped
        os.kill(right.pid, signal.SIGCONT)  # it wakes up alone and must stop too
        (out_right,) = finish([right], timeout=30)
    finally:
        finish([left, right], timeout=5)
    assert left.returncode == 1, out
    _lost(folder, "left", "right")
    assert right.returncode == 1, out_right
    _lost(folder, "right", "left")
    print(f"SIGSTOP: left stopped {detected:.2f} s after the stop")
