"""Inverse dynamics and its time derivative for the planner: tau of eq. 4.1 and tau_dot.

Wraps the RNEA nominal model of `controllers.serial_dynamics` (the same model the controllers
use) with the plant's smoothed friction: tau = M(q) qdd + C(q, qd) qd + G(q) + tau_f(qd) (eq.
4.1). The torque rate along a trajectory is the exact chain rule, by CasADi's AD,
tau_dot = dtau/dq qd + dtau/dqd qdd + dtau/dqdd jerk, so the dense check needs no finite
differences. Note that the smoothed Coulomb term Fc tanh(qd / eps) makes tau_dot large where a
velocity crosses zero (its slope there is Fc / eps): a real effect of the model, which the
torque-rate limit must cover.
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np

from afp_cell.m20ia import M20iAParameters
from controllers.serial_dynamics import SerialDynamics


class RobotModel:
    """CasADi functions tau(q, qd, qdd) and tau_dot(q, qd, qdd, jerk) of one parameter set."""

    def __init__(self, params: M20iAParameters | None = None, friction: bool = True):
        self.params = params or M20iAParameters()
        self.friction = friction
        dyn = serial_dynamics(self.params)
        q, qd, qdd, jerk = (ca.SX.sym(n, 6) for n in ("q", "qd", "qdd", "jerk"))
        tau = dyn.rnea(q, qd, qdd, True)
        if friction:
            tau = tau + dyn.friction_torque(qd)
        state = ca.vertcat(q, qd, qdd)
        rate = ca.jtimes(tau, state, ca.vertcat(qd, qdd, jerk))
        self.tau = ca.Function("tau", [q, qd, qdd], [tau], ["q", "qd", "qdd"], ["tau"])
        self.tau_rate = ca.Function(
            "tau_rate", [q, qd, qdd, jerk], [rate], ["q", "qd", "qdd", "jerk"], ["tau_dot"]
        )
        self.gravity = ca.Function("G", [q], [dyn.gravity(q)], ["q"], ["G"])
        self.flange = dyn.flange_transform

    def torques(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """Torques (n x 6) along n samples (rows) of a trajectory."""
        f = self.tau.map(len(q))
        return np.asarray(f(q.T, qd.T, qdd.T)).T

    def torque_rates(
        self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, jerk: np.ndarray
    ) -> np.ndarray:
        """Torque rates (n x 6) along n samples of a trajectory (exact chain rule)."""
        f = self.tau_rate.map(len(q))
        return np.asarray(f(q.T, qd.T, qdd.T, jerk.T)).T


@lru_cache(maxsize=8)
def serial_dynamics(params: M20iAParameters) -> SerialDynamics:
    """Shared CasADi RNEA model per parameter set."""
    return SerialDynamics(params)


@lru_cache(maxsize=8)
def robot_model(params: M20iAParameters | None = None, friction: bool = True) -> RobotModel:
    """Shared RobotModel per parameter set (building the functions costs ~0.1 s)."""
    return RobotModel(params, friction)
