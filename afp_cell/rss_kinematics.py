"""Kinematics of the 6-RSS robot: closed-form inverse kinematics per leg, Newton forward
kinematics, leg and task Jacobians, and workspace checks.

Pose X = [x, y, z, alpha, beta, gamma] of the platform frame E in the base frame O, with
R = Rz(alpha) Ry(beta) Rx(gamma) (eq. 3.3). Rates are pose-vector rates X_dot (Euler rates, not
the angular velocity); the angular velocity is omega = J_omega(X) phi_dot (`angular_velocity_map`).

Leg k (see rss_geometry): crank tip C = B + a (cos t e1 + sin t e2), anchor P = p + R p_k,
d = P - B. |P - C| = L gives A cos t + B sin t = C with A = 2 a d.e1, B = 2 a d.e2,
C = |d|^2 + a^2 - L^2, solved on one branch, the one with every crank at 0 in the home pose:
t = atan2(B, A) - acos(C / sqrt(A^2 + B^2)); unreachable if |C| > sqrt(A^2 + B^2).
"""

from __future__ import annotations

import numpy as np

from afp_cell.poses import euler_zyx_to_matrix, rot_z
from afp_cell.rss_geometry import CRANK_LIMIT, RSSGeometry
from cosim.errors import CosimError


class ReachError(CosimError, ValueError):
    """A pose or crank angle the robot cannot take; names the leg and the reason."""

    def __init__(self, leg: int, reason: str):
        self.leg = leg
        self.reason = reason
        super().__init__(f"leg {leg + 1}: {reason}")


def angular_velocity_map(pose: np.ndarray) -> np.ndarray:
    """J_omega with omega = J_omega phi_dot for R = Rz(alpha) Ry(beta) Rx(gamma) (base frame).

    Columns: z, Rz(alpha) y, Rz(alpha) Ry(beta) x. (Eq. 5.1 is the X-Y-Z counterpart.)
    """
    alpha, beta = pose[3], pose[4]
    ca, sa, cb, sb = np.cos(alpha), np.sin(alpha), np.cos(beta), np.sin(beta)
    return np.array([[0.0, -sa, ca * cb], [0.0, ca, sa * cb], [1.0, 0.0, -sb]])


def platform_points(geom: RSSGeometry, pose: np.ndarray) -> np.ndarray:
    """Anchors P_k = p + R p_k in the base frame (6x3)."""
    r = euler_zyx_to_matrix(pose[3], pose[4], pose[5])
    return np.asarray(pose[:3]) + geom.platform_anchors() @ r.T


def crank_tips(geom: RSSGeometry, theta: np.ndarray) -> np.ndarray:
    """C_k = B_k + a (cos t e1 + sin t e2) (6x3)."""
    e1, e2, _ = geom.crank_frames()
    t = np.asarray(theta, dtype=float)[:, None]
    return geom.base_pivots() + geom.crank_length * (np.cos(t) * e1 + np.sin(t) * e2)


def inverse_kinematics(geom: RSSGeometry, pose: np.ndarray, check_range: bool = True) -> np.ndarray:
    """Crank angles (6) for a platform pose; ReachError names the first leg that fails."""
    e1, e2, _ = geom.crank_frames()
    d = platform_points(geom, pose) - geom.base_pivots()
    a, rod = geom.crank_length, geom.rod_length
    ca_ = 2.0 * a * np.einsum("ij,ij->i", d, e1)
    cb_ = 2.0 * a * np.einsum("ij,ij->i", d, e2)
    cc_ = np.einsum("ij,ij->i", d, d) + a * a - rod * rod
    norm = np.hypot(ca_, cb_)
    theta = np.empty(6)
    for k in range(6):
        if abs(cc_[k]) > norm[k]:
            reason = "anchor out of reach of the crank"
            raise ReachError(k, f"{reason} (|C| = {abs(cc_[k]):.4g} > {norm[k]:.4g})")
        theta[k] = np.arctan2(cb_[k], ca_[k]) - np.arccos(cc_[k] / norm[k])
    theta = (theta + np.pi) % (2.0 * np.pi) - np.pi
    if check_range:
        check_crank_range(theta)
    return theta


