"""The PBVS loop of the 6-RSS robot end to end (pbvs_base.yaml, a short run):

    robot --pose--> camera --platform_rel--> akf --pose, rate--> ctrl (task SMC)
      ^                                                            | force
      +------------ theta_d ---- transformer <--- theta -----------+

After the transient the tracking error stays inside the ultimate bound of Theorem 1
(section 5.5.3): once |s| is inside the boundary layer eps, |e| -> eps / gamma per axis.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cosim.recording import read_csv
from cosim.run import run_plan
from cosim.scenario.apply import plan_scenario
from cosim.time import parse_duration

SCENARIOS = Path(__file__).parent.parent / "scenarios"


@pytest.fixture(scope="module")
def smc_run(tmp_path_factory):
    plan = plan_scenario(SCENARIOS / "pbvs_base.yaml")
    result = run_plan(plan, tmp_path_factory.mktemp("pbvs"), False, parse_duration("6 s"))
    return plan, read_csv(result.csv)


def test_smc_error_after_transient_is_inside_the_boundary_layer_bound(smc_run):
    plan, rec = smc_run
    ctrl = plan.system.units["ctrl"].unit.step
    par = {p.name: np.asarray(p.start) for p in ctrl.parameters}
    bound = par["eps"] / par["gamma"]  # 3.3 mm and 3.3e-3 rad with the defaults
    late = rec.window(2.0)
    err = late.signal("reference.y") - late.signal("robot.pose")
    worst = np.max(np.abs(err), axis=0)
    assert np.all(worst < bound), (worst, bound)
    # the positions also keep s inside the layer; on the angles the AKF's rate noise
    # (~0.015-0.02 rad/s peaks) leaves it now and then, with e still inside the bound
    s = late.signal("ctrl.s")
    assert np.all(np.max(np.abs(s[:, :3]), axis=0) < par["eps"][:3])


def test_transformer_realises_the_controller_force_on_the_plant(smc_run):
    """The crank torques the transformer realises are J_inv^-T F at the filtered pose, up to the
    pose difference between forward kinematics and the filter (sub-millimetre)."""
    _, rec = smc_run
    late = rec.window(1.0)
    np.testing.assert_allclose(
        late.signal("ctrl.tau"), late.signal("transformer.tau"), rtol=0.05, atol=0.5
    )


def test_the_robot_starts_from_the_transformer_command_at_the_start(tmp_path):
    """No start-up kick: the master hands the robot the transformer's theta_d at the start
    time before the robot starts (the FMU computes it in initialisation mode; it is the
    preload-matching command, a few urad from the cranks). In 3 ms the cranks move less than
    1 urad; from an FMU's placeholder outputs (zeros) crank 1 moved 14 mrad in the first ms."""
    plan = plan_scenario(SCENARIOS / "pbvs_base.yaml")
    plan.record = [("robot", "theta"), ("transformer", "theta_d")]
    plan.scenario.metrics, plan.scenario.plots = {}, {}  # they read signals not recorded here
    plan.record_period_ns = parse_duration("1 ms")
    result = run_plan(plan, tmp_path / "out", False, parse_duration("3 ms"))
    rec = read_csv(result.csv)
    theta, command = rec.signal("robot.theta"), rec.signal("transformer.theta_d")
    assert 1e-6 < np.max(np.abs(command[0] - theta[0])) < 1e-4  # a real command, not a hold
    assert np.max(np.abs(theta - theta[0])) < 1e-6
