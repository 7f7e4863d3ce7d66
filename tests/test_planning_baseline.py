"""The baseline of [14] (Test 2): Cartesian path at 30 mm/s, offset motion at joint 5 = 119 deg.

Checked like the leader-follower plan, from the robots' forward kinematics: the roller stays at
d along the normal on the 0-degree line while the mandrel turns; the offset starts at the first
waypoint where joint 5 reaches 119 deg, the parallel robot is still before it, and joint 5 stays
below its 120 deg limit. The layout puts the branch-2 path where a Cartesian path drives joint 5
up through 119 deg (found by sweeping placements; an estimate like every layout here).
"""

from __future__ import annotations

import numpy as np
import pytest

from afp_cell.rss_geometry import CRANK_LIMIT
from afp_cell.rss_kinematics import forward_kinematics
from planning.baseline import baseline
from planning.fiber_paths import STAND_OFF
from planning.leader_follower import CellLayout
from planning.serial_kinematics import roller_kinematics

LAYOUT = CellLayout(parallel_base=(0.6, -0.4, 0.4, np.pi, 0.0, 0.0))


@pytest.fixture(scope="module")
def run():
    return baseline(LAYOUT, dt=0.05)


def test_offset_starts_when_joint_5_first_reaches_119_deg_and_not_before(run):
    assert run.t_trigger is not None
    k = int(np.searchsorted(run.t, run.t_trigger))
    q5 = np.degrees(np.abs(run.q[:, 4]))
    assert np.all(q5[:k] < 119.0) and q5[k] >= 119.0
    home = LAYOUT.geometry.home_pose()
    np.testing.assert_allclose(run.platform[: k + 1], np.broadcast_to(home, (k + 1, 6)), atol=1e-12)
    assert np.abs(run.platform[k + 1 :] - home).max() > 1e-3  # then it moves
    assert q5.max() < 120.0 and np.abs(run.cranks).max() < CRANK_LIMIT
    speed = np.diff(run.sigma) / np.diff(run.t)
    np.testing.assert_allclose(speed[run.sigma[1:] < run.path.s[-1] - 1e-9], 0.03)


def test_roller_stays_on_the_path_at_the_stand_off_while_the_mandrel_turns(run):
    branch = LAYOUT.mandrel.branch(2)
    kin = roller_kinematics(None)
    guess = LAYOUT.geometry.home_pose()
    for q, theta, sigma in zip(run.q, run.cranks, run.sigma, strict=True):
        pose = forward_kinematics(LAYOUT.geometry, theta, guess)
        guess = pose
        roller = np.linalg.inv(LAYOUT.mandrel_transform(pose, 0.0)) @ kin.forward(q)
        _, normal, distance = branch.closest(roller[:3, 3])
        assert distance == pytest.approx(STAND_OFF, abs=1e-8)
        np.testing.assert_allclose(roller[:3, 2], -normal, atol=1e-7)
        along = (roller[:3, 3] - np.asarray(branch.origin)) @ branch.frame()[:, 2]
        assert along == pytest.approx(sigma, abs=1e-8)
