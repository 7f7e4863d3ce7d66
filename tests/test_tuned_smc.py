"""Auto-tuned task SMC (RBF/BP/single neuron, eqs. 5.12-5.22) against numpy transcriptions.

The networks' gradients are written out by hand here (the law takes them from CasADi's AD),
the tuning and the incremental law of eq. 5.22 are transcribed from the module docstring of
controllers/tuned_smc.py. The nominal-model part (tau_c + tau_r) is task_smc's, tested in
test_task_smc.py; it is taken from task_smc's own output here. The closed loop integrates the
true task-space model M X_ddot + C X_dot + G + tau_f = F (controllers/parallel_dynamics.py)
with noisy pose and rate measurements, so the tuning sees realistic, correlated errors.
"""

from __future__ import annotations

import numpy as np
import pytest

from controllers.bp_tuner import make_bp_smc
from controllers.parallel_dynamics import ParallelDynamics, numeric
from controllers.rbf_tuner import make_rbf_smc
from controllers.sn_tuner import make_sn_smc
from controllers.spec import unpack
from controllers.task_smc import HOME, make_task_smc
from controllers.tuned_smc import state_layout

HOME_A = np.asarray(HOME)


def sig(z):
    return 1.0 / (1.0 + np.exp(-z))


def rbf_np(x, th):
    """exp(-||x - c||^2 / (2 b^2)) network: output, d/dtheta, d/dx_1 (analytic)."""
    w, b, c1, c2 = th[:6], th[6:12], th[12:18], th[18:24]
    r2 = (x[0] - c1) ** 2 + (x[1] - c2) ** 2
    h = np.exp(-r2 / (2 * b**2))
    g = np.concatenate(
        [h, w * h * r2 / b**3, w * h * (x[0] - c1) / b**2, w * h * (x[1] - c2) / b**2]
    )
    return w @ h, g, np.sum(w * h * (c1 - x[0]) / b**2)


def rbf_project(th):
    return np.concatenate([th[:6], np.maximum(th[6:12], 0.1), th[12:]])


def bp_np(x, th):
    w1, w2, v = th[:6], th[6:12], th[12:]
    h = sig(w1 * x[0] + w2 * x[1] - 0.6)
    dh = h * (1 - h)
    return v @ h, np.concatenate([v * dh * x[0], v * dh * x[1], h]), np.sum(v * dh * w1)


def sn_np(x, th):
    a = sig(th[0] * x[0] + th[1] * x[1] - 0.6)
    d = 4 * a * (1 - a)
    return 4 * (a - 0.5), d * np.asarray(x, float), d * th[0]


NETS = {
    "rbf": (make_rbf_smc, rbf_np, rbf_project),
    "bp": (make_bp_smc, bp_np, lambda th: th),
    "sn": (make_sn_smc, sn_np, lambda th: th),
}


@pytest.fixture(scope="module")
def dyn():
    return ParallelDynamics()


def tuned_numpy(net, project, u, st, p, base, hold_force):
    """One sample of the tuned law; st is the state as a dict (updated copy returned)."""
    x_d, xd_d, _, x_a, xd_a = (u[6 * k : 6 * k + 6] for k in range(5))
    e = x_d - x_a
    s = xd_d - xd_a + p["gamma"] * e
    dt = p["dt"][0]
    new = {k: np.array(v, float) for k, v in st.items()}
    new["mu"], new["eta"], new["bound_mu"], new["bound_eta"] = (np.zeros(6) for _ in range(4))
    if st["flag"][0] < 0.5:
        u_k = hold_force - base if p["bumpless"][0] > 0.5 else p["Kp"] * s + p["Ki"] * dt * s
        new["du"] = np.zeros(6)
        new["Kp"], new["Ki"] = p["Kp"].copy(), p["Ki"].copy()
        new["mu"][:], new["eta"][:] = p["mu"][0], p["eta"][0]
    else:
        nt = len(st["theta"]) // 6
        pose_n = (x_a - HOME_A) / p["pose_scale"]
        prev_n = (st["x"] - HOME_A) / p["pose_scale"]
        du_n = st["du"] / p["force_scale"]
        for n in range(6):
            b = slice(n * nt, (n + 1) * nt)
            th, prev = st["theta"][b], st["theta_prev"][b]
            x = np.array([du_n[n], prev_n[n]])
            y, g, _ = net(x, th)
            mu = min(p["mu"][0], 1.0 / (g @ g))
            th_new = project(th + mu * (pose_n[n] - y) * g + p["alpha"][0] * (th - prev))
            j = net(x, th_new)[2]
            gam, eps, kp0, ki0 = p["gamma"][n], p["eps"][n], p["Kp"][n], p["Ki"][n]
            en, sn, dsn = e[n] * gam / eps, s[n] / eps, (s[n] - st["s"][n]) / eps
            big_g = j**2 * dt**2 / (2 * p["inertia"][n]) * gam * (kp0 * dsn**2 + ki0 * dt * sn**2)
            eta = min(p["eta"][0], 1.0 / big_g) if big_g > 0 else p["eta"][0]
            lo, hi = p["gain_min"][0], p["gain_max"][0]
            new["Kp"][n] = np.clip(st["Kp"][n] + eta * kp0 * en * j * dsn, lo * kp0, hi * kp0)
            new["Ki"][n] = np.clip(st["Ki"][n] + eta * ki0 * en * j * sn, lo * ki0, hi * ki0)
            # damping box: Ki / Ki0 <= (Kp / Kp0)^2, Ki lowered first, Kp raised at Ki's floor
            new["Ki"][n] = min(new["Ki"][n], max(ki0 * (new["Kp"][n] / kp0) ** 2, lo * ki0))
            new["Kp"][n] = max(new["Kp"][n], kp0 * np.sqrt(new["Ki"][n] / ki0))
            new["theta"][b], new["theta_prev"][b] = th_new, th
            new["mu"][n], new["eta"][n] = mu, eta
            new["bound_mu"][n], new["bound_eta"][n] = mu * (g @ g), eta * big_g
        new["du"] = new["Kp"] * (s - st["s"]) + new["Ki"] * dt * s
        u_k = st["u"] + new["du"]
    new["flag"][:], new["u"], new["s"], new["x"] = 1.0, u_k, s, x_a.copy()
    return base + u_k, s, e, new


