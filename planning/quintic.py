"""The rest-to-rest quintic: the optimum of eq. 4.2 when no constraint is active.

q(t) = q0 + (qf - q0) s(t / t_f), s = 10 x^3 - 15 x^4 + 6 x^5 (zero velocity and acceleration at
both ends, eq. 4.6). Its jerk integral is int_0^tf qddd^T R qddd dt = 720 sum_i R_i dq_i^2 / t_f^5,
so eq. 4.2 is minimal at t_f = (5 (1 - lambda) 720 sum_i R_i dq_i^2 / lambda)^(1/6). It is the
planner's exact test and its best initial guess.
"""

from __future__ import annotations

import numpy as np

from planning.limits import JointLimits

#: peaks of s', s'', s''' over [0, 1]
PEAK_VELOCITY = 1.875
PEAK_ACCELERATION = 10.0 / np.sqrt(3.0)
PEAK_JERK = 60.0


def optimal_time(q0, qf, lam: float, r=None) -> float:
    """Closed-form t_f of the unconstrained optimum (see module docstring)."""
    dq = np.asarray(qf, float) - np.asarray(q0, float)
    r = np.ones(6) if r is None else np.asarray(r, float)
    return float((5.0 * (1.0 - lam) * 720.0 * float(r @ dq**2) / lam) ** (1.0 / 6.0))


def jerk_integral(q0, qf, t_f: float, r=None) -> float:
    dq = np.asarray(qf, float) - np.asarray(q0, float)
    r = np.ones(6) if r is None else np.asarray(r, float)
    return 720.0 * float(r @ dq**2) / t_f**5


def feasible_time(q0, qf, limits: JointLimits) -> float:
    """Shortest t_f at which the quintic keeps velocity, acceleration and jerk inside limits."""
    dq = np.abs(np.asarray(qf, float) - np.asarray(q0, float))
    t_v = PEAK_VELOCITY * dq / limits.array("qd_max")
    t_a = np.sqrt(PEAK_ACCELERATION * dq / limits.array("qdd_max"))
    t_j = np.cbrt(PEAK_JERK * dq / limits.array("jerk_max"))
    return float(max(t_v.max(), t_a.max(), t_j.max()))


def profile(q0, qf, t_f: float, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """q, qd, qdd (len(t) x 6) of the quintic at the times t."""
    x = np.clip(np.asarray(t, float) / t_f, 0.0, 1.0)[:, None]
    dq = (np.asarray(qf, float) - np.asarray(q0, float))[None, :]
    s = 10 * x**3 - 15 * x**4 + 6 * x**5
    sd = (30 * x**2 - 60 * x**3 + 30 * x**4) / t_f
    sdd = (60 * x - 180 * x**2 + 120 * x**3) / t_f**2
    return np.asarray(q0, float)[None, :] + dq * s, dq * sd, dq * sdd


def jerk(q0, qf, t_f: float, t: np.ndarray) -> np.ndarray:
    """Jerk (len(t) x 6) of the quintic at the times t."""
    x = np.clip(np.asarray(t, float) / t_f, 0.0, 1.0)[:, None]
    dq = (np.asarray(qf, float) - np.asarray(q0, float))[None, :]
    return dq * (60 - 360 * x + 360 * x**2) / t_f**3
