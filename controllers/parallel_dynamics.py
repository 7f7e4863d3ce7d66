"""Task-space nominal dynamics of the 6-RSS robot with rotary stage, in CasADi (eq. 5.3 / 6.3).

    M(X) X_dd + C(X, X_d) X_d + G(X) + tau_f = tau,      tau = J_inv(X)^T tau_crank

X = [x, y, z, alpha, beta, gamma] (R = Rz Ry Rx, eq. 3.3) and X_d its time derivative (Euler
rates). Derivation (Lagrange in the generalized coordinates q = [X, phi], phi the stage angle):
- the cranks follow the platform through the closed-form inverse kinematics theta = IK(X), so
  theta_dot = J_inv X_dot with J_inv = dtheta/dX (AD of the closed form); rods are massless;
- T = sum over platform and stage payload of (m |v_com|^2 + omega^T I omega) / 2
  + sum_k J_crank theta_dot_k^2 / 2 gives M(q) = sum J_v^T m J_v + J_w^T I J_w + J_inv^T J_c J_inv;
- C(q, q_d) q_d = d(M q_d)/dq q_d - (1/2) d(q_d^T M q_d)/dq (Christoffel form, so that
  M_dot - 2 C is skew symmetric in the product sense of Property 2), G = dV/dq;
- crank friction b theta_dot + f_c tanh(theta_dot / eps) maps to tau_f = J_inv^T (...);
- virtual work of the crank torques: tau_crank . dtheta = (J_inv^T tau_crank) . dX, hence the
  task-space force is tau = J_inv^T tau_crank and the crank torques are tau_crank = J_inv^-T tau.
The 6x6 form of eq. 5.3 is the X block with the stage acceleration given (`phi_dd`, 0 for a
servoed stage); the coupled 7-coordinate form is `forward` (used to check against the plant).
`scale` multiplies every model term (the thesis' nominal model is 0.8 x the true one).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from afp_cell.mandrel import YMandrel
from afp_cell.rss_geometry import GRAVITY, RigidInertia, RSSGeometry
from afp_cell.rss_statics import stage_payload


def _rot_zyx(x: ca.SX) -> ca.SX:
    """R = Rz(alpha) Ry(beta) Rx(gamma) (eq. 3.3) for x = [., ., ., alpha, beta, gamma]."""
    return _rz(x[3]) @ _ry(x[4]) @ _rx(x[5])


def _rx(a):
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, c, -s), ca.horzcat(0, s, c))


def _ry(a):
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(c, 0, s), ca.horzcat(0, 1, 0), ca.horzcat(-s, 0, c))


def _rz(a):
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))


def _omega_map(x: ca.SX) -> ca.SX:
    """omega = J_omega phi_dot (base frame) for Z-Y-X Euler angles."""
    ca_, sa, cb, sb = ca.cos(x[3]), ca.sin(x[3]), ca.cos(x[4]), ca.sin(x[4])
    return ca.vertcat(
        ca.horzcat(0, -sa, ca_ * cb), ca.horzcat(0, ca_, sa * cb), ca.horzcat(1, 0, -sb)
    )


def crank_angles(geom: RSSGeometry, x: ca.SX) -> ca.SX:
    """Closed-form IK of every leg as a CasADi expression (same branch as rss_kinematics)."""
    e1, e2, _ = geom.crank_frames()
    r = _rot_zyx(x)
    a, rod = geom.crank_length, geom.rod_length
    out = []
    for k, (b_k, p_k) in enumerate(zip(geom.base_pivots(), geom.platform_anchors(), strict=True)):
        d = x[:3] + r @ ca.DM(p_k) - ca.DM(b_k)
        ca_ = 2.0 * a * ca.dot(d, ca.DM(e1[k]))
        cb_ = 2.0 * a * ca.dot(d, ca.DM(e2[k]))
        cc_ = ca.dot(d, d) + a * a - rod * rod
        out.append(ca.atan2(cb_, ca_) - ca.acos(cc_ / ca.sqrt(ca_**2 + cb_**2)))
    return ca.vertcat(*out)


class ParallelDynamics:
    """CasADi functions of the nominal model; see the module docstring for the derivation.

    Functions (all SX-based, callable with numbers, SX or MX):
      ik(X) -> theta[6];  inverse_jacobian(X) -> dtheta/dX (6x6)
      task_terms(X, X_d, phi, phi_d) -> (M 6x6, C X_d 6, G 6, tau_f 6, M_X_phi 6)
      crank_torques(X, F) -> tau_crank = J_inv^-T F;  task_force(X, tau_crank) -> J_inv^T tau
      forward(q[7], q_d[7], tau_crank[6], tau_stage) -> q_dd[7]   (coupled with the stage)
      bias(q[7], q_d[7]) -> (C q_d, G, tau_f) of all 7 coordinates
      mass_matrix(q) -> M (7x7);  potential(q) -> V (gravity, J)
    """

    def __init__(
        self,
        geom: RSSGeometry | None = None,
        payload: RigidInertia | None = None,
        scale: float = 1.0,
        coulomb: float = 0.0,
        coulomb_eps: float = 1e-2,
    ):
        self.geom = geom = geom or RSSGeometry()
        payload = payload or stage_payload(geom, YMandrel())
        q, qd = ca.SX.sym("q", 7), ca.SX.sym("q_d", 7)
        x = q[:6]
        theta = crank_angles(geom, x)
        j_inv = ca.jacobian(theta, x)
        mass = scale * self._mass_matrix(q, j_inv, payload)
        quad = ca.mtimes(mass, qd)
        cqd = ca.mtimes(ca.jacobian(quad, q), qd) - 0.5 * ca.gradient(ca.dot(qd, quad), q)
        grav = scale * ca.gradient(self._potential(q, theta, payload), q)
        theta_d = ca.mtimes(j_inv, qd[:6])
        tau_c = geom.crank_damping * theta_d + coulomb * ca.tanh(theta_d / coulomb_eps)
        fric = scale * ca.vertcat(ca.mtimes(j_inv.T, tau_c), geom.stage_damping * qd[6])
        tau, tau_s, force = ca.SX.sym("tau", 6), ca.SX.sym("tau_stage"), ca.SX.sym("F", 6)
        gen = ca.vertcat(ca.mtimes(j_inv.T, tau), tau_s)
        qdd = ca.solve(mass, gen - cqd - grav - fric)
        self.ik = ca.Function("rss_ik", [x], [theta], ["X"], ["theta"])
        self.inverse_jacobian = ca.Function("rss_j_inv", [x], [j_inv], ["X"], ["J_inv"])
        self.task_force = ca.Function("rss_task_force", [x, tau], [ca.mtimes(j_inv.T, tau)])
        self.crank_torques = ca.Function(
            "rss_crank_torques", [x, force], [ca.solve(j_inv.T, force)], ["X", "F"], ["tau"]
        )
        self.task_terms = ca.Function(
            "rss_task_terms",
            [x, qd[:6], q[6], qd[6]],
            [mass[:6, :6], cqd[:6], grav[:6], fric[:6], mass[:6, 6]],
            ["X", "X_d", "phi", "phi_d"],
            ["M", "C_Xd", "G", "tau_f", "M_X_phi"],
        )
        self.forward = ca.Function(
            "rss_forward", [q, qd, tau, tau_s], [qdd], ["q", "q_d", "tau", "tau_stage"], ["q_dd"]
        )
        self.mass_matrix = ca.Function("rss_mass", [q], [mass], ["q"], ["M"])
        self.bias = ca.Function(
            "rss_bias", [q, qd], [cqd, grav, fric], ["q", "q_d"], ["C_qd", "G", "tau_f"]
        )
        potential = scale * self._potential(q, theta, payload)
        self.potential = ca.Function("rss_potential", [q], [potential], ["q"], ["V"])

    def _mass_matrix(self, q: ca.SX, j_inv: ca.SX, payload: RigidInertia) -> ca.SX:
        geom, x = self.geom, q[:6]
        r = _rot_zyx(x)
        w = _omega_map(x)
        j_w_platform = ca.horzcat(ca.SX.zeros(3, 3), w, ca.SX.zeros(3, 1))
        j_w_stage = j_w_platform + ca.horzcat(ca.SX.zeros(3, 6), r[:, 2])
        m_total = ca.SX.zeros(7, 7)
        bodies = [
            (geom.platform, r, ca.SX.zeros(3), j_w_platform),
            (payload, r @ _rz(q[6]), r @ ca.DM([0.0, 0.0, geom.stage_height]), j_w_stage),
        ]
        for body, rot, origin, j_w in bodies:
            com = x[:3] + origin + rot @ ca.DM(body.com_array())
            j_v = ca.jacobian(com, q)
            inertia = rot @ ca.DM(body.inertia_array()) @ rot.T
            m_total += body.mass * ca.mtimes(j_v.T, j_v) + ca.mtimes([j_w.T, inertia, j_w])
        crank = geom.crank_inertia_about_axis() * ca.mtimes(j_inv.T, j_inv)
        m_total[:6, :6] += crank
        return m_total

    def _potential(self, q: ca.SX, theta: ca.SX, payload: RigidInertia) -> ca.SX:
        geom, x = self.geom, q[:6]
        r = _rot_zyx(x)
        g = ca.DM(GRAVITY)
        com_p = x[:3] + r @ ca.DM(geom.platform.com_array())
        origin_s = x[:3] + r @ ca.DM([0.0, 0.0, geom.stage_height])
        com_s = origin_s + r @ _rz(q[6]) @ ca.DM(payload.com_array())
        v = -geom.platform.mass * ca.dot(g, com_p) - payload.mass * ca.dot(g, com_s)
        # crank COM height: B_z + (a/2) sin(theta) (e2 = z); gravity along -z
        v += geom.crank_mass * (-GRAVITY[2]) * geom.crank_com_distance() * ca.sum1(ca.sin(theta))
        return v


def numeric(f: ca.Function, *args) -> np.ndarray:
    """Evaluate a CasADi function to a NumPy array (first output)."""
    return np.asarray(f(*args), dtype=float).squeeze()