def state_dict(xi, nt):
    return {k: np.asarray(xi[sl], float).copy() for k, sl in state_layout(nt).slices.items()}


def true_step(dyn, x, xd, force, dt, substeps=10):
    """Semi-implicit Euler on the true model, force held over the sample."""
    h = dt / substeps
    for _ in range(substeps):
        m, c_xd, g, tau_f, _ = dyn.task_terms(x, xd, 0.0, 0.0)
        rhs = np.asarray(force - (c_xd + g + tau_f), float).ravel()
        xd = xd + h * np.linalg.solve(np.asarray(m, float), rhs)
        x = x + h * xd
    return x, xd


def closed_loop(dyn, steps, n, seed=7):
    """Run the given step functions side by side on one loop driven by steps[0]'s force.

    Yields (k, u, [(y, xi_before, xi_after) per step function])."""
    rng = np.random.default_rng(seed)
    ps = [s.default_parameters() for s in steps]
    xis = [np.asarray(s.initial_state) for s in steps]
    dt = unpack(steps[0].parameters, ps[0])["dt"][0]
    x, xd = HOME_A.copy(), np.zeros(6)
    amp = np.array([4e-3, 4e-3, 3e-3, 0.01, 0.01, 0.01])
    w = 0.8
    for k in range(n):
        t = k * dt
        ref = HOME_A + amp * np.sin(w * t)
        u = np.concatenate(
            [ref, amp * w * np.cos(w * t), -amp * w**2 * np.sin(w * t),
             x + rng.normal(0, 1e-4, 6), xd + rng.normal(0, 2e-3, 6)]
        )  # fmt: skip
        outs = []
        for i, s in enumerate(steps):
            y, xn = s.evaluate(u, xis[i], ps[i])
            outs.append((y, xis[i], xn))
            xis[i] = xn
        yield k, u, outs
        x, xd = true_step(dyn, x, xd, outs[0][0][6:12], dt)


@pytest.mark.parametrize("kind", list(NETS))
def test_step_matches_numpy_transcription_along_a_closed_loop(dyn, kind):
    make, net, project = NETS[kind]
    step = make(dyn, hold_pose=HOME)
    task = make_task_smc(dyn, hold_pose=HOME)
    p = unpack(step.parameters, step.default_parameters())
    pt = unpack(task.parameters, task.default_parameters())
    nt = (step.n_x - 37) // 12
    st = state_dict(np.asarray(step.initial_state), nt)
    moved = 0.0
    for _, u, ((y, _, xn), (yt, _, xt)) in closed_loop(dyn, [step, task], 40):
        x_a = u[18:24]
        j_inv = numeric(dyn.inverse_jacobian, x_a)
        s_t = yt[12:18]
        base = yt[6:12] - pt["Kp"] * s_t - pt["Ki"] * xt[1:7]  # tau_c + tau_r
        force, s, e, st = tuned_numpy(net, project, u, st, p, base, j_inv.T @ p["tau_hold"])
        tau = np.linalg.solve(j_inv.T, force)
        ref = np.concatenate([tau, force, s, e, st["Kp"], st["Ki"], st["mu"], st["eta"]])
        np.testing.assert_allclose(y, ref, rtol=1e-10, atol=1e-10)
        got = state_dict(xn, nt)
        for key in ("theta", "theta_prev", "Kp", "Ki", "du", "u"):
            np.testing.assert_allclose(got[key], st[key], rtol=1e-10, atol=1e-12, err_msg=key)
        moved = max(moved, np.max(np.abs(st["Ki"] / p["Ki"] - 1)))
    assert moved > 1e-6  # the comparison covered moving gains, not only the frozen start