def check_crank_range(theta: np.ndarray, limit: float = CRANK_LIMIT) -> None:
    """ReachError if a crank is outside the singularity-free range (-limit, limit) rad."""
    theta = np.asarray(theta, dtype=float)
    values = theta.tolist()  # scalar fast path: this runs on every plant step
    total = sum(values)  # NaN if any value is NaN (max/min would skip it)
    if total == total and max(values) < limit and min(values) > -limit:
        return
    for k, t in enumerate(theta):
        if not -limit < t < limit:
            raise ReachError(k, f"crank angle {t:.4f} rad outside (-{limit}, {limit}) rad")


def in_workspace(geom: RSSGeometry, pose: np.ndarray) -> bool:
    """True if the pose is reachable with every crank inside the actuator range."""
    try:
        inverse_kinematics(geom, pose)
    except ReachError:
        return False
    return True


def leg_jacobians(
    geom: RSSGeometry, pose: np.ndarray, theta: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Partials of the closure f_k = |P_k - C_k|^2 - L^2: (df/dX (6x6), df/dtheta (6, diagonal))."""
    e1, e2, _ = geom.crank_frames()
    anchors = platform_points(geom, pose)
    rel = anchors - np.asarray(pose[:3])
    w = angular_velocity_map(pose)
    r_pc = anchors - crank_tips(geom, theta)
    jx = np.zeros((6, 6))
    jx[:, :3] = 2.0 * r_pc
    # d(R p_k)/d phi_j = w_j x (R p_k), so r.(w_j x q) = w_j.(q x r)
    jx[:, 3:] = 2.0 * np.cross(rel, r_pc) @ w
    t = np.asarray(theta, dtype=float)[:, None]
    dtip = geom.crank_length * (-np.sin(t) * e1 + np.cos(t) * e2)
    jt = -2.0 * np.einsum("ij,ij->i", r_pc, dtip)
    return jx, jt


def inverse_jacobian(geom: RSSGeometry, pose: np.ndarray, theta: np.ndarray | None = None):
    """J_inv = dtheta/dX (6x6): theta_dot = J_inv X_dot. Task-space force F = J_inv^T tau."""
    if theta is None:
        theta = inverse_kinematics(geom, pose, check_range=False)
    jx, jt = leg_jacobians(geom, pose, theta)
    return -jx / jt[:, None]


def task_jacobian(geom: RSSGeometry, pose: np.ndarray, theta: np.ndarray | None = None):
    """dX/dtheta (6x6), the inverse of `inverse_jacobian`; singular at a singular pose."""
    return np.linalg.inv(inverse_jacobian(geom, pose, theta))


def forward_kinematics(
    geom: RSSGeometry,
    theta: np.ndarray,
    guess: np.ndarray | None = None,
    tol: float = 1e-14,
    max_iter: int = 50,
) -> np.ndarray:
    """Platform pose for crank angles, by Newton on the six closures from `guess` (home)."""
    x = geom.home_pose() if guess is None else np.array(guess, dtype=float)
    tips = crank_tips(geom, theta)
    for _ in range(max_iter):
        r_pc = platform_points(geom, x) - tips
        f = np.einsum("ij,ij->i", r_pc, r_pc) - geom.rod_length**2
        jx, _ = leg_jacobians(geom, x, theta)
        step = np.linalg.solve(jx, -f)
        x = x + step
        if np.max(np.abs(step)) < tol:
            return x
    raise ReachError(int(np.argmax(np.abs(f))), "forward kinematics did not converge")


def stage_transform(geom: RSSGeometry, pose: np.ndarray, stage_angle: float) -> np.ndarray:
    """4x4 transform of the stage table frame in the base frame (mandrel frame)."""
    r = euler_zyx_to_matrix(pose[3], pose[4], pose[5])
    t = np.eye(4)
    t[:3, :3] = r @ rot_z(stage_angle)
    t[:3, 3] = np.asarray(pose[:3]) + r @ np.array([0.0, 0.0, geom.stage_height])
    return t
