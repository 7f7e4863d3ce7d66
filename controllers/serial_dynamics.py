"""Nominal dynamics of the M-20iA in CasADi: M(q), C(q, qd), G(q), tau_f(qd) of eq. 6.1.

Built from the same `M20iAParameters` as the Exudyn plant but by an independent route:
recursive Newton-Euler (RNEA) in the ROS-I link frames with signed joint axes (the plant uses
Exudyn's kinematic tree in turned frames), so the tests comparing both check the model.

- `rnea(q, qd, qdd, gravity)` -> M qdd + C qd + G (no friction), the inverse dynamics;
- M(q) is the Jacobian of the RNEA by qdd (exact: RNEA is linear in qdd);
- C(q, qd) from the Christoffel symbols of M by CasADi's AD:
  C = 1/2 (dM/dt + J - J^T), J = d(M(q) v)/dq at v = qd, so dM/dt - 2C = J^T - J is skew
  symmetric (Property 2, section 6.4) and C(q, qd) qd equals the RNEA's velocity terms;
- tau_f(qd) = Fv qd + Fc tanh(qd / eps), the plant's smoothed friction.

`SerialDynamics(params)` holds symbolic builders (SX in, SX out) for use inside controllers and
CasADi Functions `M`, `C`, `G`, `friction`, `inverse_dynamics`, `flange_transform` for tests
and tools.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from afp_cell.m20ia import M20iAParameters
from afp_cell.poses import euler_zyx_to_matrix


def _axis_rotation(axis: np.ndarray, angle: ca.SX) -> ca.SX:
    """Rotation by `angle` about a unit axis (Rodrigues), symbolic."""
    k = ca.DM(axis)
    kx = ca.skew(k)
    return ca.DM.eye(3) + ca.sin(angle) * kx + (1.0 - ca.cos(angle)) * (kx @ kx)


class SerialDynamics:
    """Symbolic nominal model of the robot described by `params` (see module docstring)."""

    def __init__(self, params: M20iAParameters):
        self.params = params
        self._links = params.link_inertia_data()
        self._axes = [np.asarray(a, float) for a in params.joint_axes]
        self._offsets = [np.asarray(o, float) for o in params.joint_offsets]
        r_base = euler_zyx_to_matrix(*params.base_pose[3:])
        self._g_base = r_base.T @ np.asarray(params.gravity, float)  # gravity in base frame
        q, qd, qdd = ca.SX.sym("q", 6), ca.SX.sym("qd", 6), ca.SX.sym("qdd", 6)
        self.M = ca.Function("M", [q], [self.mass_matrix(q)], ["q"], ["M"])
        self.C = ca.Function("C", [q, qd], [self.coriolis_matrix(q, qd)], ["q", "qd"], ["C"])
        self.G = ca.Function("G", [q], [self.gravity(q)], ["q"], ["G"])
        self.friction = ca.Function("tau_f", [qd], [self.friction_torque(qd)], ["qd"], ["tau_f"])
        self.flange_transform = ca.Function(
            "flange_transform", [q], [self.forward_kinematics(q)], ["q"], ["T"]
        )
        self.inverse_dynamics = ca.Function(
            "rnea", [q, qd, qdd], [self.rnea(q, qd, qdd, True)], ["q", "qd", "qdd"], ["tau"]
        )

    # --- symbolic builders -------------------------------------------------------------
    def rnea(self, q: ca.SX, qd: ca.SX, qdd: ca.SX, with_gravity: bool) -> ca.SX:
        """M qdd + C qd + G (G only if with_gravity): Newton-Euler in the link frames."""
        rot, w_list, f_list, n_list = [], [], [], []
        w = ca.SX.zeros(3)
        wd = ca.SX.zeros(3)
        a = ca.SX(-self._g_base) if with_gravity else ca.SX.zeros(3)  # base accel. = -g
        for i in range(6):
            r = _axis_rotation(self._axes[i], q[i])  # child in parent
            z = ca.DM(self._axes[i])
            o = ca.DM(self._offsets[i])
            a = r.T @ (a + ca.cross(wd, o) + ca.cross(w, ca.cross(w, o)))
            w_in = r.T @ w
            w = w_in + z * qd[i]
            wd = r.T @ wd + z * qdd[i] + ca.cross(w_in, z * qd[i])
            m, com, tensor = self._links[i]
            c, inertia = ca.DM(com), ca.DM(tensor)
            a_com = a + ca.cross(wd, c) + ca.cross(w, ca.cross(w, c))
            f_list.append(m * a_com)
            n_list.append(inertia @ wd + ca.cross(w, inertia @ w))
            rot.append(r)
            w_list.append(w)
        tau: list[Any] = []
        f_next: Any = ca.SX.zeros(3)
        n_next: Any = ca.SX.zeros(3)
        for i in reversed(range(6)):
            _, com, _ = self._links[i]
            if i < 5:
                r_next, o_next = rot[i + 1], ca.DM(self._offsets[i + 1])
                f_child, n_child = r_next @ f_next, r_next @ n_next
            else:
                o_next, f_child, n_child = ca.DM.zeros(3), ca.SX.zeros(3), ca.SX.zeros(3)
            f = f_child + f_list[i]
            n = n_list[i] + n_child + ca.cross(ca.DM(com), f_list[i]) + ca.cross(o_next, f_child)
            tau.insert(0, ca.dot(n, ca.DM(self._axes[i])))
            f_next, n_next = f, n
        out: ca.SX = ca.vertcat(*tau)
        return out

    def mass_matrix(self, q: ca.SX) -> ca.SX:
        qdd = ca.SX.sym("qdd_m", 6)
        return ca.substitute(
            ca.jacobian(self.rnea(q, ca.SX.zeros(6), qdd, False), qdd), qdd, ca.SX.zeros(6)
        )

    def coriolis_matrix(self, q: ca.SX, qd: ca.SX) -> ca.SX:
        """Christoffel C(q, qd): 1/2 (Mdot + J - J^T), J = d(M v)/dq at v = qd."""
        m = self.mass_matrix(q)
        m_dot = ca.reshape(ca.jtimes(ca.vec(m), q, qd), 6, 6)
        j = ca.jacobian(m @ qd, q)
        return 0.5 * (m_dot + j - j.T)

    def gravity(self, q: ca.SX) -> ca.SX:
        return self.rnea(q, ca.SX.zeros(6), ca.SX.zeros(6), True)

    def friction_torque(self, qd: ca.SX) -> ca.SX:
        p = self.params
        fv, fc = ca.DM(p.viscous), ca.DM(p.coulomb)
        return fv * qd + fc * ca.tanh(qd / p.coulomb_eps)

    def forward_kinematics(self, q: ca.SX) -> ca.SX:
        """4x4 pose of the flange F_es in the world frame (ROS-I chain + base pose)."""
        t = ca.SX(np.asarray(_pose_matrix(self.params.base_pose)))
        for i in range(6):
            step = ca.SX.eye(4)
            step[:3, :3] = _axis_rotation(self._axes[i], q[i])
            step[:3, 3] = ca.DM(self._offsets[i])
            t = t @ step
        tool = np.eye(4)
        tool[:3, :3] = self.params.flange_rotation()
        return t @ ca.DM(tool)


def _pose_matrix(pose: tuple[float, ...]) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = euler_zyx_to_matrix(*pose[3:])
    t[:3, 3] = pose[:3]
    return t
