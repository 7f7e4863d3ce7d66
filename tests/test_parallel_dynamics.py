"""The CasADi task-space model (eq. 5.3) against the Exudyn plant and its own structure."""

from __future__ import annotations

import numpy as np
import pytest

from afp_cell.mandrel import YMandrel
from afp_cell.rss_geometry import RSSGeometry
from afp_cell.rss_kinematics import inverse_jacobian, inverse_kinematics
from afp_cell.rss_statics import static_crank_torques
from controllers.parallel_dynamics import ParallelDynamics, numeric
from plant_exudyn.lockstep import LockstepConfig, LockstepSolver
from plant_exudyn.parallel_robot import CRANKS, STAGE, build_model, initial_coordinates

GEOM = RSSGeometry()
DYN = ParallelDynamics(GEOM)
SPAN = np.array([0.02, 0.02, 0.03, 0.1, 0.1, 0.1])
RATE = np.array([0.05, 0.05, 0.05, 0.3, 0.3, 0.3])


def random_state(seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    pose = GEOM.home_pose() + rng.uniform(-1, 1, 6) * SPAN
    q = np.concatenate([pose, [rng.uniform(-np.pi, np.pi)]])
    qd = np.concatenate([rng.uniform(-1, 1, 6) * RATE, [rng.uniform(-2, 2)]])
    return q, qd, rng.uniform(-3.0, 3.0, 6)


def exudyn_accelerations(q, qd, tau, layout="two", stage_torque=0.0) -> np.ndarray:
    """Accelerations Exudyn computes at a state (consistent initial accelerations, PID off)."""
    model = build_model(pose0=q[:6], stage0=q[6], layout=layout)
    full_q, full_qd = initial_coordinates(GEOM, q[:6], q[6], qd[:6])
    full_qd[STAGE] = qd[6]
    model.set_state(full_q, full_qd)
    forces = np.zeros(13)
    forces[CRANKS] = tau
    forces[STAGE] = stage_torque
    model.set_joint_forces(forces)
    LockstepSolver(model.mbs, LockstepConfig(solver="GeneralizedAlpha")).initialize(0.0)
    return model.accelerations()[6:]


@pytest.mark.parametrize("seed", range(5))
def test_model_reproduces_plant_accelerations(seed):
    """Two independent formulations: Exudyn's tree + rod constraints (DAE) and the Lagrangian
    in pose coordinates through the closed-form IK."""
    q, qd, tau = random_state(seed)
    plant = exudyn_accelerations(q, qd, tau, layout="single" if seed == 0 else "two")
    model = numeric(DYN.forward, q, qd, tau, 0.0)
    assert np.linalg.norm(plant - model) <= 1e-6 * np.linalg.norm(model)


@pytest.mark.parametrize("seed", range(3))
def test_rigid_body_layout_reproduces_model_accelerations(seed):
    """The Euler-parameter layout, read back in pose coordinates (eq. 3.3 angles and their
    rates from the body's angular velocity), against the same Lagrangian, stage torque on."""
    q, qd, tau = random_state(seed)
    stage_torque = 0.3 - 0.2 * seed
    plant = exudyn_accelerations(q, qd, tau, layout="rigid", stage_torque=stage_torque)
    model = numeric(DYN.forward, q, qd, tau, stage_torque)
    assert np.linalg.norm(plant - model) <= 1e-6 * np.linalg.norm(model)


def test_static_crank_torques_hold_the_plant_at_rest():
    pose = GEOM.home_pose() + np.array([0.01, -0.01, 0.02, 0.05, 0.0, -0.05])
    _, _, grav, _, _ = DYN.task_terms(pose, np.zeros(6), 0.0, 0.0)
    tau = numeric(DYN.crank_torques, pose, grav)
    acc = exudyn_accelerations(np.concatenate([pose, [0.0]]), np.zeros(7), tau)
    assert np.max(np.abs(acc)) < 1e-8


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_cell_statics_agree_with_the_casadi_model_and_hold_the_plant(seed):
    """Two independent models of the holding torques: the closed form of afp_cell (virtual work
    in NumPy, what the plant preloads its PID with) and J_inv^-T G of the CasADi model."""
    rng = np.random.default_rng(seed)
    pose = GEOM.home_pose() + rng.uniform(-1, 1, 6) * np.array([0.02, 0.02, 0.02, 0.1, 0.1, 0.1])
    stage = float(rng.uniform(-1.0, 1.0))
    cell = static_crank_torques(GEOM, YMandrel(), pose, stage)
    _, _, grav, _, _ = DYN.task_terms(pose, np.zeros(6), stage, 0.0)
    model = numeric(DYN.crank_torques, pose, grav)
    np.testing.assert_allclose(cell, model, rtol=1e-10, atol=1e-12)
    acc = exudyn_accelerations(np.concatenate([pose, [stage]]), np.zeros(7), cell)
    assert np.max(np.abs(acc)) < 1e-8


def test_mass_matrix_is_symmetric_positive_definite():
    q, _, _ = random_state(7)
    m = numeric(DYN.mass_matrix, q)
    np.testing.assert_allclose(m, m.T, atol=1e-14)
    assert np.linalg.eigvalsh(m).min() > 0


def mass_derivatives(q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """By central differences (independent of CasADi's AD): M_dot q_d and d(q_d^T M q_d)/dq."""
    h = 1e-6
    m_dot = (numeric(DYN.mass_matrix, q + h * qd) - numeric(DYN.mass_matrix, q - h * qd)) / (2 * h)
    grad = np.array(
        [
            qd @ (numeric(DYN.mass_matrix, q + h * e) - numeric(DYN.mass_matrix, q - h * e)) @ qd
            for e in np.eye(7)
        ]
    ) / (2 * h)
    return m_dot, grad


def test_coriolis_term_is_the_lagrangian_one_and_satisfies_property_2():
    """C q_d = M_dot q_d - 1/2 d(q_d^T M q_d)/dq, and q_d^T (M_dot - 2 C) q_d = 0 (Property 2)."""
    q, qd, _ = random_state(8)
    m_dot, grad = mass_derivatives(q, qd)
    cqd, _, _ = (np.asarray(v, dtype=float).ravel() for v in DYN.bias(q, qd))
    np.testing.assert_allclose(cqd, m_dot @ qd - 0.5 * grad, atol=1e-7)
    assert abs(qd @ m_dot @ qd - 2.0 * qd @ cqd) < 1e-7


def test_gravity_is_the_gradient_of_the_potential():
    q, qd, _ = random_state(12)
    h = 1e-6
    grad = [
        (float(DYN.potential(q + h * e)) - float(DYN.potential(q - h * e))) / (2 * h)
        for e in np.eye(7)
    ]
    _, grav, _ = DYN.bias(q, qd)
    np.testing.assert_allclose(np.asarray(grav).ravel(), grad, atol=1e-7)


def test_task_force_and_crank_torques_conserve_power():
    q, qd, tau = random_state(9)
    force = numeric(DYN.task_force, q[:6], tau)
    theta_d = numeric(DYN.inverse_jacobian, q[:6]) @ qd[:6]
    assert abs(force @ qd[:6] - tau @ theta_d) < 1e-12
    np.testing.assert_allclose(numeric(DYN.crank_torques, q[:6], force), tau, atol=1e-10)


def test_casadi_ik_and_jacobian_match_numpy_kinematics():
    q, _, _ = random_state(10)
    np.testing.assert_allclose(numeric(DYN.ik, q[:6]), inverse_kinematics(GEOM, q[:6]), atol=1e-13)
    np.testing.assert_allclose(
        numeric(DYN.inverse_jacobian, q[:6]), inverse_jacobian(GEOM, q[:6]), atol=1e-10
    )


def test_nominal_scale_multiplies_every_term():
    q, qd, _ = random_state(11)
    nominal = ParallelDynamics(GEOM, scale=0.8)
    for true, nom in zip(
        DYN.task_terms(q[:6], qd[:6], q[6], qd[6]),
        nominal.task_terms(q[:6], qd[:6], q[6], qd[6]),
        strict=True,
    ):
        np.testing.assert_allclose(np.asarray(nom), 0.8 * np.asarray(true), rtol=1e-12, atol=1e-15)
