"""The time-jerk optimal control problem (eqs. 4.2-4.6) transcribed into an NLP (eqs. 4.7-4.20).

Decision variables: the final time t_f and, at every knot of every segment, q, qd, qdd, the
jerk normalised by its limit, the torque normalised by its limit u = tau / tau_max and the torque
rate normalised by its limit. Making them explicit keeps each nonlinear constraint local to one
knot (the dynamics of eq. 4.3 become u_k = tau(q_k, qd_k, qdd_k) / tau_max, one RNEA per knot),
turns every limit of eq. 4.5 into a simple bound, and leaves only linear couplings between knots.

With S segments of N + 1 Chebyshev-Lobatto knots, each lasting h = t_f / S (S = 1 is the
thesis' global polynomial), the differentiation of eq. 4.15 multiplied by h (so it is linear):
  2 D q = h qd,  2 D qd = h qdd,  2 D qdd = h jerk_max j,  2 D u = h (tau_rate_max / tau_max) r;
- position, velocity, acceleration, jerk, torque and torque-rate limits (eq. 4.5) as bounds on
  the knot values (the dense back-off scales them between solves, no rebuild);
- rest-to-rest boundary conditions (eq. 4.6) as equal lower and upper bounds;
- continuity of q, qd, qdd where two segments meet (jerk and torque rate may jump there);
- cost (eq. 4.2): lambda t_f + (1 - lambda) sum_s (h / 2) sum_i R_i jerk_i^T W jerk_i, the jerk
  integral EXACT through the mass matrix W (see `chebyshev`), not eq. 4.17's Clenshaw-Curtis sum.
Parameters (changeable without rebuilding): lambda and R.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from planning.chebyshev import differentiation_matrix, lobatto_points, mass_matrix
from planning.dynamics import RobotModel
from planning.limits import JointLimits

#: variables per knot: q, qd, qdd, jerk / jerk_max, u = tau / tau_max, tau_dot / tau_rate_max
PER_KNOT = 36


@dataclass
class Transcription:
    """The NLP dict for `ca.nlpsol` plus the layout needed to fill bounds and read results."""

    nlp: dict
    knots: int
    segments: int
    n_g: int
    groups: list[tuple[str, int, int]]  # (family, start, stop) rows of g

    @property
    def n_x(self) -> int:
        return 1 + self.segments * self.knots * PER_KNOT

    def node_slice(self, segment: int, knot: int) -> slice:
        start = 1 + (segment * self.knots + knot) * PER_KNOT
        return slice(start, start + PER_KNOT)

    def unpack(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        """(t_f, values[segment, knot, 24])."""
        x = np.asarray(x, dtype=float).ravel()
        return float(x[0]), x[1:].reshape(self.segments, self.knots, PER_KNOT)

    def pack(self, t_f: float, values: np.ndarray) -> np.ndarray:
        return np.concatenate([[t_f], np.asarray(values, dtype=float).ravel()])


def transcribe(model: RobotModel, limits: JointLimits, knots: int, segments: int) -> Transcription:
    """Build the NLP of the module docstring for `knots` (N + 1) knots per segment."""
    x_nodes = lobatto_points(knots - 1)
    d = ca.DM(differentiation_matrix(x_nodes))
    w_mass = ca.DM(mass_matrix(x_nodes))
    tau_max = ca.DM(limits.array("tau_max"))
    jerk_max = ca.DM(limits.array("jerk_max"))
    rate_scale = ca.DM(limits.array("tau_rate_max") / limits.array("tau_max"))

    t_f = ca.SX.sym("t_f")
    w = ca.SX.sym("w", segments * knots * PER_KNOT)
    lam, r = ca.SX.sym("lambda"), ca.SX.sym("R", 6)
    h = t_f / segments
    tau = model.tau.map(knots)

    rows: list[tuple[str, ca.SX]] = []  # (family, expression == 0)
    jerk_cost = ca.SX(0)
    prev = None
    for s in range(segments):
        block = ca.reshape(w[s * knots * PER_KNOT : (s + 1) * knots * PER_KNOT], PER_KNOT, knots)
        q, qd, qdd, jn, u, un = (block[6 * k : 6 * k + 6, :] for k in range(6))
        rows.append(("collocation", ca.vec(2 * q @ d.T - h * qd)))
        rows.append(("collocation", ca.vec(2 * qd @ d.T - h * qdd)))
        rows.append(("jerk", ca.vec(2 * qdd @ d.T - h * jerk_max * jn)))
        rows.append(("torque", ca.vec(u - tau(q, qd, qdd) / tau_max)))
        rows.append(("torque rate", ca.vec(2 * u @ d.T - h * rate_scale * un)))
        for j in range(6):
            jerk_cost += r[j] * jerk_max[j] ** 2 * ca.mtimes([jn[j, :], w_mass, jn[j, :].T])
        if prev is not None:
            rows.append(("continuity", ca.vec(prev - block[0:18, 0])))
        prev = block[0:18, -1]

    g = ca.vertcat(*[e for _, e in rows])
    groups, start = [], 0
    for name, e in rows:
        groups.append((name, start, start + e.numel()))
        start += e.numel()
    cost = lam * t_f + (1 - lam) * (0.5 * h) * jerk_cost
    nlp = {
        "x": ca.vertcat(t_f, w),
        "p": ca.vertcat(lam, r),
        "f": cost,
        "g": g,
        "lbg": np.zeros(g.numel()),
        "ubg": np.zeros(g.numel()),
    }
    return Transcription(nlp, knots, segments, g.numel(), groups)
