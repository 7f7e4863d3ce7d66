"""Stage payload and static holding torques of the 6-RSS robot, in closed form (NumPy).

The holding torques at rest are what the robot's built-in PID applies to a robot resting at a
pose: the plant preloads its PID integral with them, the transformer (eq. 5.49) starts its
inversion from them and the task-space SMC's bumpless start aims at them. They are computed
here from the geometry alone, by virtual work, so the plant does not borrow the controllers'
CasADi model (the tests compare the two):

    V(X) = -m_p g . c_p(X) - m_s g . c_s(X) + m_c |g| (a / 2) sum_k sin theta_k(X)
    tau = J_inv^-T G_b(X) + m_c |g| (a / 2) cos theta,    G_b = d/dX of the first two terms

(rods massless; theta = IK(X); J_inv = dtheta/dX, F = J_inv^T tau; the crank term acts on the
cranks directly). c_p, c_s are the COMs of the platform and of the stage payload (table, chuck
and mandrel turned by the stage angle).
"""

from __future__ import annotations

import numpy as np

from afp_cell.mandrel import YMandrel, combine_inertias
from afp_cell.poses import rot_x, rot_y, rot_z
from afp_cell.rss_geometry import GRAVITY, RigidInertia, RSSGeometry
from afp_cell.rss_kinematics import inverse_jacobian, inverse_kinematics


def stage_payload(geom: RSSGeometry, mandrel: YMandrel) -> RigidInertia:
    """Stage table + chuck + mandrel as one rigid body in the stage table frame."""
    return combine_inertias([geom.stage_rotor, mandrel.inertia()])


def _rotation_partials(angles: np.ndarray) -> tuple[np.ndarray, ...]:
    """dR/dalpha, dR/dbeta, dR/dgamma of R = Rz(alpha) Ry(beta) Rx(gamma) (eq. 3.3)."""
    a, b, c = angles
    dz = np.array([[-np.sin(a), -np.cos(a), 0.0], [np.cos(a), -np.sin(a), 0.0], [0, 0, 0]])
    dy = np.array([[-np.sin(b), 0.0, np.cos(b)], [0, 0, 0], [-np.cos(b), 0.0, -np.sin(b)]])
    dx = np.array([[0, 0, 0], [0.0, -np.sin(c), -np.cos(c)], [0.0, np.cos(c), -np.sin(c)]])
    rz, ry, rx = rot_z(a), rot_y(b), rot_x(c)
    return dz @ ry @ rx, rz @ dy @ rx, rz @ ry @ dx


def static_crank_torques(
    geom: RSSGeometry, mandrel: YMandrel, pose: np.ndarray, stage: float = 0.0
) -> np.ndarray:
    """Crank torques holding the robot at rest at `pose` with the stage at `stage` (module
    docstring); ReachError if the pose is out of the workspace."""
    pose = np.asarray(pose, dtype=float)
    payload = stage_payload(geom, mandrel)
    # COMs in the platform frame E: the platform's own, and the payload's on the stage table
    c_p = geom.platform.com_array()
    c_s = np.array([0.0, 0.0, geom.stage_height]) + rot_z(stage) @ payload.com_array()
    weight = -GRAVITY  # = |g| z: V = m weight . c
    grad = np.zeros(6)
    grad[:3] = (geom.platform.mass + payload.mass) * weight
    moment = geom.platform.mass * c_p + payload.mass * c_s
    for j, d_r in enumerate(_rotation_partials(pose[3:6])):
        grad[3 + j] = weight @ (d_r @ moment)
    theta = inverse_kinematics(geom, pose, check_range=False)
    tau_body = np.linalg.solve(inverse_jacobian(geom, pose, theta).T, grad)
    crank = geom.crank_mass * weight[2] * geom.crank_com_distance() * np.cos(theta)
    return tau_body + crank
