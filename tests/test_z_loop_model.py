"""A linearised model of the parallel robot's z loop at the 29 Hz sample (README, chapter 6):
why the DRNN-ASMC's z error grew once the AKF's z-rate process noise collapsed.

Per axis, about an operating point (references and the constant deficit absorbed):
    plant       m_t x_dd = F,  m_t = m_n / nominal_scale, force held over T (zero-order hold)
    AKF         the constant-velocity filter of controllers/akf.py at its steady-state gain for
                (q_pose, q_rate, S) (the Riccati recursion of eqs. 3.6-3.11 iterated)
    law         s = e_dot + gamma e from the filtered pose and rate;
                F = m_n gamma e_dot (the nominal model's M0 gamma e_dot) + (Kp + Kr / eps) s
                + Ki I, with I_k = I_(k-1) + T s_k
    estimate    dU_hat_(k+1) = dU_hat_k + T lambda_W m_n s_k (W's adaptation at its normalised
                rate, controllers/nn_estimators.py: a second integral of s)
with the gains of controllers/task_smc.py and task_asmc.py. The plant's own damping is the
cranks' viscous friction seen in task space, D = c J_inv^T J_inv (c = RSSGeometry.crank_damping,
at home), which the law's nominal friction tau_f0 = 0.8 D X_a_dot (eq. 5.7) compensates from
the filtered rate: plant m_t x_dd = F - D x_dot, law F += 0.8 D v_hat (the PID under the
transformer adds none: the transformer inverts it exactly). Without D the model is pessimistic.
"""

from __future__ import annotations

import numpy as np

from afp_cell.rss_geometry import RSSGeometry
from afp_cell.rss_kinematics import inverse_jacobian
from controllers import task_asmc, task_smc
from controllers.akf import S_DIAG
from controllers.parallel_dynamics import ParallelDynamics

T = task_smc.DT
# The AKF's Q on z recorded in a drnn_parallel run with the thesis' S (akf.q_diag[3], [9]):
Q_POSE = 1.9e-8  # m^2, 10-30 s
Q_RATE_BEFORE = 3e-6  # (m/s)^2, 20-22 s
Q_RATE_AFTER = 2e-8  # (m/s)^2, 24-26 s


def filter_gain(q_pose: float, q_rate: float, s: float) -> tuple[float, float]:
    """Steady-state Kalman gain (pose, rate) of the constant-velocity filter on one axis."""
    a, h = np.array([[1.0, T], [0.0, 1.0]]), np.array([[1.0, 0.0]])
    p = np.diag([s, 1e-6])
    for _ in range(5000):
        pp = a @ p @ a.T + np.diag([q_pose, q_rate])
        k = pp @ h.T / (h @ pp @ h.T + s)
        p = (np.eye(2) - k @ h) @ pp
    return float(k[0, 0]), float(k[1, 0])


def z_damping() -> float:
    """D_zz / m_n: the cranks' viscous friction on z per unit nominal inertia (1/s)."""
    geom = RSSGeometry()
    j_inv = np.asarray(inverse_jacobian(geom, np.asarray(task_smc.HOME)))
    d = geom.crank_damping * j_inv.T @ j_inv
    return float(d[2, 2] / task_smc.nominal_inertia(ParallelDynamics(), 0.8)[2])


def loop_matrix(
    k_pose: float, k_rate: float, lambda_w: float, scale: float = 0.8, damping: float = 0.0
) -> np.ndarray:
    """One sample of the loop, state [x, v, x_hat, v_hat, I, dU_hat] (m_n = 1); `damping` is
    D / m_n, integrated exactly over the held sample."""
    lam_p, lam_r, lam_i, gamma = (
        task_smc.LAMBDA_P,
        task_smc.LAMBDA_R,
        task_smc.LAMBDA_I,
        task_smc.GAMMA,
    )
    m_t = 1.0 / scale

    def step(z: np.ndarray) -> np.ndarray:
        x, v, xh, vh, integral, du = z
        nu = x - (xh + T * vh)
        xh, vh = xh + T * vh + k_pose * nu, vh + k_rate * nu
        s = -vh - gamma * xh
        integral = integral + T * s
        f = -gamma * vh + (lam_p + lam_r) * s + lam_i * integral + du + scale * damping * vh
        if damping == 0.0:
            x, v = x + T * v + T * T * f / (2 * m_t), v + T * f / m_t
        else:  # m_t v' = f - D v over the sample, exactly
            a, v_end = damping / m_t, f / damping
            decay = np.exp(-a * T)
            x = x + v_end * T + (v - v_end) * (1.0 - decay) / a
            v = v_end + (v - v_end) * decay
        return np.array([x, v, xh, vh, integral, du + T * lambda_w * s])

    return np.column_stack([step(e) for e in np.eye(6)])


def dominant(
    k_pose: float, k_rate: float, lambda_w: float, damping: float = 0.0
) -> tuple[float, float]:
    """(spectral radius, its frequency in Hz) without the eigenvalue 1 of the split between I
    and dU_hat (only their sum acts, so their difference is a free, constant mode)."""
    ev = np.linalg.eigvals(loop_matrix(k_pose, k_rate, lambda_w, damping=damping))
    ev = ev[np.abs(ev - 1.0) > 1e-9]
    top = ev[np.argmax(np.abs(ev))]
    return float(np.abs(top)), float(abs(np.angle(top)) / (2 * np.pi * T))


def test_collapsed_rate_gain_destabilises_the_asmc_at_the_observed_frequency():
    s_z = S_DIAG[2]
    before, after = filter_gain(Q_POSE, Q_RATE_BEFORE, s_z), filter_gain(Q_POSE, Q_RATE_AFTER, s_z)
    assert before[1] > 5.0 > 1.5 > after[1]  # the rate gain (1/s): ~10 before, ~1 after
    lam_w = task_asmc.LAMBDA_NN
    assert dominant(*before, lam_w)[0] < 0.97
    rho, freq = dominant(*after, lam_w)
    assert rho > 1.02 and 0.7 < freq < 1.1  # seen in the run: growth at ~0.9 Hz
    # the doubled integral action takes margin: the SMC alone sits lower
    assert dominant(*after, 0.0)[0] < rho


def test_the_plants_damping_leaves_the_collapsed_gain_unstable_for_the_asmc():
    """With the cranks' friction (0.2 of it left after tau_f0) the margins move by ~0.01-0.02:
    before the collapse 0.926 (ASMC) and 0.961 (SMC); after it the ASMC still grows, by ~1 %
    per sample at ~0.9 Hz (1.012 against 1.034 without D), and the SMC alone sits at the edge
    (0.996 against 1.020): the growth seen in the run needs the doubled integral action."""
    d = z_damping()
    assert 1.0 < d < 3.0  # 1.8 1/s: D_zz 17.8 N s/m on m_n 9.8 kg
    s_z = S_DIAG[2]
    before, after = filter_gain(Q_POSE, Q_RATE_BEFORE, s_z), filter_gain(Q_POSE, Q_RATE_AFTER, s_z)
    lam_w = task_asmc.LAMBDA_NN
    assert dominant(*before, lam_w, d)[0] < 0.95
    assert dominant(*before, 0.0, d)[0] < 0.97
    rho, freq = dominant(*after, lam_w, d)
    assert 1.005 < rho < dominant(*after, lam_w)[0] and 0.7 < freq < 1.1
    assert dominant(*after, 0.0, d)[0] < 1.0 < rho
