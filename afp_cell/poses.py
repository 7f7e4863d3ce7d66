"""Pose conventions shared by every plant, the sensor and the controllers.

A pose is [x, y, z, alpha, beta, gamma]: position (m) and Z-Y-X Euler angles (rad) with
R = Rz(alpha) @ Ry(beta) @ Rx(gamma), the convention of the thesis' eq. 3.3. Where a law needs
another convention (eq. 5.1 belongs to X-Y-Z), it converts explicitly through the rotation matrix.
"""

from __future__ import annotations

import math

import numpy as np


def rot_x(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def euler_zyx_to_matrix(alpha: float, beta: float, gamma: float) -> np.ndarray:
    """R = Rz(alpha) Ry(beta) Rx(gamma) (eq. 3.3)."""
    return rot_z(alpha) @ rot_y(beta) @ rot_x(gamma)


def matrix_to_euler_zyx(r: np.ndarray) -> np.ndarray:
    """Inverse of euler_zyx_to_matrix, beta in [-pi/2, pi/2]; [alpha, beta, gamma]."""
    (r00, _, _), (r10, _, _), (r20, r21, r22) = r.tolist()  # plain floats: cheap scalar math
    beta = math.atan2(-r20, math.hypot(r00, r10))
    return np.array([math.atan2(r10, r00), beta, math.atan2(r21, r22)])


def pose_to_transform(pose: np.ndarray) -> np.ndarray:
    """[x, y, z, alpha, beta, gamma] -> 4x4 homogeneous transform (R of eq. 3.3, written out
    in scalar math: it runs for every tracked body at every camera frame)."""
    x, y, z, a, b, g = np.asarray(pose, dtype=float).tolist()
    ca, sa, cb, sb, cg, sg = (
        math.cos(a),
        math.sin(a),
        math.cos(b),
        math.sin(b),
        math.cos(g),
        math.sin(g),
    )
    return np.array(
        [
            [ca * cb, ca * sb * sg - sa * cg, ca * sb * cg + sa * sg, x],
            [sa * cb, sa * sb * sg + ca * cg, sa * sb * cg - ca * sg, y],
            [-sb, cb * sg, cb * cg, z],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def transform_to_pose(t: np.ndarray) -> np.ndarray:
    """4x4 homogeneous transform -> [x, y, z, alpha, beta, gamma]."""
    return np.concatenate([t[:3, 3], matrix_to_euler_zyx(t[:3, :3])])


def wrap_angle(a: np.ndarray | float) -> np.ndarray:
    """Wrap angles to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi
