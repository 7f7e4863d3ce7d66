"""Roller frame F_r of the M-20iA and its inverse kinematics, for the leader-follower plans.

F_r has the orientation of the flange F_es and sits `roller_offset` from it (thesis 4.3; the
offset is an estimate of the AFP head, see afp_cell.m20ia). Forward kinematics comes from the
CasADi chain of `controllers.serial_dynamics` (the same one the controllers use); the inverse is a
small bounded least-squares problem (IPOPT): min |p - p_d|^2 + w |R - R_d|_F^2 over q inside the
joint limits, from a guess. A pose it cannot reach to 1e-9 raises PlanningError naming the
residual.
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np

from afp_cell.m20ia import M20iAParameters
from planning.dynamics import serial_dynamics
from planning.errors import PlanningError


class RollerKinematics:
    """T_r(q) (4x4, world) and `inverse(T_d, guess, q_min, q_max)` for one parameter set."""

    def __init__(self, params: M20iAParameters | None = None):
        self.params = params or M20iAParameters()
        q = ca.SX.sym("q", 6)
        tool = ca.SX.eye(4)
        tool[:3, 3] = ca.DM(self.params.roller_offset)
        t = serial_dynamics(self.params).forward_kinematics(q) @ tool
        self.forward_fn = ca.Function("roller", [q], [t])
        target = ca.SX.sym("T", 4, 4)
        err_p = t[:3, 3] - target[:3, 3]
        err_r = ca.vec(t[:3, :3] - target[:3, :3])
        cost = ca.sumsqr(err_p) + 0.1 * ca.sumsqr(err_r)
        self._ik = ca.nlpsol(
            "roller_ik",
            "ipopt",
            {"x": q, "p": ca.vec(target), "f": cost},
            {
                "ipopt.print_level": 0,
                "print_time": False,
                "ipopt.sb": "yes",
                "ipopt.tol": 1e-16,
                "ipopt.acceptable_tol": 1e-14,
                "ipopt.max_iter": 200,
            },
        )

    def forward(self, q) -> np.ndarray:
        return np.asarray(self.forward_fn(np.asarray(q, float))).reshape(4, 4)

    def inverse(self, target: np.ndarray, guess, q_min, q_max, tol: float = 1e-9) -> np.ndarray:
        """Joint angles putting F_r at `target` (4x4), inside [q_min, q_max]."""
        sol = self._ik(
            x0=np.asarray(guess, float),
            p=np.asarray(target, float).ravel(order="F"),
            lbx=np.asarray(q_min, float),
            ubx=np.asarray(q_max, float),
        )
        q = np.asarray(sol["x"]).ravel()
        t = self.forward(q)
        err = max(np.abs(t[:3, 3] - target[:3, 3]).max(), np.abs(t[:3, :3] - target[:3, :3]).max())
        if err > tol:
            raise PlanningError(
                f"the roller cannot reach the pose at {np.round(target[:3, 3], 4)} m inside the "
                f"joint limits (residual {err:.2e})"
            )
        return q


@lru_cache(maxsize=4)
def roller_kinematics(params: M20iAParameters | None = None) -> RollerKinematics:
    return RollerKinematics(params)
