"""Bad input to the 6-RSS loop: an unreachable desired pose stops the run naming the unit, the
time, the leg and the cause, with the record kept; a mandrel that does not fit, or a mistyped
mandrel field, is rejected before anything runs."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cosim.errors import ScenarioError, UnitError
from cosim.recording import read_csv
from cosim.run import run_plan
from cosim.scenario.apply import plan_scenario

BASE = (Path(__file__).parent.parent / "scenarios" / "pbvs_base.yaml").resolve()


def scenario(tmp_path, body: str) -> Path:
    path = tmp_path / "s.yaml"
    path.write_text(f"extends: {BASE}\nname: bad\nmetrics: null\nplots: null\n{body}")
    return path


def test_unreachable_desired_pose_stops_the_run_naming_the_leg(tmp_path):
    path = scenario(
        tmp_path,
        "time: {stop: 3 s}\nunits:\n  reference:\n    parameters:\n"
        "      x0: [0, 0, 0.30, 0, 0, 0]\n",  # 0.3 m: far above the workspace (z <= ~0.24 m)
    )
    with pytest.raises(UnitError) as err:
        run_plan(plan_scenario(path, [BASE.parent]), tmp_path / "out", progress=False)
    assert err.value.unit == "robot"
    assert "leg" in str(err.value) and "outside (-0.9948, 0.9948) rad" in str(err.value)
    assert 0.0 < err.value.time_s < 3.0
    rec = read_csv(tmp_path / "out" / "timeseries.csv")
    assert len(rec) > 5 and rec.time[-1] <= err.value.time_s
    manifest = json.loads((tmp_path / "out" / "manifest.json").read_text())
    assert manifest["status"] == "failed"


def test_mandrel_that_does_not_fit_is_rejected_before_running(tmp_path):
    path = scenario(tmp_path, "units:\n  robot:\n    options: {mandrel: {branch_length: 2.0}}\n")
    with pytest.raises(ScenarioError) as err:
        plan_scenario(path, [BASE.parent])
    (problem,) = err.value.problems
    assert problem.path == "units.robot.options"
    assert "branch" in problem.message


def test_mistyped_mandrel_field_is_rejected(tmp_path):
    path = scenario(tmp_path, "units:\n  robot:\n    options: {mandrel: {raduis: 0.03}}\n")
    with pytest.raises(ScenarioError) as err:
        plan_scenario(path, [BASE.parent])
    (problem,) = err.value.problems
    assert problem.path == "units.robot.options.mandrel.raduis"
    assert "unknown option 'raduis'" in problem.message and "radius" in problem.message
