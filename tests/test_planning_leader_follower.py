"""Leader-follower trajectories (eqs. 4.21-4.24), checked from the robots' own kinematics.

The follower's crank angles go back through the 6-RSS FORWARD kinematics (Newton on the six
closures, independent of the pose construction) to the mandrel pose; the leader's joint angles go
through the M-20iA chain to the roller frame. From those two alone: the roller must sit at the
stand-off d on branch 2 along its normal, on the 0-degree path, with joint 5 and every crank
inside its range.
"""

from __future__ import annotations

import numpy as np
import pytest

from afp_cell.rss_geometry import CRANK_LIMIT
from afp_cell.rss_kinematics import forward_kinematics
from planning.fiber_paths import STAND_OFF, reference_azimuth
from planning.leader_follower import CellLayout, leader_follower
from planning.serial_kinematics import roller_kinematics

#: the layout of the baseline's test, where a Cartesian path drives joint 5 through 119 deg and
#: the home mandrel would put it at 125 deg over B: the plan ends with the mandrel turned 12 deg
TEST2_LAYOUT = CellLayout(parallel_base=(0.6, -0.4, 0.4, np.pi, 0.0, 0.0))
CASES = {
    "default": (CellLayout(), 0.0),
    "test2-layout": (TEST2_LAYOUT, np.radians(12.0)),
}


@pytest.fixture(scope="module", params=list(CASES))
def case(request):
    layout, turn = CASES[request.param]
    return layout, leader_follower(layout, lam=0.08, knots=10, waypoints=60, end_turn=turn)


@pytest.fixture
def plan(case):
    return case[1]


def test_roller_stays_normal_at_the_stand_off_on_the_path(case):
    layout, plan = case
    branch = layout.mandrel.branch(2)
    kin = roller_kinematics(None)
    guess = layout.geometry.home_pose()
    for q, theta in zip(plan.q, plan.cranks, strict=True):
        pose = forward_kinematics(layout.geometry, theta, guess)
        guess = pose
        t_m = layout.mandrel_transform(pose, plan.stage_angle)
        roller = np.linalg.inv(t_m) @ kin.forward(q)  # F_r in the mandrel frame
        _, normal, distance = branch.closest(roller[:3, 3])
        assert distance == pytest.approx(STAND_OFF, abs=1e-9)
        np.testing.assert_allclose(roller[:3, 2], -normal, atol=1e-8)  # normal to the surface
        contact = roller[:3, 3] - STAND_OFF * normal
        f = branch.frame()
        rel = contact - np.asarray(branch.origin)
        azimuth = np.arctan2(rel @ f[:, 1], rel @ f[:, 0])
        assert azimuth == pytest.approx(reference_azimuth(branch), abs=1e-8)  # 0-degree line
        assert -1e-9 <= rel @ f[:, 2] <= branch.length + 1e-9
        np.testing.assert_allclose(roller[:3, 0], f[:, 2], atol=1e-8)  # rolling along the fiber


def test_both_robots_stay_inside_their_ranges(plan):
    assert np.abs(plan.cranks).max() < CRANK_LIMIT
    assert plan.plan.check.holds()  # every serial limit, densely
    q5 = plan.plan.check.samples.q[:, 4]
    assert np.all(np.abs(q5) < np.radians(119.0))  # joint 5 never near the thesis' 120 deg
    assert plan.sigma[0] == pytest.approx(0.0, abs=1e-9)
    assert plan.sigma[-1] == pytest.approx(plan.path.s[-1], abs=1e-9)
    moved = np.abs(plan.platform - plan.platform[0]).max()
    assert moved > 1e-4  # the follower does compensate: the plan leaves the fiber line
