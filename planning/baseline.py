"""The baseline of ref. [14] for Test 2 (thesis 4.6.2): a Cartesian path at constant speed, and
an offset motion of the parallel robot started when joint 5 reaches its trigger angle.

The roller follows the branch-2 fiber path on the mandrel at `speed` (30 mm/s), normal to the
surface at the stand-off d, by inverse kinematics at every waypoint (warm-started from the last).
While joint 5 stays below `trigger` (119 deg, one short of its 120 deg limit in the thesis' cell),
the parallel robot stands still. At the first waypoint where |q5| >= trigger, the offset motion
starts: the mandrel turns by `offset` about the roller's y axis through the contact point (the
turn that changes the wrist pitch most directly; its sign is the one that lowers |q5| at the end
of the path), blended in with a quintic over `offset_time`. The serial robot's compensation is
the inverse kinematics of the path point on the MOVING mandrel, so the roller stays on the path.
Unlike the leader-follower plan, the serial joint trajectory is not planned in joint space: the
offset start and end put kinks into it (the thesis' error bursts of Table 4.3 / Fig. 4.12).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from afp_cell.rss_kinematics import inverse_kinematics
from planning.fiber_paths import FiberPath, fiber_path
from planning.leader_follower import CellLayout, offset_turn, path_frame, platform_pose
from planning.limits import JointLimits
from planning.serial_kinematics import roller_kinematics


@dataclass(frozen=True)
class Baseline:
    """Waypoints of the baseline: times, serial joints, platform poses and cranks."""

    t: np.ndarray
    q: np.ndarray
    sigma: np.ndarray
    mandrel: np.ndarray  # (m, 4, 4) T_M in the world
    platform: np.ndarray
    cranks: np.ndarray
    t_trigger: float | None  # s, None if joint 5 never reached the trigger
    path: FiberPath


def baseline(
    layout: CellLayout,
    speed: float = 0.03,
    trigger: float = np.radians(119.0),
    offset: float = np.radians(15.0),
    offset_time: float = 2.0,
    dt: float = 0.02,
    limits: JointLimits | None = None,
) -> Baseline:
    """The Test 2 trajectories of both robots on `layout` (module docstring)."""
    limits = limits or JointLimits.from_robot()
    kin = roller_kinematics(None)
    path = fiber_path(layout.mandrel, (2,))
    t_m0 = layout.mandrel_transform(layout.geometry.home_pose(), layout.stage_angle)
    t = np.arange(0.0, path.s[-1] / speed + offset_time + dt / 2, dt)
    sigma = np.minimum(speed * t, path.s[-1])
    q_prev = np.zeros(6)
    qs, mandrels = [], []
    t_trig: float | None = None
    turn = None
    for k, tk in enumerate(t):
        t_m = t_m0
        if turn is not None and t_trig is not None:
            x = min(1.0, (tk - t_trig) / offset_time)
            t_m = turn(10 * x**3 - 15 * x**4 + 6 * x**5) @ t_m0
        q_prev = kin.inverse(t_m @ path_frame(path, sigma[k]), q_prev, limits.q_min, limits.q_max)
        qs.append(q_prev)
        mandrels.append(t_m)
        if turn is None and abs(q_prev[4]) >= trigger:
            t_trig = tk
            turn = offset_turn(t_m0, path, q_prev, offset, limits)
    end = max(path.s[-1] / speed, t_trig + offset_time if t_trig is not None else 0.0)
    keep = t <= end + 1e-9  # the path's end or the offset's, whichever is later
    t, sigma, qs, mandrels = t[keep], sigma[keep], qs[: keep.sum()], mandrels[: keep.sum()]
    inv_base = np.linalg.inv(layout.base_transform())
    platform = np.array([platform_pose(layout, inv_base @ m) for m in mandrels])
    cranks = np.array([inverse_kinematics(layout.geometry, x) for x in platform])
    return Baseline(t, np.array(qs), sigma, np.array(mandrels), platform, cranks, t_trig, path)
