"""The plants' `dU_true` (the lumped uncertainty the chapter-6 estimators learn) checked
against the CasADi models, independently of how the plants compute it.

The plants compute dU_true from the torques they apply: (1 - k) (tau - tau_d) + tau_d (serial,
eq. 6.9 through eq. 6.1) and (1 - k) J_inv^T tau (parallel, eq. 6.3 in task space). Here it is
recomputed from the motion instead: eq. 6.9 itself, (1 - k) (M qdd + C qd + G + tau_f) + tau_d,
with M, C, G, tau_f of the controllers' CasADi models (controllers/serial_dynamics.py,
parallel_dynamics.py) at the Exudyn plant's recorded states and qdd the mean acceleration over
each 1 ms step (the torque is held over the step). A plant that applied another torque than
the one it reports, or a model term missing from the plant, would show as a difference.
A closed-form case too: the parallel robot resting on its preloaded PID, where dU = (1 - k) G.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from afp_cell.m20ia import M20iAParameters
from afp_cell.rss_geometry import RSSGeometry
from controllers.parallel_dynamics import ParallelDynamics, numeric
from controllers.serial_dynamics import SerialDynamics
from plant_exudyn.parallel_robot import ParallelRobotUnit
from plant_exudyn.rss_tree_model import POSE, STAGE
from plant_exudyn.serial_robot import SerialRobotUnit

MS = 1_000_000
H = 1e-3
K = 0.8  # the nominal scale both plants default to


def _serial_model_terms():
    """M qdd + C qd + G of the CasADi model (friction apart: see `_mean_friction`)."""
    dyn = SerialDynamics(M20iAParameters())
    q, qd, qdd = ca.SX.sym("q", 6), ca.SX.sym("qd", 6), ca.SX.sym("qdd", 6)
    lhs = dyn.mass_matrix(q) @ qdd + dyn.coriolis_matrix(q, qd) @ qd + dyn.gravity(q)
    return ca.Function("serial_lhs", [q, qd, qdd], [lhs])


def _mean_friction(qd0: np.ndarray, qd1: np.ndarray) -> np.ndarray:
    """The model's friction fv qd + fc tanh(qd / eps) averaged over a step in which qd moves
    linearly from qd0 to qd1 (exact: the mean of tanh is a difference of log cosh). At the
    midpoint alone the steep smoothed Coulomb step (eps = 0.01 rad/s) would dominate the
    quadrature error wherever a joint reverses."""
    p = M20iAParameters()
    fv, fc, eps = np.asarray(p.viscous), np.asarray(p.coulomb), p.coulomb_eps
    dq = qd1 - qd0
    log_cosh = lambda v: np.logaddexp(v / eps, -v / eps)  # noqa: E731 - ln cosh + ln 2
    small = np.abs(dq) < 1e-9
    mean_tanh = np.where(
        small,
        np.tanh((qd0 + qd1) / (2 * eps)),
        eps * (log_cosh(qd1) - log_cosh(qd0)) / np.where(small, 1.0, dq),
    )
    return fv * (qd0 + qd1) / 2 + fc * mean_tanh


def _serial_mismatch(h_ns: int, n: int) -> tuple[float, float, float]:
    """Largest |dU_true - eq. 6.9 at the step's midpoint| over n steps of h_ns, the largest
    |dU| and the largest joint speed: moving robot, default friction, thesis disturbance."""
    lhs = _serial_model_terms()
    unit = SerialRobotUnit("robot")
    q0 = np.array([0.3, 0.4, -0.2, 0.8, -0.6, 0.5])
    unit.setup({"q0": q0, "qd0": np.array([0.5, -0.4, 0.6, 1.0, -1.2, 2.0])}, 0)
    unit.start()
    hold = np.asarray(lhs(q0, np.zeros(6), np.zeros(6)), float).ravel()  # G(q0)
    h, worst, size, speed = h_ns / 1e9, 0.0, 0.0, 0.0
    prev = unit.get_outputs()
    for k in range(n):
        t = k * h
        tau = hold + np.array([40.0, -60.0, 30.0, 3.0, -2.0, 1.0]) * np.sin(5.0 * t + np.arange(6))
        tau_d = 2.0 * np.array([np.sin(t)] * 3 + [np.cos(t)] * 3)  # thesis 6.6.1
        unit.set_inputs({"tau": tau, "tau_d": tau_d})
        unit.do_step(k * h_ns, h_ns)
        out = unit.get_outputs()
        q_mid, qd_mid = (prev["q"] + out["q"]) / 2, (prev["qd"] + out["qd"]) / 2
        qdd = (out["qd"] - prev["qd"]) / h  # the mean acceleration over the step
        model = np.asarray(lhs(q_mid, qd_mid, qdd), float).ravel()
        recomputed = (1 - K) * (model + _mean_friction(prev["qd"], out["qd"])) + tau_d
        worst = max(worst, float(np.max(np.abs(out["dU_true"] - recomputed))))
        size = max(size, float(np.max(np.abs(recomputed))))
        speed = max(speed, float(np.max(np.abs(out["qd"]))))
        prev = out
    return worst, size, speed


def test_serial_dU_true_equals_eq_6_9_recomputed_from_the_motion():
    """dU_true of every 1 ms step equals eq. 6.9 over the step (midpoint rule, the friction's
    exact mean) to 1e-4 of its size, and the difference is the quadrature's: it shrinks with the
    step (seen 5.7e-3, 1.8e-3, 5.0e-4 N m at 1, 0.5, 0.25 ms, tending to the O(h^2) of the
    midpoint rule)."""
    worst, size, speed = _serial_mismatch(MS, 150)
    half, _, _ = _serial_mismatch(MS // 2, 300)
    assert speed > 1.0  # it moved, and friction acted, all along
    assert worst <= 1e-4 * size, (worst, size)
    assert worst / half >= 2.5, (worst, half)


def _parallel_lhs(dyn: ParallelDynamics, q7, qd7, qdd7) -> np.ndarray:
    """Pose rows of M q_dd + C q_d + G + tau_f of the 7-coordinate model (pose and stage)."""
    m = numeric(dyn.mass_matrix, q7)
    cqd, g, f = (np.asarray(v, float).ravel() for v in dyn.bias(q7, qd7))
    return (m @ qdd7 + cqd + g + f)[:6]


def _coords(unit: ParallelRobotUnit) -> tuple[np.ndarray, np.ndarray]:
    q, qd, _ = unit.model.read()
    return np.append(q[POSE], q[STAGE]), np.append(qd[POSE], qd[STAGE])


def test_parallel_dU_true_equals_eq_6_3_recomputed_from_the_motion():
    """Position mode (the built-in PID makes the crank torques, the stage servo turns the
    mandrel): dU_true, (1 - k) J_inv^T tau from the torques held over each step, equals (1 - k)
    (M X_dd + C + G + tau_f) of the CasADi model along the recorded positions, to 5e-4 of its
    size (seen 1.5e-4, early in the run where the torque jumps). The plant integrates by index-3
    Newmark (average acceleration), whose accelerations alternate from step to step; its
    positions obey x_(n+1) - 2 x_n + x_(n-1) = h^2 (a_(n-1) + 2 a_n + a_(n+1)) / 4, so the
    second difference of the positions is compared with the same [1, 2, 1] / 4 mean of dU_true
    (a_n obeys the equations of motion with the torque that led to t_n)."""
    dyn = ParallelDynamics(RSSGeometry())
    unit = ParallelRobotUnit("parallel")
    unit.setup({}, 0)
    unit.start()
    theta0 = unit.get_outputs()["theta"].copy()
    qs, dus = [_coords(unit)[0]], [unit.get_outputs()["dU_true"]]
    for k in range(150):
        t = k * H
        unit.set_inputs({"theta_d": theta0 + 0.02 * np.sin(8.0 * t + np.arange(6)),
                         "stage_d": np.array([0.3 * t])})  # fmt: skip
        unit.do_step(k * MS, MS)
        qs.append(_coords(unit)[0])
        dus.append(unit.get_outputs()["dU_true"])
    q, du = np.array(qs), np.array(dus)
    worst, size = 0.0, 0.0
    for n in range(2, len(q) - 1):  # n = 1 would need a_0 of the solver's start-up
        acc = (q[n + 1] - 2 * q[n] + q[n - 1]) / H**2
        vel = (q[n + 1] - q[n - 1]) / (2 * H)
        recomputed = (1 - K) * _parallel_lhs(dyn, q[n], vel, acc)
        mean = (du[n - 1] + 2 * du[n] + du[n + 1]) / 4
        worst = max(worst, float(np.max(np.abs(mean - recomputed))))
        size = max(size, float(np.max(np.abs(recomputed))))
    assert np.max(np.abs(np.diff(q[:, :6], axis=0))) / H > 1e-2  # it moved
    assert worst <= 5e-4 * size, (worst, size)


def test_parallel_dU_true_at_rest_is_the_gravity_deficit():
    """Resting on the preloaded PID at a pose off home (zero velocity and acceleration), the
    lumped uncertainty is the model's gravity deficit (1 - k) G(X), G the gradient of the
    potential of the CasADi model (eq. 6.3 with X_d = X_dd = 0)."""
    dyn = ParallelDynamics(RSSGeometry())
    pose0 = np.array([0.01, -0.008, 0.12, 0.02, -0.015, 0.01])
    unit = ParallelRobotUnit("parallel")
    unit.setup({"pose0": pose0}, 0)
    theta0 = unit.get_outputs()["theta"].copy()
    unit.set_inputs({"theta_d": theta0, "stage_d": np.zeros(1)})  # as the master does at start
    unit.start()
    for k in range(50):
        unit.set_inputs({"theta_d": theta0, "stage_d": np.zeros(1)})
        unit.do_step(k * MS, MS)
    out = unit.get_outputs()
    assert np.max(np.abs(out["pose_dot"])) < 1e-6
    g = np.asarray(dyn.task_terms(out["pose"], np.zeros(6), 0.0, 0.0)[2], float).ravel()
    np.testing.assert_allclose(out["dU_true"], (1 - K) * g, rtol=0, atol=1e-6 * np.abs(g).max())
    assert (1 - K) * g[2] > 20.0  # the z deficit is the 0.2 m g of platform and payload
