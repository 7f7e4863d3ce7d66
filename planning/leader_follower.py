"""Leader-follower trajectories of the two robots (thesis 4.3-4.5, eqs. 4.21-4.24).

The serial robot (leader) follows a time-jerk optimal joint plan (eq. 4.2) from q0, the roller
normal to the mandrel at the stand-off d at the start A of the fiber path on branch 2, to qf, the
same at its end B. Between them its roller F_r leaves the fiber path (AC0B instead of ACB); the
parallel robot (follower) moves the mandrel so that the path comes to the roller:
- at each waypoint time t_c the roller's contact point C0 = origin(F_r) + d z_r; the path point
  C is the foot of the perpendicular from C0 on AB (AB perpendicular to C0 C, thesis 4.5), at
  arc length sigma = (C0 - A) . AB / |AB| along the (straight) path;
- the mandrel pose makes the path's roller frame at C coincide with F_r: T_M = T_r T_path(C)^-1.
  Branch 2's 0-degree path is a generator line, so T_path(C) is T_path(A) shifted by sigma, and
  this is eqs. 4.22-4.23 (F_a rigid on the mandrel, the translation A0 -> C0 constant in F_c0);
- the platform pose follows from T_bp^-1 T_M = stage(X, theta) (eq. 4.24; the stage angle is
  held), and the cranks from the 6-RSS inverse kinematics, inside (-0.9948, 0.9948) rad.
The world frame here plays the sensor frame F_s: the thesis measures T_s^r, T_s^bp with the
C-Track; a plan computes them from the kinematics.

The placement of the parallel robot in the cell is not published: `CellLayout` is an ESTIMATE
that puts the mandrel in front of the serial robot, path normal facing it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from afp_cell.mandrel import YMandrel
from afp_cell.poses import matrix_to_euler_zyx, pose_to_transform, rot_z
from afp_cell.rss_geometry import RSSGeometry
from afp_cell.rss_kinematics import inverse_kinematics, stage_transform
from planning.errors import PlanningError
from planning.fiber_paths import FiberPath, fiber_path
from planning.joint_planner import JointPlanner, PlanResult
from planning.limits import JointLimits
from planning.serial_kinematics import roller_kinematics


@dataclass(frozen=True)
class CellLayout:
    """Placement of the parallel robot base F_bp in the world (serial base) frame: an ESTIMATE.
    Yaw 90 deg turns the mandrel's +y (the 0-degree path's normal) towards the serial robot."""

    parallel_base: tuple[float, ...] = (1.2, 0.0, 0.5, np.pi / 2, 0.0, 0.0)
    stage_angle: float = 0.0
    geometry: RSSGeometry = field(default_factory=RSSGeometry)
    mandrel: YMandrel = field(default_factory=YMandrel)

    def base_transform(self) -> np.ndarray:
        return pose_to_transform(np.asarray(self.parallel_base, float))

    def mandrel_transform(self, pose: np.ndarray, stage_angle: float) -> np.ndarray:
        """T_M in the world for a platform pose X (in F_bp) and a stage angle."""
        return self.base_transform() @ stage_transform(self.geometry, pose, stage_angle)


@dataclass(frozen=True)
class LeaderFollower:
    """Both robots' trajectories at the waypoint times t (m,)."""

    t: np.ndarray
    q: np.ndarray  # (m, 6) serial joints
    roller: np.ndarray  # (m, 4, 4) F_r in the world
    sigma: np.ndarray  # (m,) arc length of the path point C under the roller
    platform: np.ndarray  # (m, 6) parallel robot pose X in F_bp
    stage_angle: float
    cranks: np.ndarray  # (m, 6) rad
    plan: PlanResult
    path: FiberPath


def path_frame(path: FiberPath, sigma: float) -> np.ndarray:
    """Roller frame (in M) of the straight path at arc length sigma from its start."""
    t = path.roller_frames()[0].copy()
    t[:3, 3] += sigma * path.tangent[0]
    return t


