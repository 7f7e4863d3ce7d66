"""The neural adaptive SMCs of chapter 6 (controllers/asmc.py, controllers/nn_estimators.py):
AD derivatives against finite differences, one DRNN-ASMC step against an independent numpy
transcription, V of eq. 6.22 along a closed loop, and bad network settings rejected by
`cosim validate` with the key path."""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from afp_cell.m20ia import M20iAParameters
from controllers import asmc
from controllers.nn_estimators import N_IN, N_OUT, estimator_function
from controllers.serial_dynamics import SerialDynamics
from cosim.errors import ScenarioError
from cosim.scenario.apply import plan_scenario

SCENARIOS = Path(__file__).parent.parent / "scenarios"
KINDS = ("drnn", "rnn", "rbf")
INERTIA = np.array([24.4, 86.5, 18.1, 0.1, 0.37, 0.025])


def random_point(cfg, rng):
    """A random network input, feedback and parameter vector near the initial ones (inside
    the box, Gaussians far from saturation so every derivative is visible)."""
    x = rng.uniform(-0.5, 0.5, N_IN) + 1.2
    y = rng.uniform(-1.0, 1.0, N_OUT)
    theta = cfg.theta0 * (1.0 + 0.1 * rng.uniform(-1.0, 1.0, cfg.theta0.size))
    theta[-N_IN * N_OUT :] += (
        0.0 if not cfg.network.recurrent else rng.uniform(-5e-4, 5e-4, N_IN * N_OUT)
    )
    return x, y, np.clip(theta, cfg.lower, cfg.upper)


@pytest.mark.parametrize("kind", KINDS)
def test_ad_gradient_equals_central_differences(kind):
    """Every derivative the adaptation uses (grad_theta s^T D Y: W, b_l, c_l, W_n) equals
    central finite differences to 1e-6 relative, at five random points."""
    cfg, u_scale, _ = asmc.estimator_setup(kind, None, INERTIA, asmc.LAMBDA_NN)
    f = estimator_function(cfg)
    rng = np.random.default_rng(11)
    h = 1e-6
    for _ in range(5):
        x, y, theta = random_point(cfg, rng)
        s = rng.uniform(-1.0, 1.0, N_OUT)
        _, grad, _ = f(x, y, theta, s, u_scale)
        grad = np.asarray(grad, float).ravel()

        def loss(th, x=x, y=y, s=s):
            return float(np.dot(s, u_scale * np.asarray(f(x, y, th, s, u_scale)[0]).ravel()))

        fd = np.empty_like(theta)
        for i in range(theta.size):
            e = np.zeros_like(theta)
            e[i] = h * max(1.0, abs(theta[i]))
            fd[i] = (loss(theta + e) - loss(theta - e)) / (2.0 * e[i])
        scale = np.maximum(np.abs(grad), 1e-3 * np.max(np.abs(grad)))
        assert np.max(np.abs(grad - fd) / scale) < 1e-6, kind
        assert np.all(np.abs(grad[: cfg.network.sizes()["W"]]) > 0)  # W's part is never 0


def numpy_network(cfg, x, y_prev, theta):
    """Forward pass of eqs. 6.12-6.17 and a reverse pass: (Y, G_L, grad(a)) where grad(a) is
    the gradient of a^T Y by theta (dG/db = G r^2 / b^3, dG/dc = G (g - c) / b^2, by hand)."""
    n = cfg.network.nodes
    parts, k = {}, 0
    for name, size in cfg.network.sizes().items():
        parts[name] = theta[k : k + size]
        k += size
    wn = parts["Wn"].reshape(N_IN, N_OUT, order="F")
    g = [x + wn @ y_prev]
    diffs, r2s = [], []
    prev = N_IN
    for i, ni in enumerate(n):
        cen = parts[f"c{i + 1}"].reshape(ni, prev, order="F")
        d = g[-1][None, :] - cen
        r2 = np.sum(d**2, axis=1)
        g.append(np.exp(-r2 / (2.0 * parts[f"b{i + 1}"] ** 2)))
        diffs.append(d)
        r2s.append(r2)
        prev = ni
    w = parts["W"].reshape(n[-1], N_OUT, order="F")

    def grad(a):
        grads = {"W": np.outer(g[-1], a).ravel(order="F")}
        delta = w @ a
        for i in reversed(range(len(n))):
            b, gi = parts[f"b{i + 1}"], g[i + 1]
            grads[f"b{i + 1}"] = delta * gi * r2s[i] / b**3
            grads[f"c{i + 1}"] = ((delta * gi / b**2)[:, None] * diffs[i]).ravel(order="F")
            delta = -np.sum((delta * gi / b**2)[:, None] * diffs[i], axis=0)
        grads["Wn"] = np.outer(delta, y_prev).ravel(order="F")
        return np.concatenate([grads[name] for name in cfg.network.sizes()])

    return w.T @ g[-1], grad


