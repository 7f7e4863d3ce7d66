"""Reflector targets fixed in a body frame, and the rigid pose fit of eqs. 3.2-3.4.

A target is a set of retro-reflective points ^{es}P_i in its body frame. The sensor triangulates
them in F_s (^sP_i); the body pose ^sT_es is the rigid transform that maps one set onto the
other in the least-squares sense (eq. 3.4 for all i), solved in closed form by the SVD method
of Kabsch / Arun-Horn with a reflection guard. At least three non-collinear points make the
solution unique (the thesis' remark after eq. 3.4).

Default geometries are estimates (section 5.6.3 gives only the counts: 12 reflectors on the
parallel robot's platform, 7 on its base; the serial robot's AFP head carries a set of 8 here).
They are spread widely because the rotation error times the lever arm dominates the error.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

COLLINEAR_TOL = 1e-3  # m, minimum RMS distance of the points from their best-fit line


def line_spread(points: np.ndarray) -> float:
    """RMS distance (m) of points from their best-fit line; ~0 for collinear points."""
    if len(points) < 2:
        return 0.0
    s = np.linalg.svd(points - points.mean(axis=0), compute_uv=False)
    return float(np.sqrt(np.sum(s[1:] ** 2) / len(points)))


@dataclass(frozen=True)
class ReflectorTarget:
    """Reflector points (n, 3) in a body frame, optionally with outward normals (n, 3).

    `normals` enable the facing test: a camera sees a reflector only within `max_incidence`
    (rad) of its normal. Construction rejects fewer than 3 points and (near-)collinear sets.
    """

    name: str
    points: tuple[tuple[float, float, float], ...]
    normals: tuple[tuple[float, float, float], ...] | None = None
    max_incidence: float = np.deg2rad(70.0)

    def __post_init__(self) -> None:
        pts = np.asarray(self.points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise ValueError(f"target {self.name!r}: points must be a list of [x, y, z]")
        if len(pts) < 3:
            raise ValueError(
                f"target {self.name!r}: {len(pts)} reflector(s); a pose needs at least 3 "
                "non-collinear reflectors (eqs. 3.2-3.4)"
            )
        spread = line_spread(pts)
        if spread < COLLINEAR_TOL:
            raise ValueError(
                f"target {self.name!r}: reflectors are (nearly) collinear (RMS distance from "
                f"their line {spread:.2e} m < {COLLINEAR_TOL} m); the rotation about that line "
                "is not observable"
            )
        if self.normals is not None:
            nrm = np.asarray(self.normals, dtype=float)
            if nrm.shape != pts.shape or np.any(np.linalg.norm(nrm, axis=1) < 1e-9):
                raise ValueError(f"target {self.name!r}: need one non-zero normal per reflector")

    @property
    def array(self) -> np.ndarray:
        return np.asarray(self.points, dtype=float)

    @property
    def normal_array(self) -> np.ndarray | None:
        if self.normals is None:
            return None
        n = np.asarray(self.normals, dtype=float)
        return n / np.linalg.norm(n, axis=1, keepdims=True)

    @property
    def size(self) -> int:
        return len(self.points)


def fit_rigid(model: np.ndarray, measured: np.ndarray) -> np.ndarray:
    """4x4 transform T minimising sum |T model_i - measured_i|^2 (eqs. 3.2-3.4; Kabsch/Horn)."""
    return fit_rigid_batch(model, measured, [len(model)])[0]


def fit_rigid_batch(model: np.ndarray, measured: np.ndarray, counts: Sequence[int]) -> np.ndarray:
    """(k, 4, 4): fit_rigid of k point sets stacked in model/measured (n, 3), set i holding
    counts[i] consecutive rows; one batched SVD for all sets.

    T_i maps the model points onto the measured ones in the least-squares sense (eq. 3.4 for
    all points of the set). The sign correction d = det(V U^T) keeps R a proper rotation when
    noise or a planar set would otherwise make the SVD solution a reflection.
    """
    n = np.asarray(counts)
    starts = np.concatenate([[0], np.cumsum(n)[:-1]])
    mc = np.add.reduceat(model, starts, axis=0) / n[:, None]  # (k, 3) centroids
    sc = np.add.reduceat(measured, starts, axis=0) / n[:, None]
    dm = model - np.repeat(mc, n, axis=0)
    ds = measured - np.repeat(sc, n, axis=0)
    cross = np.add.reduceat(dm[:, :, None] * ds[:, None, :], starts, axis=0)  # (k, 3, 3)
    u, _, vt = np.linalg.svd(cross)
    v, u_t = vt.swapaxes(1, 2), u.swapaxes(1, 2)
    d = np.sign(np.linalg.det(v @ u_t))
    d[d == 0] = 1.0
    v[:, :, 2] *= d[:, None]  # V diag(1, 1, d)
    r = v @ u_t
    t = np.zeros((len(counts), 4, 4))
    t[:, :3, :3] = r
    t[:, :3, 3] = sc - (r @ mc[..., None])[..., 0]
    t[:, 3, 3] = 1.0
    return t


def _ring(n: int, radius: float, heights: tuple[float, ...], phase: float = 0.0) -> list:
    ang = phase + 2.0 * np.pi * np.arange(n) / n
    return [
        (radius * np.cos(a), radius * np.sin(a), heights[i % len(heights)])
        for i, a in enumerate(ang)
    ]


def default_target(name: str) -> ReflectorTarget:
    """Estimated reflector layouts: 'serial_ee' (AFP head), 'platform' (12), 'base' (7)."""
    if name == "serial_ee":
        pts = [
            (0.15, 0.12, 0.00),
            (-0.15, 0.12, 0.02),
            (-0.15, -0.12, 0.00),
            (0.15, -0.12, 0.02),
            (0.10, 0.00, 0.12),
            (-0.10, 0.05, 0.10),
            (0.00, -0.10, 0.15),
            (0.05, 0.08, -0.08),
        ]
    elif name == "platform":
        pts = _ring(12, 0.22, (0.0, 0.03))
    elif name == "base":
        pts = _ring(7, 0.45, (0.0,), phase=0.2)
    else:
        raise ValueError(
            f"no default reflector layout for target {name!r} (known: serial_ee, platform, "
            "base); give its points explicitly"
        )
    return ReflectorTarget(name, tuple((float(p[0]), float(p[1]), float(p[2])) for p in pts))
