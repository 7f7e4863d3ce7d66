"""The stage in hardware: scenarios/hil_stage.yaml (drive behind the bus, launched as hub +
bridge + ECU processes) against scenarios/hil_stage_sim.yaml (the same drive in-process).

    master: reference -> stage(hil_drive) --zenoh--> bridge --CAN hub--> ecu-sim (lockstep)
    master: reference -> stage(drive)                                     (all simulated)
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from cosim.recording import read_csv
from cosim.run import run_plan
from cosim.scenario.apply import plan_scenario
from cosim.time import parse_duration

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"


def run(name: str, folder: Path, stop: str, realtime: float | None = None):
    plan = plan_scenario(SCENARIOS / name)
    return run_plan(plan, folder, progress=False, stop_ns=parse_duration(stop), realtime=realtime)


def test_lockstep_hil_run_equals_the_all_simulated_run(tmp_path):
    """Tolerance 2e-7 rad: the command and the measured angle are each rounded to 0.1 urad on
    the bus; nothing else differs (same steps, same PID, same exact integration)."""
    hil = read_csv(run("hil_stage.yaml", tmp_path / "hil", "0.6 s").csv)
    sim = read_csv(run("hil_stage_sim.yaml", tmp_path / "sim", "0.6 s").csv)
    assert len(hil) == len(sim) == 601
    q_hil, q_sim = hil.signal("stage.q"), sim.signal("stage.q")
    assert np.max(np.abs(q_sim)) > 0.3  # the stage moves: this compares tracking
    assert np.max(np.abs(q_hil - q_sim)) <= 2e-7


def test_the_bridge_statistics_of_a_hil_run_are_in_its_manifest(tmp_path):
    result = run("hil_stage.yaml", tmp_path / "hil", "0.2 s")
    manifest = json.loads((result.folder / "manifest.json").read_text())
    stats = manifest["units"]["stage"]["statistics"]
    steps = manifest["steps"]["stage"]  # one command per step, one feedback frame per command
    assert steps == 200
    routes, can = stats["routes"], stats["can"]
    assert routes["stage_command"]["forwarded"] == steps  # every command reached the bus
    assert routes["stage_command"]["frames"] >= steps
    assert routes["stage_position"]["forwarded"] >= steps
    assert can["frames_sent"] >= steps and can["frames_received"] >= steps
    # bytes: 8-byte command and feedback frames, plus the 8-byte heartbeats each way
    assert can["bytes_sent"] == 8 * can["frames_sent"]
    assert can["bytes_received"] == 8 * can["frames_received"]
    assert can["bus_errors"] == 0 and can["unknown_id"] == 0
    for route in routes.values():
        assert route["rejected"] == {} and route["gaps"] == 0  # crc, counter, dlc: none
        assert route["crc_failures"] == 0
        assert route["stale_events"] == 0 and route["safe_sent"] == 0
    assert stats["heartbeat"]["received"] >= 1 and stats["heartbeat"]["lost_events"] == 0


def test_realtime_hil_run_reports_overruns(tmp_path):
    result = run("hil_stage.yaml", tmp_path / "rt", "0.3 s", realtime=1.0)
    assert result.overruns is not None
    assert result.overruns["instants"] > 0 and "overruns" in result.overruns
    q = read_csv(result.csv).signal("stage.q")
    assert np.all(np.isfinite(q)) and np.max(np.abs(q)) > 0.1
