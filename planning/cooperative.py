"""The references of the cooperative layup over branches 1 and 2 (thesis 3.3, 6.3), sampled on
a uniform grid for the reference units of a scenario.

- Lead-in (branch 1): the parallel robot stands still; the roller follows the 0-degree path up
  the trunk, normal to the surface at the stand-off d, by inverse kinematics (as [14] shows the
  head can on branch 1), with a rest-to-rest quintic time law; at the junction A it pivots about
  its own z axis (the surface normal, common to both branches' paths) by the branch angle, so
  its x axis lies along branch 2: normality and d hold throughout. It then rests at A.
- Branch 2: the leader-follower plan of `planning.leader_follower` (eqs. 4.2, 4.21-4.24) from
  q0 (roller at A) to qf, and the parallel robot's follower platform poses. Its time 0 is the
  trigger E_a = E_at of the scenario (an event), for both robots.
- Or, for Test 2 (thesis 4.6.2), the baseline of [14] on branch 2 (`planning.baseline`).

`Sampled` holds y, y_dot, y_ddot on the grid; between grid points y is the cubic Hermite
interpolant of (y, y_dot), y_dot and y_ddot are linear. The joint plan is sampled exactly from
its polynomial; IK waypoints and platform poses are differentiated by second-order differences.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from afp_cell.poses import transform_to_pose
from planning.baseline import baseline
from planning.fiber_paths import fiber_path
from planning.joint_planner import JointPlanner
from planning.leader_follower import CellLayout, leader_follower, path_frame
from planning.limits import JointLimits
from planning.serial_kinematics import roller_kinematics

#: the parallel robot's base in the serial robot's base frame (an ESTIMATE, see CellLayout): on
#: it a Cartesian path along branch 2 drives joint 5 through 119 deg (planning.baseline), so the
#: robots must cooperate (the scenario's and `cosim plan layup`'s); 5 cm higher, the 12 deg turn
#: that layout needs takes the cranks to 0.74 rad and the holding torques to 324 N m (near-singular)
CELL_BASE = (0.6, -0.4, 0.35, np.pi, 0.0, 0.0)
#: the mandrel's turn about B (Test 1) and the offset turn of the baseline (Test 2): joint 5 peaks
#: at 117.5 deg (Test 1) and 119.4 deg (Test 2), cranks within 0.29 / 0.21 rad
END_TURN = np.radians(8.0)
#: the serial robot's joints at the start of the cooperative run (deg; a chosen home near the
#: trunk's path start, from which a joint plan brings the roller there)
HOME_DEG = (-50.0, 10.0, -40.0, 140.0, 100.0, -15.0)
#: lambda of the branch-2 joint plan (eq. 4.2): the thesis' experiment (section 4.6.2)
LAMBDA = 0.08


@dataclass(frozen=True)
class Sampled:
    """A vector signal on the grid t_k = k dt (k = 0..n-1); held, at rest, outside it."""

    dt: float
    y: np.ndarray  # (n, m)
    y_dot: np.ndarray
    y_ddot: np.ndarray

    @property
    def duration(self) -> float:
        return self.dt * (len(self.y) - 1)

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(y, y_dot, y_ddot) at time t (see the module docstring)."""
        n = len(self.y)
        if t < 0.0 or t > self.duration:  # held: at rest (the baseline ends at full speed)
            y = self.y[0] if t < 0.0 else self.y[-1]
            return y.copy(), np.zeros_like(y), np.zeros_like(y)
        if t == self.duration:
            return self.y[-1].copy(), self.y_dot[-1].copy(), self.y_ddot[-1].copy()
        x = t / self.dt
        k = min(int(x), n - 2)
        u = x - k
        if u == 0.0:
            return self.y[k].copy(), self.y_dot[k].copy(), self.y_ddot[k].copy()
        h00, h10 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u
        h01, h11 = -2 * u**3 + 3 * u**2, u**3 - u**2
        y0, y1, v0, v1 = self.y[k], self.y[k + 1], self.y_dot[k], self.y_dot[k + 1]
        y = h00 * y0 + h10 * self.dt * v0 + h01 * y1 + h11 * self.dt * v1
        return y, v0 + u * (v1 - v0), self.y_ddot[k] + u * (self.y_ddot[k + 1] - self.y_ddot[k])

    @staticmethod
    def of_waypoints(dt: float, y: np.ndarray) -> Sampled:
        """Derivatives of waypoints by second-order differences (rest at both ends assumed
        where the waypoints are flat there)."""
        y_dot = np.gradient(y, dt, axis=0, edge_order=2)
        return Sampled(dt, y, y_dot, np.gradient(y_dot, dt, axis=0, edge_order=2))