def rotation_about(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues: the rotation by `angle` about the unit `axis`."""
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def _turn(pivot: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = rotation_about(axis, angle)
    t[:3, 3] = pivot - t[:3, :3] @ pivot
    return t


def offset_turn(t_m0: np.ndarray, path: FiberPath, q, angle: float, limits: JointLimits):
    """blend (0..1) -> world transform turning the mandrel by blend * angle about the roller's y
    axis through its contact point at joints q; the sign is the one that lowers |q5| with the
    roller at the path's end B. The wrist pitch (joint 5) answers this turn most directly."""
    kin = roller_kinematics(None)
    roller = kin.forward(q)
    pivot = roller[:3, 3] + path.stand_off * roller[:3, 2]
    axis = roller[:3, 1]
    end = path_frame(path, path.s[-1])
    best = None
    for sign in (1.0, -1.0):
        try:
            target = _turn(pivot, axis, sign * angle) @ t_m0 @ end
            q5 = abs(kin.inverse(target, q, limits.q_min, limits.q_max)[4])
        except PlanningError:
            continue
        if best is None or q5 < best[1]:
            best = (sign, q5)
    if best is None:
        raise PlanningError("no turn of the mandrel lets the roller reach the end of the path")
    sign = best[0]
    return lambda blend: _turn(pivot, axis, sign * angle * blend)


def end_configurations(
    layout: CellLayout, path: FiberPath, limits: JointLimits, end_turn: float = 0.0
):
    """q0, qf: the roller normal at d over A with the mandrel at home, and over B with the mandrel
    turned by `end_turn` about B (`offset_turn`; 0 = at home), by inverse kinematics."""
    kin = roller_kinematics(None)
    t_m = layout.mandrel_transform(layout.geometry.home_pose(), layout.stage_angle)
    q0 = kin.inverse(t_m @ path_frame(path, 0.0), np.zeros(6), limits.q_min, limits.q_max)
    end = path_frame(path, path.s[-1])
    qf = kin.inverse(t_m @ end, q0, limits.q_min, limits.q_max)
    if end_turn:
        turn = offset_turn(t_m, path, qf, end_turn, limits)
        qf = kin.inverse(turn(1.0) @ t_m @ end, qf, limits.q_min, limits.q_max)
    return q0, qf


def leader_follower(
    layout: CellLayout | None = None,
    lam: float = 0.08,
    knots: int = 10,
    waypoints: int = 200,
    limits: JointLimits | None = None,
    end_turn: float = 0.0,
) -> LeaderFollower:
    """Plan the leader along branch 2 and compute the follower (module docstring). With
    `end_turn` the plan ends with the mandrel turned about B (`end_configurations`): where the
    home mandrel would put joint 5 beyond its limit at B, the follower then carries that turn."""
    layout = layout or CellLayout()
    limits = limits or JointLimits.from_robot()
    path = fiber_path(layout.mandrel, (2,))
    q0, qf = end_configurations(layout, path, limits, end_turn)
    plan = JointPlanner(limits, knots=knots).plan(q0, qf, lam)
    t = np.linspace(0.0, plan.t_f, waypoints)
    q = plan.trajectory.sample(t).q
    kin = roller_kinematics(None)
    roller = np.array([kin.forward(qi) for qi in q])
    t_m0 = layout.mandrel_transform(layout.geometry.home_pose(), layout.stage_angle)
    a = (t_m0 @ path_frame(path, 0.0))[:3, 3] + path.stand_off * (t_m0[:3, :3] @ -path.normal[0])
    b = a + path.s[-1] * (t_m0[:3, :3] @ path.tangent[0])
    ab = (b - a) / np.linalg.norm(b - a)
    contact = roller[:, :3, 3] + path.stand_off * roller[:, :3, 2]
    sigma = (contact - a) @ ab  # C: foot of the perpendicular from C0 on AB
    inv_base = np.linalg.inv(layout.base_transform())
    platform, cranks = np.zeros((waypoints, 6)), np.zeros((waypoints, 6))
    for k in range(waypoints):
        t_mandrel = roller[k] @ np.linalg.inv(path_frame(path, sigma[k]))  # eq. 4.23
        platform[k] = platform_pose(layout, inv_base @ t_mandrel)  # eq. 4.24
        cranks[k] = inverse_kinematics(layout.geometry, platform[k])
    return LeaderFollower(t, q, roller, sigma, platform, layout.stage_angle, cranks, plan, path)


def platform_pose(layout: CellLayout, stage_in_base: np.ndarray) -> np.ndarray:
    """Platform pose X with stage(X, theta) = `stage_in_base` at the layout's stage angle."""
    r = stage_in_base[:3, :3] @ rot_z(-layout.stage_angle)
    p = stage_in_base[:3, 3] - r @ np.array([0.0, 0.0, layout.geometry.stage_height])
    return np.concatenate([p, matrix_to_euler_zyx(r)])