@pytest.mark.parametrize("kind", list(NETS))
def test_learning_rates_stay_inside_the_enforced_bounds(dyn, kind):
    """mu ||g||^2 <= 1 and eta G <= 1 at every sample (tuned_smc docstring); with large
    nominal rates the bounds are what limits them, and the gains stay in their box."""
    make, net, project = NETS[kind]
    step = make(dyn, hold_pose=HOME, mu=50.0, eta=1e4)
    p = unpack(step.parameters, step.default_parameters())
    nt = (step.n_x - 37) // 12
    st = state_dict(np.asarray(step.initial_state), nt)
    task = make_task_smc(dyn, hold_pose=HOME)
    pt = unpack(task.parameters, task.default_parameters())
    bound_hits = np.zeros(2)
    for k, u, ((y, _, _), (yt, _, xt)) in closed_loop(dyn, [step, task], 40):
        base = yt[6:12] - pt["Kp"] * yt[12:18] - pt["Ki"] * xt[1:7]
        hold = numeric(dyn.inverse_jacobian, u[18:24]).T @ p["tau_hold"]
        _, _, _, st = tuned_numpy(net, project, u, st, p, base, hold)
        if k == 0:
            continue
        assert np.all(st["bound_mu"] <= 1.0 + 1e-9) and np.all(st["bound_eta"] <= 1.0 + 1e-9)
        mu, eta = y[36:42], y[42:48]
        bound_hits += [np.sum(mu < 50.0), np.sum(eta < 1e4)]
        kp, ki = y[24:30] / p["Kp"], y[30:36] / p["Ki"]
        lo, hi = p["gain_min"][0], p["gain_max"][0]
        assert np.all((kp >= lo - 1e-12) & (kp <= hi + 1e-12))
        assert np.all((ki >= lo - 1e-12) & (ki <= hi + 1e-12))
        assert np.all(ki <= kp**2 * (1 + 1e-12))  # the damping box
    assert np.all(bound_hits > 0), bound_hits


@pytest.mark.parametrize("kind", list(NETS))
def test_default_tuning_moves_the_gains_inside_their_limits(dyn, kind):
    make = NETS[kind][0]
    step = make(dyn, hold_pose=HOME)
    p = unpack(step.parameters, step.default_parameters())
    ratios = []
    for _, _, ((y, _, _),) in closed_loop(dyn, [step], 90):
        ratios.append(np.concatenate([y[24:30] / p["Kp"], y[30:36] / p["Ki"]]))
    ratios = np.asarray(ratios)
    assert np.all((ratios >= p["gain_min"][0] - 1e-12) & (ratios <= p["gain_max"][0] + 1e-12))
    assert np.all(ratios[:, 6:] <= ratios[:, :6] ** 2 * (1 + 1e-12))  # the damping box
    assert np.max(np.abs(ratios[-1] - 1)) > 0.01, ratios[-1]


@pytest.mark.parametrize("kind", list(NETS))
def test_frozen_tuning_equals_task_smc(dyn, kind):
    """eta = 0 freezes the gains: the incremental law of eq. 5.22 is then task_smc's
    Kp s + Ki I (same bumpless start) up to rounding; mu = 0 also freezes the network."""
    make = NETS[kind][0]
    step = make(dyn, hold_pose=HOME, eta=0.0, mu=0.0)
    task = make_task_smc(dyn, hold_pose=HOME)
    nt = (step.n_x - 37) // 12
    for _, _, ((y, _, xn), (yt, _, _)) in closed_loop(dyn, [step, task], 40):
        np.testing.assert_allclose(y[:24], yt, rtol=1e-12, atol=1e-11)
        last = xn
    np.testing.assert_array_equal(
        state_dict(last, nt)["theta"],
        np.asarray(step.initial_state)[state_layout(nt).slices["theta"]],
    )


@pytest.mark.parametrize("make", [make_rbf_smc, make_bp_smc, make_sn_smc])
def test_factories_work_without_arguments_and_start_finite_anywhere(make):
    step = make()
    y, xi = step.evaluate(np.zeros(30), np.asarray(step.initial_state), step.default_parameters())
    assert np.all(np.isfinite(y)) and np.all(np.isfinite(xi))
    y, xi = step.evaluate(np.zeros(30), xi, step.default_parameters())
    assert np.all(np.isfinite(y)) and np.all(np.isfinite(xi))