@dataclass(frozen=True)
class RobotReferences:
    """What the reference units play: the serial joints and roller pose, the platform pose."""

    serial: Sampled  # q (6)
    roller: Sampled  # desired roller pose F_r in the world (6, Z-Y-X), for the metrics
    parallel: Sampled  # platform pose X in F_bp (6)
    flange_at_a: np.ndarray  # (6,) flange pose F_es with the roller at A: E_at (world)
    t_f: float  # s, duration of the branch-2 (or test) motion


def _quintic(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return 10 * x**3 - 15 * x**4 + 6 * x**5


def _rotation_z(frame: np.ndarray, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    r = np.eye(4)
    r[:2, :2] = [[c, -s], [s, c]]
    return frame @ r


def lead_in_frames(layout: CellLayout, t: np.ndarray, start: float, t_path: float, t_pivot: float):
    """World roller frames (n, 4, 4) at times t: up branch 1 from arc length `start` to the
    junction in t_path, then the pivot about z at A in t_pivot (module docstring)."""
    t_m = layout.mandrel_transform(layout.geometry.home_pose(), layout.stage_angle)
    trunk = fiber_path(layout.mandrel, (1,))
    at_a = path_frame(fiber_path(layout.mandrel, (2,)), 0.0)
    length = trunk.s[-1]
    sigma = start + (length - start) * _quintic(t / t_path)
    frames = np.array([t_m @ path_frame(trunk, s) for s in sigma])
    turn = _quintic((t - t_path) / t_pivot)
    # the pivot: from branch 1's roller frame at the junction to branch 2's at A, about z
    end1 = path_frame(trunk, length)
    angle = np.arctan2(np.cross(end1[:3, 0], at_a[:3, 0]) @ end1[:3, 2], end1[:3, 0] @ at_a[:3, 0])
    for k in np.nonzero(turn > 0.0)[0]:
        frames[k] = t_m @ _rotation_z(end1, angle * turn[k])
    return frames


def lead_in(
    layout: CellLayout,
    q_a: np.ndarray,
    home: np.ndarray,
    limits: JointLimits,
    dt: float = 0.005,
    lam: float = 0.3,
    t_path: float = 4.0,
    t_pivot: float = 1.5,
    start: float = 0.03,
) -> Sampled:
    """Joint trajectory of the lead-in: from `home` to the roller over the trunk's path start
    (a time-jerk optimal plan, eq. 4.2, weight lam), then the path by IK marched back from q_a
    (so it ends exactly there)."""
    kin = roller_kinematics(None)
    t = np.arange(0.0, t_path + t_pivot + dt / 2, dt)
    frames = lead_in_frames(layout, t, start, t_path, t_pivot)
    q = np.zeros((len(t), 6))
    guess = np.asarray(q_a, float)
    for k in range(len(t) - 1, -1, -1):
        guess = kin.inverse(frames[k], guess, limits.q_min, limits.q_max)
        q[k] = guess
    path = Sampled.of_waypoints(dt, q)
    approach = JointPlanner(limits, knots=10).plan(np.asarray(home, float), q[0], lam)
    ta = np.arange(int(np.ceil(approach.t_f / dt)) + 1) * dt
    a = approach.trajectory.sample(np.minimum(ta, approach.t_f))
    return Sampled(
        dt,
        np.vstack([a.q[:-1], path.y]),
        np.vstack([a.qd[:-1], path.y_dot]),
        np.vstack([a.qdd[:-1], path.y_ddot]),
    )


def _poses(frames: np.ndarray) -> np.ndarray:
    return np.array([transform_to_pose(f) for f in frames])


def _roller(q: np.ndarray) -> np.ndarray:
    kin = roller_kinematics(None)
    return np.array([kin.forward(qi) for qi in q])


def _flange(q: np.ndarray) -> np.ndarray:
    t = roller_kinematics(None).forward(q)
    offset = np.asarray(roller_kinematics(None).params.roller_offset, float)
    t[:3, 3] -= t[:3, :3] @ offset
    return transform_to_pose(t)


@dataclass(frozen=True)
class Branch2:
    """Both robots' branch-2 waypoints (the motion after the trigger) of one plan: what the
    scenario's reference units play and what `cosim plan layup` writes."""

    t: np.ndarray  # (m,) s from the trigger
    q: np.ndarray  # (m, 6) serial joints
    qd: np.ndarray
    qdd: np.ndarray
    platform: np.ndarray  # (m, 6) platform pose X in F_bp
    cranks: np.ndarray  # (m, 6) rad
    t_f: float
    note: str  # one line on the plan (t_f and solver, or the baseline's offset trigger)


def branch2(
    plan: str,
    parallel_base: tuple[float, ...] = CELL_BASE,
    end_turn: float = END_TURN,
    dt: float = 0.005,
    lam: float = LAMBDA,
) -> Branch2:
    """The branch-2 motion of `plan` on the cell: 'leader_follower' (Test 1, eqs. 4.21-4.24,
    its waypoints n on [0, t_f], about dt apart) or 'baseline' (Test 2, [14], `end_turn` its
    offset turn). Deterministic."""
    layout = CellLayout(parallel_base=parallel_base)
    if plan == "baseline":
        b = baseline(layout, offset=end_turn, dt=dt)
        q = Sampled.of_waypoints(dt, b.q)
        trig = "never" if b.t_trigger is None else f"at t = {b.t_trigger:.2f} s"
        note = f"Test 2: {b.t[-1]:.2f} s at 30 mm/s; offset motion triggered {trig}"
        return Branch2(b.t, b.q, q.y_dot, q.y_ddot, b.platform, b.cranks, b.t[-1], note)
    if plan != "leader_follower":
        raise ValueError(f"plan must be 'leader_follower' or 'baseline', got {plan!r}")
    probe = leader_follower(layout, lam, waypoints=2, end_turn=end_turn)
    n = int(np.ceil(probe.plan.t_f / dt)) + 1
    lf = leader_follower(layout, lam, waypoints=n, end_turn=end_turn)
    s = lf.plan.trajectory.sample(lf.t)
    p = lf.plan
    note = (
        f"Test 1: t_f = {p.t_f:.4f} s, IPOPT {p.iterations} iterations, "
        f"{p.solve_time * 1e3:.1f} ms; all serial limits hold: {p.check.holds()}"
    )
    return Branch2(lf.t, s.q, s.qd, s.qdd, lf.platform, lf.cranks, p.t_f, note)


@lru_cache(maxsize=4)
def references(
    plan: str,
    parallel_base: tuple[float, ...] = CELL_BASE,
    home: tuple[float, ...] = tuple(np.radians(HOME_DEG)),
    timing: tuple[float, float, float] = (0.3, 4.0, 1.5),
    end_turn: float = END_TURN,
    dt: float = 0.005,
) -> tuple[RobotReferences, RobotReferences]:
    """(lead-in, branch 2) of `plan` (see `branch2`). The lead-in ends where the branch-2
    motion starts; `timing` is (lambda of the approach, s along branch 1, s of the pivot);
    `end_turn` the leader-follower plan's mandrel turn about B (rad). Deterministic."""
    layout = CellLayout(parallel_base=parallel_base)
    limits = JointLimits.from_robot()
    b2 = branch2(plan, parallel_base, end_turn, dt)
    step = dt if plan == "baseline" else float(b2.t[1] - b2.t[0])  # plan: n on [0, t_f]
    main = RobotReferences(
        Sampled(step, b2.q, b2.qd, b2.qdd),
        Sampled.of_waypoints(step, _poses(_roller(b2.q))),
        Sampled.of_waypoints(step, b2.platform),
        _flange(b2.q[0]),
        b2.t_f,
    )
    lam, t_path, t_pivot = timing
    pre = lead_in(layout, main.serial.y[0], np.asarray(home), limits, dt, lam, t_path, t_pivot)
    platform = np.repeat(main.parallel.y[:1], len(pre.y), axis=0)
    lead = RobotReferences(
        pre,
        Sampled.of_waypoints(dt, _poses(_roller(pre.y))),
        Sampled(dt, platform, np.zeros_like(platform), np.zeros_like(platform)),
        main.flange_at_a,
        pre.duration,
    )
    return lead, main
