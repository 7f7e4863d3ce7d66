"""A planned joint trajectory: one or more polynomial segments on Chebyshev-Lobatto knots.

Each segment holds the knot values of q, qd and qdd (the decision variables of the NLP) over
[t0, t0 + h]; between knots it is their barycentric interpolant (eqs. 4.10-4.13) and the jerk
is (2 / h) D qdd (eq. 4.15). The collocation constraints make qd and qdd the derivatives of q's
polynomial to the solver's tolerance, so the samples are one consistent trajectory.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from planning.chebyshev import differentiation_matrix, interpolation_matrix, lobatto_points


@dataclass(frozen=True)
class Segment:
    """Knot values (n x 6 each) of one polynomial piece starting at t0 and lasting h."""

    t0: float
    h: float
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray

    def knot_times(self) -> np.ndarray:
        return self.t0 + 0.5 * self.h * (lobatto_points(len(self.q) - 1) + 1.0)


@dataclass(frozen=True)
class Samples:
    """A trajectory sampled at times t (n,): q, qd, qdd, jerk (n x 6 each)."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    jerk: np.ndarray


@dataclass(frozen=True)
class Trajectory:
    """Piecewise-polynomial joint trajectory from 0 to t_f (see module docstring)."""

    segments: tuple[Segment, ...]

    @property
    def t_f(self) -> float:
        last = self.segments[-1]
        return last.t0 + last.h

    def knot_times(self) -> np.ndarray:
        return np.concatenate([s.knot_times() for s in self.segments])

    def sample(self, t: np.ndarray) -> Samples:
        """q, qd, qdd and jerk at the times t (clipped to [0, t_f])."""
        t = np.clip(np.asarray(t, dtype=float), 0.0, self.t_f)
        out = {k: np.zeros((len(t), 6)) for k in ("q", "qd", "qdd", "jerk")}
        starts = np.array([s.t0 for s in self.segments])
        index = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(starts) - 1)
        for k, seg in enumerate(self.segments):
            rows = index == k
            if not rows.any():
                continue
            x = lobatto_points(len(seg.q) - 1)
            xi = np.clip(2.0 * (t[rows] - seg.t0) / seg.h - 1.0, -1.0, 1.0)
            e = interpolation_matrix(x, xi)
            d = differentiation_matrix(x)
            out["q"][rows] = e @ seg.q
            out["qd"][rows] = e @ seg.qd
            out["qdd"][rows] = e @ seg.qdd
            out["jerk"][rows] = (2.0 / seg.h) * (e @ (d @ seg.qdd))
        return Samples(t, out["q"], out["qd"], out["qdd"], out["jerk"])

    def dense(self, points: int = 2000) -> Samples:
        """`points` (>= 1000) uniform samples strictly inside the segments, shared equally,
        plus the segments' ends and every knot."""
        n = -(-max(points, 1000) // len(self.segments))
        grid = [np.linspace(s.t0, s.t0 + s.h, n + 2) for s in self.segments]
        return self.sample(np.unique(np.concatenate([*grid, self.knot_times()])))


def write_csv(path: Path, samples: Samples, torques: np.ndarray | None = None) -> Path:
    """CSV with header `time,q[1],...,q[6],qd[1],...,jerk[6][,tau[1],...]`, the layout the
    `table` unit kind plays (pick columns with its `columns` option, e.g. q[1]..q[6])."""
    path.parent.mkdir(parents=True, exist_ok=True)
    names = ["q", "qd", "qdd", "jerk"] + (["tau"] if torques is not None else [])
    blocks = [samples.q, samples.qd, samples.qdd, samples.jerk]
    if torques is not None:
        blocks.append(torques)
    header = ["time"] + [f"{n}[{j + 1}]" for n in names for j in range(6)]
    data = np.column_stack([samples.t, *blocks])
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows([repr(float(v)) for v in row] for row in data)
    return path
