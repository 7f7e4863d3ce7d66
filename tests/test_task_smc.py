"""Task-space SMC (eqs. 5.4-5.10) against an independent numpy transcription of its equations.

The transcription uses the model only through numbers (M, the gravity, friction and mass-matrix
derivatives by central differences), so the CasADi law (Christoffel matrix by AD, crank map by
a solve) is checked against a second derivation, not against itself.
"""

from __future__ import annotations

import numpy as np
import pytest

from controllers.parallel_dynamics import ParallelDynamics, numeric
from controllers.spec import unpack
from controllers.task_smc import HOME, make_task_smc


@pytest.fixture(scope="module")
def dyn():
    return ParallelDynamics()


def mass(dyn, x):
    return np.asarray(dyn.mass_matrix(np.append(x, 0.0)), float)[:6, :6]


def christoffel_numpy(dyn, x, xd, v, h=1e-6):
    """C(x, xd) v with C_ij = sum_k (dM_ij/dx_k + dM_ik/dx_j - dM_jk/dx_i) xd_k / 2."""
    dm = np.zeros((6, 6, 6))  # dm[k] = dM/dx_k
    for k in range(6):
        dx = np.zeros(6)
        dx[k] = h
        dm[k] = (mass(dyn, x + dx) - mass(dyn, x - dx)) / (2 * h)
    c = 0.5 * (
        np.einsum("kij,k->ij", dm, xd)
        + np.einsum("jik,k->ij", dm, xd)
        - np.einsum("ijk,k->ij", dm, xd)
    )
    return c @ v


def smc_numpy(dyn, u, integral, p, first):
    """Eqs. 5.4-5.10 with the discretisation of the module docstring (one sample)."""
    x_d, xd_d, xdd_d, x_a, xd_a = (u[6 * k : 6 * k + 6] for k in range(5))
    e, e_dot = x_d - x_a, xd_d - xd_a
    s = e_dot + p["gamma"] * e
    xr_dot, xr_ddot = s + xd_a, xdd_d + p["gamma"] * e_dot
    _, _, g, tau_f, _ = (numeric(f, x_a, xd_a, 0.0, 0.0) for f in _task_terms(dyn))
    tau_c = p["nominal_scale"] * (
        mass(dyn, x_a) @ xr_ddot + christoffel_numpy(dyn, x_a, xd_a, xr_dot) + g + tau_f
    )
    tau_r = p["Kr"] * np.clip(s / p["eps"], -1.0, 1.0)
    if first and p["bumpless"][0] > 0.5:
        j_inv = numeric(dyn.inverse_jacobian, x_a)
        u0 = j_inv.T @ p["tau_hold"] - tau_c - tau_r
        integral = (u0 - p["Kp"] * s) / p["Ki"]
    else:
        integral = integral + p["dt"][0] * s  # zero at the first sample without bumpless
    force = tau_c + p["Kp"] * s + p["Ki"] * integral + tau_r
    tau = np.linalg.solve(numeric(dyn.inverse_jacobian, x_a).T, force)
    return np.concatenate([tau, force, s, e]), integral


def _task_terms(dyn):
    """task_terms split into five single-output functions (numeric() takes the first)."""
    import casadi as ca

    x, xd = ca.SX.sym("x", 6), ca.SX.sym("xd", 6)
    outs = dyn.task_terms(x, xd, 0.0, 0.0)
    return [
        ca.Function(f"t{i}", [x, xd, ca.SX.sym("a"), ca.SX.sym("b")], [o])
        for i, o in enumerate(outs)
    ]


def random_input(rng):
    pose = np.asarray(HOME) + np.concatenate(
        [rng.uniform(-0.02, 0.02, 3), rng.uniform(-0.05, 0.05, 3)]
    )
    ref = pose + np.concatenate([rng.uniform(-3e-3, 3e-3, 3), rng.uniform(-5e-3, 5e-3, 3)])
    return np.concatenate(
        [ref, rng.normal(0, 0.02, 6), rng.normal(0, 0.1, 6), pose, rng.normal(0, 0.02, 6)]
    )


def test_step_matches_numpy_transcription(dyn):
    rng = np.random.default_rng(3)
    step = make_task_smc(dyn, hold_pose=HOME)
    p = step.default_parameters()
    named = unpack(step.parameters, p)
    xi = np.asarray(step.initial_state)
    integral = np.zeros(6)
    for k in range(6):
        u = random_input(rng)
        y, xi = step.evaluate(u, xi, p)
        y_ref, integral = smc_numpy(dyn, u, integral, named, first=k == 0)
        # central differences of M (h = 1e-6) limit the transcription to ~1e-9 relative
        np.testing.assert_allclose(y, y_ref, rtol=1e-7, atol=1e-9)
        np.testing.assert_allclose(xi[1:], integral, rtol=1e-9, atol=1e-12)


def test_christoffel_product_reproduces_the_model_coriolis_vector(dyn):
    """C(X, X_dot) X_dot from the AD Christoffel matrix equals the model's own C_Xd."""
    import casadi as ca

    from controllers.task_smc import christoffel_product

    x, xd = ca.SX.sym("x", 6), ca.SX.sym("xd", 6)
    f = ca.Function("c", [x, xd], [christoffel_product(dyn, x, xd, xd)])
    rng = np.random.default_rng(4)
    for _ in range(5):
        pose = np.asarray(HOME) + rng.uniform(-0.03, 0.03, 6)
        rate = rng.normal(0, 0.2, 6)
        cxd = np.asarray(dyn.task_terms(pose, rate, 0.0, 0.0)[1], float).ravel()
        np.testing.assert_allclose(np.asarray(f(pose, rate), float).ravel(), cxd, atol=1e-12)


def test_bumpless_start_applies_the_holding_force_and_zero_start_does_not(dyn):
    """Bumpless: the first force is J_inv^T tau_hold (the true weight); without, at rest on the
    reference, it is the nominal model's 0.8 G alone."""
    u = np.concatenate([HOME, np.zeros(12), HOME, np.zeros(6)])
    hold = make_task_smc(dyn, hold_pose=HOME)
    y, _ = hold.evaluate(u, np.asarray(hold.initial_state), hold.default_parameters())
    g = np.asarray(ParallelDynamics().task_terms(np.asarray(HOME), np.zeros(6), 0.0, 0.0)[2])
    np.testing.assert_allclose(y[6:12], g.ravel(), atol=1e-9)  # the true weight, not 0.8 of it
    zero = make_task_smc(dyn)
    y0, _ = zero.evaluate(u, np.asarray(zero.initial_state), zero.default_parameters())
    np.testing.assert_allclose(y0[6:12], 0.8 * g.ravel(), atol=1e-9)


def test_out_of_workspace_pose_gives_finite_output(dyn):
    step = make_task_smc(dyn)
    u = np.zeros(30)  # an unstarted filter reports the zero pose, 0.116 m below home
    y, xi = step.evaluate(u, np.asarray(step.initial_state), step.default_parameters())
    assert np.all(np.isfinite(y)) and np.all(np.isfinite(xi))
