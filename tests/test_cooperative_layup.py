"""The cooperative layup (scenarios/cooperative_layup.yaml) measured from the two plants.

A shortened variant (faster approach, branch 1 in 1 s, pivot in 0.5 s; the branch-2 plan
unchanged) runs once in one process to the end of the branch-2 motion, and once split over
Zenoh up to just after the trigger::

    computer1: lead, serial_ctrl, serial, camera, akf_serial, akf_platform, trigger
         trigger.raised ----------------------------> follow.start (computer2)
         akf_platform.pose/rate --------------------> ctrl (computer2)
    computer2: follow, ctrl, transformer, parallel
         parallel.pose -----------------------------> camera.platform_true (computer1)
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from camera_noise import static_variance
from link_testlib import ROOT, free_port, on_port, run_split

from afp_cell.rss_geometry import CRANK_LIMIT
from controllers.akf import S_DIAG
from cosim.cli import main
from cosim.metrics import compute_metric
from cosim.recording import read_csv
from cosim.scenario.apply import plan_scenario
from planning.cell_check import holding_torques, roller_contact, stand_off_error
from planning.cooperative import CELL_BASE
from planning.limits import JointLimits

SCENARIO = ROOT / "scenarios" / "cooperative_layup.yaml"
FAST = {"approach_lambda": 0.9, "branch1_time": 1.0, "pivot_time": 0.5}
P29 = 34_483_000  # ns


def short(tmp, port: int, stop: str):
    units = {u: {"options": FAST} for u in ("lead", "follow", "target")}
    return on_port(tmp, SCENARIO, port, units=units, time={"stop": stop})


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("layup")
    scenario = short(tmp, free_port(), "7.6 s")
    out = tmp / "one"
    allow = ["--allow-path", str(SCENARIO.parent)]
    assert main(["run", str(scenario), "-q", "-o", str(out), *allow]) == 0
    return read_csv(out / "timeseries.csv"), out


@pytest.fixture(scope="module")
def run(result):
    return result[0]


def trigger_index(rec) -> int:
    raised = rec.signal("trigger.raised")[:, 0]
    assert set(np.unique(raised)) == {0.0, 1.0}
    k = int(np.argmax(raised > 0.5))
    assert np.all(raised[k:] == 1.0), "the trigger is latched: it fires once"
    return k


def test_trigger_fires_once_at_the_first_29hz_sample_satisfying_the_condition(run):
    t = run.time
    at = run.signal("trigger.at")[:, 0]
    k = trigger_index(run)
    t_trig = at[k]
    assert len(np.unique(at[k:])) == 1 and round(t_trig * 1e9) % P29 == 0
    ea, e_at = run.signal("akf_serial.pose"), run.signal("target.E_at")
    # the filter's value at each 29 Hz instant: the first row at or after it (held in between)
    instants = np.arange(0, round(t_trig * 1e9) + 1, P29) / 1e9
    rows = np.searchsorted(t, instants - 1e-12)

    def holds(i):
        d_ang = np.mod(ea[i, 3:] - e_at[i, 3:] + np.pi, 2 * np.pi) - np.pi
        return np.linalg.norm(ea[i, :3] - e_at[i, :3]) <= 2e-4 and np.abs(d_ang).max() <= 2e-3

    verdicts = [holds(i) for i in rows]
    assert verdicts[-1] and not any(verdicts[:-1])


def test_layup_test1_tables_count_from_the_recorded_trigger(run):
    """Tables 4.1-4.3 of layup_test1 are over the branch-2 motion: their window starts at the
    trigger instant this run recorded (the shortened lead-in moves it), not at a fixed time."""
    k = trigger_index(run)
    t_trig = run.signal("trigger.at")[-1, 0]
    plan = plan_scenario(ROOT / "scenarios" / "layup_test1.yaml", [SCENARIO.parent])
    for name in ("joint_tracking", "pose_tracking", "roller_tracking"):
        spec = plan.scenario.metrics[name]
        m = compute_metric(run, spec)
        assert m["after"] == "trigger" and m["window"][0] == t_trig, spec.name
        assert m["samples"] == int(np.sum(run.time >= run.time[k] - 1e-9)), spec.name


def test_akf_s_against_the_cameras_static_noise():
    """akf_serial's S is the camera model's static noise at A (thesis 3.5), recomputed with
    another seed; akf_platform keeps the thesis' S, which this camera's static noise exceeds
    3.8-8.5 x in std on x, y, z (measured; the scenario says why it is kept)."""
    system = plan_scenario(SCENARIO, [SCENARIO.parent]).system
    camera, e_at = system.units["camera"].unit, system.units["target"].unit.e_at
    home = np.asarray(system.units["parallel"].parameters["pose0"], float)
    branch2 = system.units["follow"].unit.main[0].y
    poses = [home, *branch2[np.linspace(0, len(branch2) - 1, 6).astype(int)[1:]]]
    scenes = [{"serial_ee_true": e_at, "platform_true": p, "base_true": np.zeros(6)} for p in poses]
    s_serial = np.asarray(system.units["akf_serial"].parameters["s_diag"], float)
    np.testing.assert_allclose(
        s_serial, static_variance(camera, scenes[:1], "serial_ee_pose", 300), rtol=0.2
    )
    assert "s_diag" not in system.units["akf_platform"].parameters
    s_platform = static_variance(camera, scenes, "platform_rel", 300)
    assert np.all(np.sqrt(s_platform[:3] / np.asarray(S_DIAG[:3])) > 3.0)


def test_parallel_robot_does_not_move_before_the_trigger(run):
    k = trigger_index(run)
    pose = run.signal("parallel.pose")
    before = np.abs(pose[:k] - pose[0])
    # the PBVS loop holds the platform against the measurement noise and its own start
    # transient: up to 0.48 mm and 5.3 mrad measured, against the follower's 49 mm and 0.11 rad
    # after the trigger; the reference itself is constant until the trigger
    assert before[:, :3].max() < 1e-3 and before[:, 3:].max() < 1e-2
    assert np.abs(run.signal("follow.y")[:k] - run.signal("follow.y")[0]).max() < 1e-15
    assert np.abs(pose[-1, :3] - pose[0, :3]).max() > 0.04  # ... and moves 49 mm after it


def test_no_joint_actuator_or_torque_limit_is_crossed(run):
    lim = JointLimits.from_robot()
    q, qd, tau = run.signal("serial.q"), run.signal("serial.qd"), run.signal("serial_ctrl.tau")
    assert np.all(q >= lim.array("q_min")) and np.all(q <= lim.array("q_max"))
    assert np.all(np.abs(qd) <= lim.array("qd_max"))
    assert np.all(np.abs(tau) <= lim.array("tau_max"))
    assert np.degrees(np.abs(q[:, 4]).max()) < 120.0  # joint 5 clear of the thesis' limit
    assert np.abs(run.signal("parallel.theta")).max() < CRANK_LIMIT


def test_crank_torques_are_the_holding_torques_of_the_plants_pose(result):
    """The thesis gives no crank torque limit (planning/cell_check.py); what is stated: along
    the run the crank torques (transformer.tau, what the built-in PID is driven to) stay within
    5 % of the peak holding torque of the plant's pose, by virtual work in closed form (the
    follower is slow: measured 0.13 N m of 12.6 N m on the full run), and the table reports
    their peak."""
    run, folder = result
    tau = run.signal("transformer.tau")
    hold = holding_torques(run.signal("parallel.pose"))
    assert np.abs(tau - hold).max() < 0.05 * np.abs(hold).max()
    table = json.loads((folder / "metrics.json").read_text())["crank_torque"]["components"]
    peaks = [table[f"Crank {j + 1}"]["max_abs"] for j in range(6)]
    np.testing.assert_allclose(peaks, np.abs(tau).max(axis=0), rtol=1e-12)


def test_roller_normal_and_stand_off_measured_from_the_plants(run):
    k = trigger_index(run)
    c = roller_contact(
        run.signal("serial.roller_pose"), run.signal("parallel.mandrel_pose"), CELL_BASE
    )
    err = stand_off_error(c)
    # on branch 1 and the pivot (the roller on the path, the parallel robot still): the bands
    on_path = (run.time > run.time[k] - 1.4) & (run.time < run.time[k])
    assert np.abs(err[on_path]).max() < 5e-4 and np.degrees(c.max_tilt(on_path)) < 1.0
    # on branch 2 the normal holds (0.64 deg here, 0.73 deg on the full run) but the stand-off
    # misses the 0.5 mm target: the platform's error in the 29 Hz PBVS loop grows with the
    # follower's travel (+0.015 .. +1.89 mm here, -0.25 .. +1.87 mm on the full run, README)
    after = run.time >= run.time[k]
    assert np.abs(err[after]).max() < 2.0e-3 and np.degrees(c.max_tilt(after)) < 1.0


def test_split_over_zenoh_is_byte_identical_through_the_trigger(tmp_path):
    scenario = short(tmp_path, free_port(), "3.5 s")
    allow = ["--allow-path", str(SCENARIO.parent)]
    assert main(["run", str(scenario), "-q", "-o", str(tmp_path / "one"), *allow]) == 0
    codes, outs = run_split(scenario, tmp_path / "split", ["computer1", "computer2"])
    assert codes == [0, 0], outs
    one = (tmp_path / "one" / "timeseries.csv").read_bytes()
    assert (tmp_path / "split" / "timeseries.csv").read_bytes() == one
    rec = read_csv(tmp_path / "one" / "timeseries.csv")
    assert rec.signal("trigger.raised")[-1, 0] == 1.0  # the trigger crossed to computer2


def test_cell_pictures_and_bands_from_the_run(result, capsys):
    folder = result[1]
    assert main(["plan", "cell", str(folder)]) == 0
    out = capsys.readouterr().out
    assert (folder / "cell.png").stat().st_size > 10_000
    assert "before the trigger" in out and "after the trigger" in out and "normal within" in out
