"""The C-Track 780 model: where the dual camera stands, what it sees, and one measured frame.

One frame (one 29 Hz sample): the true body poses place each target's reflectors in the world;
a reflector counts only if both cameras see it (in front, inside the image, inside the
measuring volume), it faces both cameras (when the target has normals) and it is not marked
hidden (the occlusion hook). Pixel noise is added to the projections (eq. 3.1), the points are
triangulated, and the pose comes from the rigid fit (eqs. 3.2-3.4). Fewer than 3 usable or
collinear reflectors -> the target's sample is invalid (no pose is produced at all).

A frame is computed for all reflectors of all targets at once (one projection per camera, one
batched triangulation, one batched rigid fit): for ~20 points numpy's cost per call, not the
arithmetic, is what a frame costs.

Noise comes from the caller's numpy Generator; every frame draws the same amount of noise
(all reflectors, both cameras) whatever is visible, so the random stream never shifts. The
draws are, in target order, one (2 cameras, n reflectors, 2 image axes) block per target.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from afp_cell.poses import pose_to_transform
from plant_exudyn.photogrammetry import CameraConfig, DualCamera
from plant_exudyn.reflectors import COLLINEAR_TOL, ReflectorTarget, fit_rigid_batch, line_spread


@dataclass(frozen=True)
class SensorPlacement:
    """Pose of the sensor frame F_s in the world, given as a viewpoint (estimates, metres).

    The bar stands ~2.9 m from the middle of the cell, 1 m above it, looking at it; `up` fixes
    the roll (x_s horizontal, y_s pointing down).
    """

    position: tuple[float, float, float] = (1.0, -2.8, 1.8)
    look_at: tuple[float, float, float] = (1.0, 0.0, 0.8)
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)

    def transform(self) -> np.ndarray:
        """^wT_s, the 4x4 pose of F_s in the world frame."""
        p, q, up = (np.asarray(v, dtype=float) for v in (self.position, self.look_at, self.up))
        z = q - p
        if np.linalg.norm(z) < 1e-9:
            raise ValueError("sensor placement: look_at must differ from position")
        z /= np.linalg.norm(z)
        x = np.cross(z, up)
        if np.linalg.norm(x) < 1e-9:
            raise ValueError("sensor placement: 'up' must not be parallel to the viewing direction")
        x /= np.linalg.norm(x)
        t = np.eye(4)
        t[:3, :3] = np.column_stack([x, np.cross(z, x), z])
        t[:3, 3] = p
        return t


@dataclass(frozen=True)
class WorkingVolume:
    """Axis-aligned world box the robots' targets move in (estimate of the cell, metres)."""

    lower: tuple[float, float, float] = (0.2, -0.7, 0.2)
    upper: tuple[float, float, float] = (1.8, 0.7, 1.4)

    def grid(self, n: int = 6) -> np.ndarray:
        axes = [np.linspace(lo, hi, n) for lo, hi in zip(self.lower, self.upper, strict=True)]
        return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)


@dataclass(frozen=True)
class Frame:
    """One target's sample: ^sT_body (4x4) if valid, else None; how many reflectors were used;
    the true ^sT_body the sample was taken from (noise-free reference)."""

    transform: np.ndarray | None
    n_used: int
    true_transform: np.ndarray | None = None

    @property
    def valid(self) -> bool:
        return self.transform is not None


