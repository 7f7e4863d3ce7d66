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

from afp_cell.poses import rot_y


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
        self._principal = np.array([w / 2.0, h / 2.0])
        self._image_size = np.array([float(w), float(h)])
        self._volume_half_xy = np.array([c.volume_width / 2, c.volume_height / 2])
        # Gauss-Newton constants: rows R_sc[:, a]^T (a = x, y) and R_sc[:, z]^T of each camera.
        self._rot_xy = self.rotations[:, :, :2].swapaxes(1, 2).copy()  # (2, 2, 3)
        self._rot_z = self.rotations[:, None, :, 2].copy()  # (2, 1, 3)

    def to_camera(self, points_s: np.ndarray) -> np.ndarray:
        """Points in F_s (n, 3) -> camera coordinates (2, n, 3): p_c = R_sc^T (p_s - c_j)."""
        return (points_s[None, :, :] - self.centres[:, None, :]) @ self.rotations

    def image(self, points_c: np.ndarray) -> np.ndarray:
        """Image coordinates (2, n, 2) of camera coordinates (2, n, 3) (eq. 3.1)."""
        z = points_c[..., 2:3]
        z = np.where(np.abs(z) < 1e-12, 1e-12, z)
        return self.config.focal_px * points_c[..., :2] / z + self._principal

    def project(self, points_s: np.ndarray) -> np.ndarray:
        """Image coordinates (2, n, 2) of points in F_s (eq. 3.1); meaningless behind a camera."""
        return self.image(self.to_camera(points_s))

    def in_volume(self, points_s: np.ndarray) -> np.ndarray:
        """(n,) True where a point lies inside the measuring-volume box."""
        lo, hi = self.config.volume_depth
        z = points_s[:, 2]
        return (
            np.all(np.abs(points_s[:, :2]) <= self._volume_half_xy, axis=1) & (z >= lo) & (z <= hi)
        )

    def seen(self, points_s: np.ndarray) -> np.ndarray:
        """(2, n) True where camera j sees point n: in front, in its image, in the volume."""
        pc = self.to_camera(points_s)
        return self.visible(points_s, pc, self.image(pc))

    def visible(self, points_s: np.ndarray, points_c: np.ndarray, uv: np.ndarray) -> np.ndarray:
        """`seen` from precomputed camera coordinates and image coordinates (no recomputation)."""
        in_front = points_c[..., 2] > self.config.near
        in_image = np.all((uv >= 0.0) & (uv <= self._image_size), axis=2)
        return in_front & in_image & self.in_volume(points_s)[None, :]

    def triangulate(self, uv: np.ndarray) -> np.ndarray:
        """Points in F_s (n, 3) from image coordinates (2, n, 2) of both cameras.

        Linear (DLT) triangulation: the homogeneous point X = (x, 1) solves u M_j[2] - M_j[0] = 0
        and v M_j[2] - M_j[1] = 0 for j = 1, 2 (eq. 3.1 rearranged) in the total-least-squares
        sense (rows normalised; X the smallest right singular vector of the 4x4 system), then
        optionally refined by two Gauss-Newton steps on the reprojection error, which converge
        to the maximum-likelihood point for Gaussian pixel noise. All points are solved at once
        (batched 3x3 algebra, no SVD per point).
        """
        m = self.projections
        a = uv[..., None] * m[:, None, 2:3, :] - m[:, None, :2, :]  # (2, n, 2, 4)
        a = a.transpose(1, 0, 2, 3).reshape(-1, 4, 4)
        a /= np.sqrt(np.einsum("nij,nij->ni", a, a))[..., None]
        # Refined, Gauss-Newton starts from the plain least-squares x: it lies ~1e-7..1e-6 m
        # from the singular-vector point at the default noise, and two steps take both starts
        # to the same point to round-off.
        points = _smallest_singular_point(a, sweeps=0 if self.config.refine else 2)
        if self.config.refine:
            uv_n = uv.transpose(1, 0, 2).reshape(-1, 4, 1)  # (n, [u_1, v_1, u_2, v_2], 1)
            for _ in range(2):
                points = self._gauss_newton(points, uv_n)
        return points

    def _gauss_newton(self, points: np.ndarray, uv_n: np.ndarray) -> np.ndarray:
        """One Gauss-Newton step on the stacked reprojection residual (n, 4) of both cameras.

        Laid out point-major, (n, camera, axis), so the residual and Jacobian stack without
        copies. d(u, v)/d p_s = f/z (R_sc[:, a]^T - (p_c[a] / z) R_sc[:, z]^T), a = x, y.
        """
        d = points[:, None, :] - self.centres  # (n, 2, 3)
        pc = (d[:, :, None, :] @ self.rotations)[:, :, 0, :]  # (n, 2, 3) camera coordinates
        fz = self.config.focal_px / pc[..., 2:3]  # (n, 2, 1)
        q = pc[..., :2] / pc[..., 2:3]  # (n, 2, 2) normalised image coordinates
        res = (self.config.focal_px * q + self._principal).reshape(-1, 4, 1) - uv_n
        jac = (fz[..., None] * (self._rot_xy - q[..., None] * self._rot_z)).reshape(-1, 4, 3)
        jac_t = jac.swapaxes(1, 2)
        return points - np.linalg.solve(jac_t @ jac, jac_t @ res)[..., 0]


def _smallest_singular_point(a: np.ndarray, sweeps: int = 2) -> np.ndarray:
    """x of the unit vector X ~ (x, 1) minimising |a X| for a stack of 4x4 systems a (n, 4, 4).

    Stationarity of |a X|^2 / |X|^2 gives (G - lam I) x = -b with G = A^T A, b = A^T a_4,
    A = a[:, :, :3] and lam = |a X|^2 / |X|^2 the smallest eigenvalue of a^T a. Starting from
    the least-squares x (lam = 0, sweeps = 0), each sweep of the fixed point x = x_ls + lam G^-1 x
    contracts the error by lam |G^-1| (~1e-8 at the default pixel noise, growing with its
    square); two sweeps reach the SVD solution to round-off. Exact for noise-free image points.
    """
    big_a, a4 = a[..., :3], a[..., 3:4]
    big_a_t = big_a.swapaxes(1, 2)
    gram = big_a_t @ big_a
    if sweeps == 0:
        return -np.linalg.solve(gram, big_a_t @ a4)[..., 0]
    g_inv = np.linalg.inv(gram)
    x_ls = -(g_inv @ (big_a_t @ a4))  # (n, 3, 1)
    x = x_ls
    for _ in range(sweeps):
        r = big_a @ x + a4  # (n, 4, 1)
        x_t = x.swapaxes(1, 2)
        lam = (r.swapaxes(1, 2) @ r) / (1.0 + x_t @ x)
        x = x_ls + lam * (g_inv @ x)
    return x[..., 0]
