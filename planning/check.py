"""Dense check of a planned trajectory against every limit, between the knots too.

The NLP enforces the limits only at the knots; between them a polynomial can overshoot (with 10
knots none falls at mid-time, where a rest-to-rest velocity peaks). This samples the trajectory
at 2000 points (>= 1000) plus the knots, computes the torques with the full dynamics (eq. 4.1)
and the torque rates by the exact chain rule, and reports for each quantity and joint the peak as a
fraction of its limit (<= 1 holds).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planning.dynamics import RobotModel
from planning.limits import QUANTITIES, JointLimits
from planning.trajectory import Samples, Trajectory


@dataclass(frozen=True)
class DenseCheck:
    """Peak |x_j| / limit_j per quantity (6 each), where it peaks, and the samples used."""

    ratios: dict[str, np.ndarray]
    times: dict[str, np.ndarray]
    position_violation: float  # rad outside [q_min, q_max] at worst (0 if inside)
    samples: Samples
    torques: np.ndarray
    torque_rates: np.ndarray

    @property
    def n_points(self) -> int:
        return len(self.samples.t)

    def worst(self) -> tuple[str, int, float, float]:
        """(quantity, joint 1-6, ratio, time) of the largest ratio."""
        name = max(self.ratios, key=lambda k: float(self.ratios[k].max()))
        j = int(np.argmax(self.ratios[name]))
        return name, j + 1, float(self.ratios[name][j]), float(self.times[name][j])

    def holds(self, tol: float = 1e-6) -> bool:
        """Every limit held at every sample (to a relative `tol`)."""
        return self.position_violation <= tol and self.worst()[2] <= 1.0 + tol

    def summary(self) -> str:
        parts = [f"{k} {float(v.max()):.3f}" for k, v in self.ratios.items()]
        return f"peak / limit over {self.n_points} points: " + ", ".join(parts)


def dense_check(
    trajectory: Trajectory, model: RobotModel, limits: JointLimits, points: int = 2000
) -> DenseCheck:
    """Check `trajectory` at `points` (>= 1000) samples between knots, and at the knots."""
    return check_samples(trajectory.dense(points), model, limits)


def check_samples(s: Samples, model: RobotModel, limits: JointLimits) -> DenseCheck:
    """Check any sampled trajectory (a planner's or another tool's) against `limits`."""
    tau = model.torques(s.q, s.qd, s.qdd)
    rate = model.torque_rates(s.q, s.qd, s.qdd, s.jerk)
    values = {
        "velocity": s.qd,
        "acceleration": s.qdd,
        "jerk": s.jerk,
        "torque": tau,
        "torque rate": rate,
    }
    ratios, times = {}, {}
    for name in QUANTITIES:
        r = np.abs(values[name]) / limits.bound(name)
        k = np.argmax(r, axis=0)
        ratios[name] = r[k, np.arange(6)]
        times[name] = s.t[k]
    below = np.max(limits.array("q_min") - s.q)
    above = np.max(s.q - limits.array("q_max"))
    return DenseCheck(ratios, times, float(max(0.0, below, above)), s, tau, rate)