def numpy_actions(cfg, jac, u_scale, m):
    """a_g of each rate group: per W column (D J J^T D)_jj / m_j, else max_j of it."""
    out, k = [], 0
    for name, size in cfg.network.sizes().items():
        jg = u_scale[:, None] * jac[:, k : k + size]
        if name == "W":
            nl = cfg.network.nodes[-1]
            out += [np.sum(jg[c, c * nl : (c + 1) * nl] ** 2) / m[c] for c in range(N_OUT)]
        else:
            out.append(np.max(np.sum(jg**2, axis=1) / m))
        k += size
    return np.array(out)


def numpy_gains(cfg, actions):
    parts = []
    for name, size in cfg.network.sizes().items():
        lam = cfg.rates[name[0] if name[0] in "bc" else name]
        if name == "W":
            parts += [np.full(cfg.network.nodes[-1], lam / a) for a in actions[:N_OUT]]
            actions = actions[N_OUT:]
        else:
            parts.append(np.full(size, lam / actions[0]))
            actions = actions[1:]
    return np.concatenate(parts)


def numpy_drnn_step(cfg, u_scale, m, dyn, u, xi, par):
    """One DRNN-ASMC step written out in numpy (network, gradients of eq. 6.23 by hand,
    adaptation 6.30 on the estimates with the per-group normalised rates, law 6.20). The nominal
    model terms M0, C0, G0, tau_f0 are numbers from controllers/serial_dynamics.py (tested
    against the plant elsewhere); everything of the ASMC itself is independent of CasADi."""
    q_d, qd_d, qdd_d, q, qd = u.reshape(5, 6)
    e, e_dot = q_d - q, qd_d - qd
    s = e_dot + par["zeta"] * e
    qd_r, qdd_r = qd_d + par["zeta"] * e, qdd_d + par["zeta"] * e_dot
    mm, c = np.array(dyn.M(q)), np.array(dyn.C(q, qd))
    g0, f0 = np.array(dyn.G(q)).ravel(), np.array(dyn.friction(qd)).ravel()
    tau_n = par["nominal_scale"] * (mm @ qdd_r + c @ qd_r + g0 + f0)
    x = np.ravel(np.column_stack([e, e_dot]))
    integral, y_prev, theta = xi[:6], xi[6:12], xi[12:]
    y, grad = numpy_network(cfg, x, y_prev, theta)
    jac = np.array([grad(row) for row in np.eye(N_OUT)])
    _, grad0 = numpy_network(cfg, np.zeros(N_IN), np.ones(N_OUT), cfg.theta0)
    jac0 = np.array([grad0(row) for row in np.eye(N_OUT)])
    floor = 1e-6 * numpy_actions(cfg, jac0, u_scale, m)
    actions = np.maximum(numpy_actions(cfg, jac, u_scale, m), floor)
    gains = numpy_gains(cfg, actions)
    theta_next = np.clip(theta + par["dt"] * gains * grad(s * u_scale), cfg.lower, cfg.upper)
    du_hat = u_scale * y
    sw = np.clip(s / par["phi"], -1.0, 1.0)
    tau = tau_n + du_hat + par["Ks"] * s + par["Ki"] * integral + par["Kr"] * sw
    tau = np.clip(tau, -par["tau_max"], par["tau_max"])
    out = np.concatenate([tau, s, e, du_hat])
    return out, np.concatenate([integral + par["dt"] * s, y, theta_next])


def test_numpy_transcription_of_a_drnn_step_equals_casadi():
    params = M20iAParameters()
    step = asmc.make_drnn_asmc(params)
    dyn = SerialDynamics(params)
    inertia = 0.8 * np.diag(np.asarray(dyn.M(np.zeros(6)), float))
    cfg, u_scale, _ = asmc.estimator_setup("drnn", None, inertia, asmc.LAMBDA_NN)
    par = {p.name: np.array(p.start_value()) for p in step.parameters}
    par = {k: (v[0] if v.size == 1 else v) for k, v in par.items()}
    rng = np.random.default_rng(3)
    for _ in range(3):
        u = rng.uniform(-0.3, 0.3, 30)
        xi = np.array(step.initial_state)
        xi[:12] = rng.uniform(-0.5, 0.5, 12)
        xi[12:] = np.clip(
            xi[12:] * (1 + 0.2 * rng.uniform(-1, 1, xi.size - 12)), cfg.lower, cfg.upper
        )
        xi[12:] += np.where(np.arange(xi.size - 12) >= xi.size - 12 - 72, 5e-4, 0.0)
        y_ca, xn_ca = step.evaluate(u, xi, step.default_parameters())
        y_np, xn_np = numpy_drnn_step(cfg, u_scale, inertia, dyn, u, xi, par)
        np.testing.assert_allclose(y_np, y_ca, rtol=1e-12, atol=1e-12 * np.max(np.abs(y_ca)))
        np.testing.assert_allclose(xn_np, xn_ca, rtol=1e-12, atol=1e-12)
        assert np.any(np.abs(xn_ca[12:] - xi[12:]) > 0)  # the step did adapt


