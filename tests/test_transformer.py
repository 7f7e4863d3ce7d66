"""Torque-to-position transformer (eq. 5.49): the plant's own built-in PID (JointPid, eq. 5.48)
fed with the transformer's theta_d produces exactly the crank torques J_inv(X)^-T F."""

from __future__ import annotations

import numpy as np

from afp_cell.builtin_pid import KD as DEFAULT_KD
from afp_cell.builtin_pid import KI as DEFAULT_KI
from afp_cell.builtin_pid import KP as DEFAULT_KP
from controllers.parallel_dynamics import ParallelDynamics, numeric
from controllers.transformer import holding_torque, make_transformer
from plant_exudyn.parallel_robot import JointPid

POSE0 = np.array([0.0, 0.0, 0.118, 0.0, 0.0, 0.0])


def test_builtin_pid_of_transformer_output_reproduces_the_torques():
    """Random forces and a moving platform over 200 plant steps: PID(theta_d) == tau."""
    dyn = ParallelDynamics()
    step = make_transformer(pose0=POSE0)
    p, xi = step.default_parameters(), np.asarray(step.initial_state)
    ki = np.asarray(DEFAULT_KI)
    pid = JointPid(np.asarray(DEFAULT_KP), ki, np.asarray(DEFAULT_KD), holding_torque(POSE0) / ki)
    rng = np.random.default_rng(11)
    for k in range(200):
        t = k * 1e-3
        pose = POSE0 + np.array([0.01, -0.01, 0.005, 0.02, -0.02, 0.03]) * np.sin(3 * t)
        theta = numeric(dyn.ik, pose)
        force = np.array([0, 0, 127.0, 0, 0, 0]) + rng.normal(0, 5, 6)
        y, xi = step.evaluate(np.concatenate([force, theta]), xi, p)
        theta_d, tau, fk = y[:6], y[6:12], y[12:18]
        np.testing.assert_allclose(fk, pose, atol=1e-10)  # forward kinematics of the cranks
        expected = np.linalg.solve(numeric(dyn.inverse_jacobian, pose).T, force)
        applied = pid.torque(theta_d - theta, 1e-3)
        np.testing.assert_allclose(tau, expected, rtol=1e-8, atol=1e-8)
        # rounding only: theta_d - theta loses ~1e-16 rad, times kp + kd / h ~ 2.2e4 N m/rad
        np.testing.assert_allclose(applied, expected, rtol=0, atol=1e-9)


def test_weight_at_pose0_needs_no_position_error():
    """At pose0 with F = G the preloaded PID needs no error: theta_d == theta at step 0."""
    dyn = ParallelDynamics()
    step = make_transformer(pose0=POSE0)
    grav = np.asarray(dyn.task_terms(POSE0, np.zeros(6), 0.0, 0.0)[2], float).ravel()
    theta = numeric(dyn.ik, POSE0)
    u = np.concatenate([grav, theta])
    y, _ = step.evaluate(u, np.asarray(step.initial_state), step.default_parameters())
    np.testing.assert_allclose(y[:6], theta, atol=1e-12)
