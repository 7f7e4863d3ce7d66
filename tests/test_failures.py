"""Failures: loops rejected before running; a unit failing mid-run stops the run with its name,
the time and the cause, and what was recorded stays readable."""

from __future__ import annotations

import json
import textwrap

import numpy as np
import pytest

from cosim.errors import ScenarioError, UnitError
from cosim.recording import read_csv
from cosim.run import run_plan
from cosim.scenario.apply import plan_scenario


def write(tmp_path, text, name="s.yaml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def test_loop_of_controllers_without_delay_is_rejected(tmp_path):
    text = """
    time: {stop: 1 s}
    units:
      a: {kind: controller, controller: pid}
      b: {kind: controller, controller: pid}
    connections:
      - a.u -> b.y
      - b.u -> a.y
    """
    with pytest.raises(ScenarioError) as err:
        plan_scenario(write(tmp_path, text))
    (problem,) = err.value.problems
    assert problem.path == "connections"
    assert "algebraic loop" in problem.message and "a -> b -> a" in problem.message
    delayed = text.replace("- b.u -> a.y", "- {src: b.u, dst: a.y, delay: true}")
    assert len(plan_scenario(write(tmp_path, delayed)).system.connections) == 2


def nan_table(tmp_path, t_nan: float):
    rows = ["time,a,b,c,d,e,f"]
    for k in range(11):
        t = 0.01 * k
        value = "1e308" if t >= t_nan - 1e-12 else "0.1"  # a table may not hold NaN itself
        rows.append(",".join([f"{t:.2f}"] + [value] * 6))
    (tmp_path / "signal.csv").write_text("\n".join(rows) + "\n")


SERIAL = """
name: failing
time: {stop: 0.1 s, step: 1 ms}
units:
  src: {kind: table, options: {file: signal.csv}}
  smc: {kind: controller, controller: smc}
  robot: {kind: serial_robot}
connections:
  - robot.q -> smc.q
  - robot.qd -> smc.qd
  - smc.tau -> robot.tau
record: {signals: [robot.q, smc.tau]}
"""


@pytest.mark.parametrize(
    ("wire", "unit", "cause"),
    [
        ("src.y -> smc.q_d", "smc", "fmi2DoStep returned fmi2Error"),  # NaN output of the FMU
        ("src.y -> robot.tau_d", "robot", "not finite"),  # the Exudyn plant refuses NaN torques
    ],
)
def test_unit_failing_mid_run_names_unit_time_cause_and_keeps_csv(tmp_path, wire, unit, cause):
    nan_table(tmp_path, 0.05)
    text = SERIAL.replace("connections:\n", f"connections:\n  - {wire}\n")
    plan = plan_scenario(write(tmp_path, text))
    with pytest.raises(UnitError) as err:
        run_plan(plan, tmp_path / "out", progress=False)
    assert err.value.unit == unit
    # the table interpolates linearly: the slope to 1e308 overflows, so the value is infinite
    # from the first instant after 0.04 s on
    assert err.value.time_s == pytest.approx(0.041, abs=1e-12)
    assert cause in str(err.value)
    rec = read_csv(tmp_path / "out" / "timeseries.csv")
    assert rec.time.tolist() == pytest.approx([0.001 * k for k in range(41)])
    assert np.all(np.isfinite(rec.signal("robot.q")[:-2]))
    manifest = json.loads((tmp_path / "out" / "manifest.json").read_text())
    assert manifest["status"] == "failed" and unit in manifest["error"]