def bad(tmp_path: Path, network: str) -> list:
    path = tmp_path / "bad.yaml"
    path.write_text(
        f"extends: {SCENARIOS / 'drnn_serial.yaml'}\nname: bad\ncompare: null\n"
        f"units:\n  smc:\n    controller: drnn_asmc\n    build:\n      network: {network}\n"
    )
    with pytest.raises(ScenarioError) as err:
        plan_scenario(path, allow_paths=[SCENARIOS])
    return [(p.path, p.message) for p in err.value.problems]


@pytest.mark.parametrize(
    ("network", "path", "words"),
    [
        ("{nodes: [6, 6]}", "network.nodes", "3 hidden layer"),
        ("{nodes: [6, 0, 6]}", "network.nodes[1]", ">= 1"),
        ("{init: {c: [1, 2, 3]}}", "network.init.c", "expected 1 or"),
        ("{init: {b: -1.2}}", "network.box.b", "excludes the initial"),
        ("{box: {b: [-1, 5]}}", "network.box.b", "> 0"),
        ("{rates: {c: -0.5}}", "network.rates.c", ">= 0"),
        ("{box: {W: [2, 5]}}", "network.box.W", "excludes the initial"),
        ("{box: {c: [3, 1]}}", "network.box.c", "lower bound above"),
        ("{rate: {W: 1}}", "network.rate", "unknown"),
    ],
)
def test_bad_network_settings_are_rejected_with_the_key_path(tmp_path, network, path, words):
    (problem,) = bad(tmp_path, network)
    assert problem[0] == f"units.smc.build.{path}", problem
    assert words in problem[1], problem


def test_lyapunov_function_does_not_grow_with_frozen_uncertainty():
    """V = 1/2 s^T M s + 1/2 theta~^T Gamma^-1 theta~ (eq. 6.22 with Gamma = diag(k_g)) along
    a closed loop on the true model (SerialDynamics, 1 ms semi-implicit Euler) holding a fixed
    pose under a constant disturbance, so dU (eq. 6.9) is frozen. theta* is the estimate the
    run converges to (its last value). After the 0.3 s transient V, sampled every 10 ms, never
    rises by more than 1e-3 of its value at 0.3 s (the tolerance covers the discrete step)."""
    params = M20iAParameters()
    dyn = SerialDynamics(params)
    step = asmc.make_drnn_asmc(params)
    inertia = 0.8 * np.diag(np.asarray(dyn.M(np.zeros(6)), float))
    _, _, gains = asmc.estimator_setup("drnn", None, inertia, asmc.LAMBDA_NN)
    q_, qd_, f_ = ca.SX.sym("q", 6), ca.SX.sym("qd", 6), ca.SX.sym("f", 6)
    rhs = f_ - dyn.coriolis_matrix(q_, qd_) @ qd_ - dyn.gravity(q_) - dyn.friction_torque(qd_)
    acc = ca.Function("acc", [q_, qd_, f_], [ca.solve(dyn.mass_matrix(q_), rhs)])
    q_d = np.array([0.3, 0.2, -0.2, 0.4, 0.3, 0.2])
    tau_d = np.array([2.0, 2.0, 2.0, 1.0, 1.0, 1.0])
    p, xi = step.default_parameters(), np.array(step.initial_state)
    q, qd = np.zeros(6), np.zeros(6)
    samples = []
    for k in range(1500):
        y, xi_n = step.evaluate(np.r_[q_d, np.zeros(12), q, qd], xi, p)
        if k % 10 == 0:
            samples.append((k * 1e-3, y[6:12].copy(), q.copy(), xi[12:].copy()))
        xi = xi_n
        qd = qd + 1e-3 * np.asarray(acc(q, qd, y[:6] - tau_d)).ravel()
        q = q + 1e-3 * qd
    theta_star = xi[12:]
    v = []
    for t, s, qk, theta in samples:
        m = np.asarray(dyn.M(qk), float)
        err = theta_star - theta
        v.append((t, 0.5 * s @ m @ s + 0.5 * np.sum(err**2 / np.where(gains > 0, gains, np.inf))))
    times, values = np.array(v).T
    after = values[times >= 0.3]
    assert after[0] > 0 and values[0] > after[0]  # the transient is where V falls
    rises = np.diff(after)
    print(f"V(0) = {values[0]:.4g}, V(0.3 s) = {after[0]:.4g}, largest rise {np.max(rises):.3g}")
    assert np.max(rises) <= 1e-3 * after[0], (np.max(rises), after[0])
