"""Dual pinhole camera of the photogrammetry sensor (C-Track 780): projection and triangulation.

Frames: the sensor frame F_s sits at the middle of the camera bar, x along the bar (to the
right), y down, z forward (towards the cell). Each camera frame has the same axes convention
(z = optical axis); the cameras sit at x = -b/2 and x = +b/2 and are turned about y (toe-in) so
that their optical axes meet at the convergence distance. A point ^sP in F_s projects to
^mP_j = B_j ^mT_j ^sP (eq. 3.1), with B_j the intrinsic matrix and ^mT_j the camera pose.

The numbers below are estimates (the vendor publishes neither the focal length nor the
baseline): a ~0.8 m bar, ~2400 px focal length, 2048 x 1536 px images, 0.05 px noise.
The measuring volume (7.8 m^3, vendor figure) is modelled as a box in F_s:
2.0 m wide (x) x 1.5 m high (y) x 2.6 m deep (z from 1.6 m to 4.2 m).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from plant_exudyn.poses import rot_y


@dataclass(frozen=True)
class CameraConfig:
    """Geometry and noise of the dual camera (all values are estimates, see module docstring)."""

    baseline: float = 0.8  # m, distance between the two optical centres
    focal_px: float = 2400.0  # px, focal length in pixels (both axes)
    image_size: tuple[int, int] = (2048, 1536)  # px, (width, height)
    convergence: float = 3.0  # m, distance along z_s where the optical axes meet
    pixel_noise: float = 0.05  # px, standard deviation of each image coordinate
    near: float = 0.3  # m, points closer than this to a camera (along its axis) are unseen
    volume_width: float = 2.0  # m, measuring-volume box extent along x_s
    volume_height: float = 1.5  # m, along y_s
    volume_depth: tuple[float, float] = (1.6, 4.2)  # m, range along z_s
    refine: bool = True  # refine the linear triangulation by Gauss-Newton on reprojection

    def __post_init__(self) -> None:
        if self.baseline <= 0 or self.focal_px <= 0 or self.convergence <= 0:
            raise ValueError("camera: baseline, focal_px and convergence must be positive")
        if self.pixel_noise < 0:
            raise ValueError(f"camera: pixel_noise must be >= 0, got {self.pixel_noise}")
        lo, hi = self.volume_depth
        if not 0 < lo < hi:
            raise ValueError(f"camera: volume_depth must be 0 < near < far, got {lo}, {hi}")

    @property
    def volume(self) -> float:
        """Measuring volume (m^3) of the box model."""
        lo, hi = self.volume_depth
        return self.volume_width * self.volume_height * (hi - lo)


class DualCamera:
    """Two calibrated pinhole cameras on a bar; projects, checks visibility, triangulates.

    Stateless after construction; all methods are vectorised over points (arrays (n, 3)).
    """

    def __init__(self, config: CameraConfig | None = None):
        self.config = c = config or CameraConfig()
        w, h = c.image_size
        self.intrinsics = np.array(
            [[c.focal_px, 0.0, w / 2.0], [0.0, c.focal_px, h / 2.0], [0, 0, 1]]
        )
        toe = np.arctan2(c.baseline / 2.0, c.convergence)
        # Camera j: position in F_s and rotation R_sc (camera axes in F_s).
        self.centres = np.array([[-c.baseline / 2.0, 0.0, 0.0], [c.baseline / 2.0, 0.0, 0.0]])
        self.rotations = np.stack([rot_y(toe), rot_y(-toe)])
        # ^mT_j maps F_s to camera j: p_c = R_sc^T (p_s - c_j); projection matrix B_j ^mT_j.
        self.projections = np.stack(
            [
                self.intrinsics @ np.hstack([r.T, -(r.T @ ctr)[:, None]])
                for r, ctr in zip(self.rotations, self.centres, strict=True)
            ]
        )

    def to_camera(self, points_s: np.ndarray) -> np.ndarray:
        """Points in F_s (n, 3) -> camera coordinates (2, n, 3)."""
        d = points_s[None, :, :] - self.centres[:, None, :]
        return np.einsum("jki,jnk->jni", self.rotations, d)

    def project(self, points_s: np.ndarray) -> np.ndarray:
        """Image coordinates (2, n, 2) of points in F_s (eq. 3.1); meaningless behind a camera."""
        pc = self.to_camera(points_s)
        f = self.config.focal_px
        w, h = self.config.image_size
        z = np.where(np.abs(pc[..., 2]) < 1e-12, 1e-12, pc[..., 2])
        return np.stack([f * pc[..., 0] / z + w / 2.0, f * pc[..., 1] / z + h / 2.0], axis=-1)

    def in_volume(self, points_s: np.ndarray) -> np.ndarray:
        """(n,) True where a point lies inside the measuring-volume box."""
        c = self.config
        lo, hi = c.volume_depth
        x, y, z = points_s[:, 0], points_s[:, 1], points_s[:, 2]
        return (
            (np.abs(x) <= c.volume_width / 2)
            & (np.abs(y) <= c.volume_height / 2)
            & (z >= lo)
            & (z <= hi)
        )

    def seen(self, points_s: np.ndarray) -> np.ndarray:
        """(2, n) True where camera j sees point n: in front, in its image, in the volume."""
        pc = self.to_camera(points_s)
        uv = self.project(points_s)
        w, h = self.config.image_size
        in_front = pc[..., 2] > self.config.near
        in_image = (uv[..., 0] >= 0) & (uv[..., 0] <= w) & (uv[..., 1] >= 0) & (uv[..., 1] <= h)
        return in_front & in_image & self.in_volume(points_s)[None, :]

    def triangulate(self, uv: np.ndarray) -> np.ndarray:
        """Points in F_s (n, 3) from image coordinates (2, n, 2) of both cameras.

        Linear (DLT) triangulation: the homogeneous point X solves u M_j[2] - M_j[0] = 0 and
        v M_j[2] - M_j[1] = 0 for j = 1, 2 (eq. 3.1 rearranged) in the least-squares sense
        (smallest right singular vector, rows normalised). Optionally refined by Gauss-Newton
        on the reprojection error, which is the maximum-likelihood point for Gaussian pixel noise.
        """
        m = self.projections
        rows = []
        for j in range(2):
            rows.append(uv[j, :, 0:1] * m[j, 2] - m[j, 0])
            rows.append(uv[j, :, 1:2] * m[j, 2] - m[j, 1])
        a = np.stack(rows, axis=1)  # (n, 4, 4)
        a /= np.linalg.norm(a, axis=2, keepdims=True)
        _, _, vt = np.linalg.svd(a)
        xh = vt[:, -1, :]
        points = xh[:, :3] / xh[:, 3:4]
        if self.config.refine:
            for _ in range(2):
                points = self._gauss_newton(points, uv)
        return points

    def _gauss_newton(self, points: np.ndarray, uv: np.ndarray) -> np.ndarray:
        """One Gauss-Newton step on the stacked reprojection residual of both cameras."""
        f = self.config.focal_px
        pc = self.to_camera(points)  # (2, n, 3)
        z = pc[..., 2]
        res = (self.project(points) - uv).transpose(1, 0, 2).reshape(-1, 4)  # (n, 4)
        # d(u, v)/d p_c, then chain with d p_c / d p_s = R_sc^T.
        jac_c = np.zeros(pc.shape[:2] + (2, 3))
        jac_c[..., 0, 0] = f / z
        jac_c[..., 0, 2] = -f * pc[..., 0] / z**2
        jac_c[..., 1, 1] = f / z
        jac_c[..., 1, 2] = -f * pc[..., 1] / z**2
        jac = np.einsum("jnak,jik->jnai", jac_c, self.rotations)  # (2, n, 2, 3)
        jac = jac.transpose(1, 0, 2, 3).reshape(-1, 4, 3)
        jtj = np.einsum("nai,naj->nij", jac, jac)
        jtr = np.einsum("nai,na->ni", jac, res)
        return points - np.linalg.solve(jtj, jtr[..., None])[..., 0]