class CTrackSensor:
    """Dual camera + placement + reflector targets; `measure` turns true poses into frames.

    Stateless between frames (the caller owns the random generator and any holding of values).
    Construction rejects a layout whose cameras see none of the working volume.
    """

    def __init__(
        self,
        targets: Sequence[ReflectorTarget],
        camera: CameraConfig | None = None,
        placement: SensorPlacement | None = None,
        working_volume: WorkingVolume | None = None,
    ):
        if not targets:
            raise ValueError("sensor: at least one reflector target is needed")
        names = [t.name for t in targets]
        if len(set(names)) != len(names):
            raise ValueError(f"sensor: duplicate target names in {names}")
        self.targets = {t.name: t for t in targets}
        sizes = [t.size for t in targets]
        self._bounds = np.cumsum([0, *sizes])
        self._noise_index = _noise_index(sizes)
        self._model_points = np.concatenate([t.array for t in targets])
        self._models = np.split(self._model_points, self._bounds[1:-1])  # views, per target
        self.camera = DualCamera(camera)
        self.placement = placement or SensorPlacement()
        self.world_from_sensor = self.placement.transform()
        self.sensor_from_world = np.linalg.inv(self.world_from_sensor)
        self.working_volume = working_volume or WorkingVolume()
        self.coverage = self._coverage()
        if self.coverage == 0.0:
            raise ValueError(
                f"sensor: the camera layout (position {self.placement.position}, look_at "
                f"{self.placement.look_at}) sees nothing of the working volume "
                f"{self.working_volume.lower}..{self.working_volume.upper}: move or aim the bar"
            )

    def _coverage(self) -> float:
        """Fraction of a grid over the working volume that both cameras see."""
        pts = self.to_sensor(self.working_volume.grid())
        return float(np.mean(np.all(self.camera.seen(pts), axis=0)))

    def to_sensor(self, points_w: np.ndarray) -> np.ndarray:
        return points_w @ self.sensor_from_world[:3, :3].T + self.sensor_from_world[:3, 3]

    def usable(
        self, name: str, sensor_from_body: np.ndarray, hidden: np.ndarray | None
    ) -> np.ndarray:
        """(n,) mask of reflectors of `name` that both cameras see, face and that are not hidden."""
        target = self.targets[name]
        pts = target.array @ sensor_from_body[:3, :3].T + sensor_from_body[:3, 3]
        mask = np.all(self.camera.seen(pts), axis=0)
        self._restrict(target, mask, pts, sensor_from_body, hidden)
        return mask

    def _restrict(
        self,
        target: ReflectorTarget,
        mask: np.ndarray,
        pts: np.ndarray,
        sensor_from_body: np.ndarray,
        hidden: np.ndarray | None,
    ) -> None:
        """Clear (in place) the seen reflectors of `target` that face away or are hidden."""
        normals = target.normal_array
        if normals is not None:
            n_s = normals @ sensor_from_body[:3, :3].T
            to_cam = self.camera.centres[:, None, :] - pts[None, :, :]
            cos = np.einsum("nk,jnk->jn", n_s, to_cam) / np.linalg.norm(to_cam, axis=2)
            mask &= np.all(cos >= np.cos(target.max_incidence), axis=0)
        if hidden is not None:
            mask &= ~(np.asarray(hidden, dtype=float) > 0.5)

    def measure(
        self,
        true_poses: Mapping[str, np.ndarray],
        rng: np.random.Generator,
        pixel_noise: float | None = None,
        hidden: Mapping[str, np.ndarray] | None = None,
    ) -> dict[str, Frame]:
        """One frame for every target, from true world poses [x, y, z, alpha, beta, gamma]."""
        sigma = self.camera.config.pixel_noise if pixel_noise is None else float(pixel_noise)
        hidden = hidden or {}
        noise = (rng.standard_normal(self._noise_index.size) * sigma)[self._noise_index]
        targets = list(self.targets.values())
        t_sb = [
            self.sensor_from_world @ pose_to_transform(np.asarray(true_poses[t.name], float))
            for t in targets
        ]
        pts = [m @ t[:3, :3].T + t[:3, 3] for m, t in zip(self._models, t_sb, strict=True)]
        pts_s = np.concatenate(pts) if len(pts) > 1 else pts[0]
        pts_c = self.camera.to_camera(pts_s)
        uv = self.camera.image(pts_c)
        mask = np.all(self.camera.visible(pts_s, pts_c, uv), axis=0)
        counts, valid = self._select(mask, pts, t_sb, hidden)
        fits = iter(())
        if any(valid):
            measured = self.camera.triangulate(uv[:, mask] + noise[:, mask])
            sizes = [n for n, ok in zip(counts, valid, strict=True) if ok]
            fits = iter(fit_rigid_batch(self._model_points[mask], measured, sizes))
        return {
            t.name: Frame(next(fits) if ok else None, n, t_sb[k])
            for k, (t, ok, n) in enumerate(zip(targets, valid, counts, strict=True))
        }

    def _select(
        self,
        mask: np.ndarray,
        pts: list[np.ndarray],
        t_sb: list[np.ndarray],
        hidden: Mapping[str, np.ndarray],
    ) -> tuple[list[int], list[bool]]:
        """Reflectors used per target and whether each target yields a pose; `mask` (all seen
        reflectors, stacked) is narrowed in place to the used reflectors of valid targets."""
        counts, valid = [], []
        for k, target in enumerate(self.targets.values()):
            used = mask[self._bounds[k] : self._bounds[k + 1]]  # a view: edits reach `mask`
            self._restrict(target, used, pts[k], t_sb[k], hidden.get(target.name))
            n = int(np.count_nonzero(used))
            # the full set passed the collinearity check at construction
            ok = n == target.size or (
                n >= 3 and line_spread(self._models[k][used]) >= COLLINEAR_TOL
            )
            if not ok:
                used[:] = False
            counts.append(n)
            valid.append(ok)
        return counts, valid


def _noise_index(sizes: list[int]) -> np.ndarray:
    """(2, n, 2) indices into one frame's flat noise draw: the per-target (2, n_k, 2) blocks side
    by side in target order. The same numbers reach the same reflectors as drawing block by
    block, since numpy's Generator fills an array element by element from one stream."""
    blocks, start = [], 0
    for n in sizes:
        blocks.append(np.arange(start, start + 4 * n).reshape(2, n, 2))
        start += 4 * n
    return np.concatenate(blocks, axis=1)
