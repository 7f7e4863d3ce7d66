"""Task-space SMC with Kp, Ki auto-tuned per axis by a neural identifier (thesis 5.5.2-5.5.3).

The law is the SMC of controllers/task_smc.py (eqs. 5.4-5.10) with the PI part of eq. 5.8 in
the incremental form that eq. 5.22 implies (DESIGN.md section 13):

    Du_n(k) = Kp_n(k) (s_n(k) - s_n(k-1)) + Ki_n(k) T s_n(k),   u_n(k) = u_n(k-1) + Du_n(k)

which equals task_smc's Kp s + Ki I for constant gains (same bumpless start). Each axis n has
its own identifier (an RBF, BP or single-neuron network: `Identifier`) that predicts the
normalised pose from the previous increment and pose, x_n = [Du_n(k-1) / U_n,
(X_an(k-1) - home_n) / P_n], target (X_an(k) - home_n) / P_n (eq. 5.14), trained by the
momentum gradient rule of eq. 5.15 with derivatives by CasADi's AD (eq. 5.16 for the RBF).
Its input derivative is the Jacobian estimate dX_a/dDu of eq. 5.17; the gains follow
eqs. 5.18-5.22.

Normalisation. In SI units the raw increments of eq. 5.20 are ~1e-8 per step, so the gradient
is taken in normalised variables: e~ = e gamma / eps (the error relative to Theorem 1's bound
eps / gamma), s~ = s / eps, gains relative to their initial values, and the Jacobian relative
to the nominal one-sample sensitivity T^2 / (2 m_n) of the axis' nominal inertia m_n, which
is what U_n = 2 m_n P_n / T^2 makes the network's own input derivative J~:

    Kp_n <- Kp_n + eta_n Kp0_n e~_n J~_n (s~_n(k) - s~_n(k-1))
    Ki_n <- Ki_n + eta_n Ki0_n e~_n J~_n s~_n(k)

then projected onto the gain box (`damping_box`).

Gain box (a projection after every update, `damping_box`). Each gain stays in [gain_min,
gain_max] times its initial value, default 0.25..2, and Ki / Ki0 <= (Kp / Kp0)^2: the damping
ratio Kp / (2 sqrt(m Ki)) of the PI loop m s_dot = -Kp s - Ki int(s) never falls below its
initial value (1 with the default rates, lambda_i = lambda_p^2 / 4). Why both: with J~ > 0 the
rule of eq. 5.22 raises Ki whenever e s > 0, which a lagging loop gives on most samples (75-88 %
in pbvs_case1), so Ki ratchets to its limit, while Kp follows e (s(k) - s(k-1)), mostly the
AKF's rate noise on the rotations (eps = 0.01 rad/s is about that noise), and drifts either
way. With the old box (0.25..4, no damping bound) the gamma axis reached Kp 0.25-0.36 Kp0 under
Ki 4 Ki0 and diverged: pbvs_case1/2 on seeds 5-8, RBF/BP/SN, completed 7 of 24 runs; the 4 Kp0
limit came from Kp T / m < 2 of the plant alone; the linear loop of tests/test_z_loop_model.py
with the AKF at pbvs_case1's Q (no plant damping) has spectral radius 1.00-1.01 on the rotations
at 4 Kp0, 4 Ki0 and 0.94-0.97 at 2 Kp0, 4 Ki0.
gain_max 2 alone: 12 of 24; the damping bound alone (SN): 6 of 8; both: 20 of 24 (README,
chapter 5). Ki is lowered first; Kp is raised only where Ki sits at its floor lo Ki0.

Learning-rate bounds (what replaces eqs. 5.32-5.35, enforced at every sample and per axis).
With Dtheta = mu e* g (g = dX_f/dtheta), eqs. 5.32/5.33 reduce to a condition between mu(k)
and mu(k-1), and in eqs. 5.34/5.35 eta cancels out of DV2; eq. 5.44 sums reciprocals. The
readings used instead are the linearised one-step decrease of each Lyapunov term:
- identifier: the a-posteriori error is e* (1 - mu ||g||^2); |.| < |e*| needs
  0 < mu ||g||^2 < 2 (2 (1 + alpha) with momentum). Enforced: mu_n = min(mu, 1 / ||g_n||^2).
- gains: the increment changes Du by eta e~ J~ (Kp0 Ds~ Ds + Ki0 T s~ s), which changes the
  next error by -J Du, so e' = e (1 - eta G) with
  G = J~^2 (T^2 / 2 m) gamma (Kp0 Ds~^2 + Ki0 T s~^2); E of eq. 5.18 decreases for
  0 < eta G < 2. Enforced: eta_n = min(eta, 1 / G_n).

State xi = [flag, u(6), s(6), Du(6), X_a(6), Kp(6), Ki(6), theta(6 n), theta_prev(6 n)]
(`state_layout`); theta is stored axis after axis. Outputs: task_smc's, then Kp_k, Ki_k, mu_k,
eta_k (the gains and learning rates of the sample; FMI names differ from the parameters').
The first sample applies the start force (as task_smc), sets Du = 0 and does not learn.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from controllers import task_smc as ts
from controllers.build_options import build_options
from controllers.layout import Field, Layout
from controllers.parallel_dynamics import ParallelDynamics
from controllers.spec import StepFunction

POSE_SCALE = (0.03, 0.03, 0.03, 0.06, 0.06, 0.06)  # m, rad: the chapter-5 motion amplitude

TUNING = Layout(
    "tuning parameter",
    (
        Field("mu", 1, "", "identifier learning rate (eq. 5.16), upper limit of mu_n", None),
        Field("eta", 1, "", "gain learning rate (eq. 5.20), upper limit of eta_n", None),
        Field("alpha", 1, "", "momentum coefficient (eq. 5.15)", None),
        Field("gain_min", 1, "", "lower gain limit, times the initial gain", 0.25),
        Field("gain_max", 1, "", "upper gain limit, times the initial gain", 2.0),
        Field("pose_scale", 6, "", "pose normalisation P_n of the identifier [m, rad]", POSE_SCALE),
        Field("force_scale", 6, "", "increment normalisation U_n = 2 m_n P_n / T^2 [N, N m]", None),
        Field("inertia", 6, "", "nominal inertia m_n of the Jacobian scale T^2 / (2 m_n)", None),
    ),
)
PARAMETERS = ts.PARAMETERS + TUNING
OUTPUTS = ts.OUTPUTS + Layout(
    "tuned output",
    (
        Field("Kp_k", 6, "", "proportional gains Kp(k) of this sample (eq. 5.19)"),
        Field("Ki_k", 6, "", "integral gains Ki(k) of this sample (eq. 5.19)"),
        Field("mu_k", 6, "", "identifier learning rate used at this sample (bounded)"),
        Field("eta_k", 6, "", "gain learning rate used at this sample (bounded)"),
    ),
)


@dataclass(frozen=True)
class Identifier:
    """One axis' network: X_f~ = predict(x~, theta), x~ = [Du~, X_a~] (normalised)."""

    name: str
    theta0: tuple[float, ...]
    predict: Callable[[ca.SX, ca.SX], ca.SX]
    project: Callable[[ca.SX], ca.SX] = lambda theta: theta  # e.g. a floor on RBF widths
    mu: float = 0.2
    eta: float = 0.2
    alpha: float = 0.05

    @property
    def n_theta(self) -> int:
        return len(self.theta0)


def state_layout(n_theta: int) -> Layout:
    """The state xi (module docstring); theta is stored axis after axis."""
    return Layout(
        "tuned state",
        (
            Field("flag", 1, "", "1 after the first sample"),
            Field("u", 6, "", "PI part u(k-1) of the force (incremental form)"),
            Field("s", 6, "", "sliding variable s(k-1)"),
            Field("du", 6, "", "increment Du(k-1)"),
            Field("x", 6, "", "filtered pose X_a(k-1)"),
            Field("Kp", 6, "", "gains Kp(k-1)"),
            Field("Ki", 6, "", "gains Ki(k-1)"),
            Field("theta", 6 * n_theta, "", "identifier parameters theta(k-1)"),
            Field("theta_prev", 6 * n_theta, "", "identifier parameters theta(k-2) (momentum)"),
        ),
    )


def _learn(ident: Identifier, x: ca.SX, target: ca.SX, theta: ca.SX, prev: ca.SX, par):
    """One identifier update (eqs. 5.14-5.16): new theta, bounded mu, and the Jacobian J~."""
    xs, ts_ = ca.SX.sym("x", 2), ca.SX.sym("theta", ident.n_theta)
    out = ident.predict(xs, ts_)
    grad = ca.Function("grad", [xs, ts_], [out, ca.gradient(out, ts_)])
    dxf = ca.Function("dxf", [xs, ts_], [ca.gradient(out, xs)[0]])
    y, g = grad(x, theta)
    e_star = target - y
    mu = ca.fmin(par["mu"], 1.0 / ca.dot(g, g))
    new = ident.project(theta + mu * e_star * g + par["alpha"] * (theta - prev))
    return new, mu, dxf(x, new)


def _tune(kp, ki, j, e, s, s_prev, par, n):
    """Gain increments of eqs. 5.18-5.22 in normalised form, bounded eta (module docstring)."""
    kp0, ki0, gam, eps, dt = par["Kp"][n], par["Ki"][n], par["gamma"][n], par["eps"][n], par["dt"]
    e_n, s_n, ds_n = e * gam / eps, s / eps, (s - s_prev) / eps
    g = j**2 * dt**2 / (2.0 * par["inertia"][n]) * gam * (kp0 * ds_n**2 + ki0 * dt * s_n**2)
    eta = ca.fmin(par["eta"], 1.0 / g)
    lo, hi = par["gain_min"], par["gain_max"]
    kp = ca.fmin(ca.fmax(kp + eta * kp0 * e_n * j * ds_n, lo * kp0), hi * kp0)
    ki = ca.fmin(ca.fmax(ki + eta * ki0 * e_n * j * s_n, lo * ki0), hi * ki0)
    return (*damping_box(kp, ki, kp0, ki0, lo), eta)


def damping_box(kp, ki, kp0, ki0, lo):
    """Keep Ki / Ki0 <= (Kp / Kp0)^2: the PI loop's damping never below the initial one.

    Ki is lowered first (it is the gain that ratchets); Kp is raised only where Ki sits at
    its floor lo Ki0 (module docstring, "Gain box")."""
    ki = ca.fmin(ki, ca.fmax(ki0 * (kp / kp0) ** 2, lo * ki0))
    return ca.fmax(kp, kp0 * ca.sqrt(ki / ki0)), ki


def _defaults(dyn, ident: Identifier, overrides, hold_pose) -> dict[str, object]:
    d = ts.base_defaults(dyn, overrides, hold_pose)
    m = ts.nominal_inertia(dyn, float(np.asarray(d["nominal_scale"])))
    scale = np.asarray(overrides.get("pose_scale", POSE_SCALE), float)
    dt = float(np.asarray(overrides.get("dt", ts.DT)))
    d |= {"mu": ident.mu, "eta": ident.eta, "alpha": ident.alpha}
    d |= {"pose_scale": scale, "inertia": m, "force_scale": 2 * m * scale / dt**2}
    return d


def make_tuned_smc(
    ident: Identifier,
    name: str,
    description: str,
    dyn: ParallelDynamics | None = None,
    hold_pose: Sequence[float] | None = None,
    **overrides,
) -> StepFunction:
    """The auto-tuned task SMC with identifier `ident`; `overrides` replace parameter defaults."""
    dyn = dyn or ParallelDynamics()
    parameters = PARAMETERS.named(f"{name} parameter")
    values = parameters.resolve(overrides, _defaults(dyn, ident, overrides, hold_pose))
    nt = ident.n_theta
    state = state_layout(nt)
    u, xi, p = ts.INPUTS.symbol("u"), state.symbol("xi"), parameters.symbol("p")
    par, st = parameters.split(p), state.split(xi)
    sv = ts.sliding(ts.INPUTS.split(u), par["gamma"])
    s, e, x_a = sv["s"], sv["e"], ts.model_pose(sv["x_a"])
    tau_c = par["nominal_scale"] * ts.nominal_force(
        dyn, x_a, sv["xd_a"], sv["xr_dot"], sv["xr_ddot"]
    )
    tau_r = par["Kr"] * ts.sat(s / par["eps"])
    u0 = ts.start_force(dyn, x_a, par["tau_hold"]) - tau_c - tau_r
    u_first = ca.if_else(par["bumpless"] > 0.5, u0, par["Kp"] * s + par["Ki"] * (par["dt"] * s))
    started = st["flag"] > 0.5
    s_prev, x_prev = st["s"], st["x"]
    pose_n = (sv["x_a"] - ca.DM(ts.HOME)) / par["pose_scale"]
    prev_n = (x_prev - ca.DM(ts.HOME)) / par["pose_scale"]
    du_n = st["du"] / par["force_scale"]
    theta, theta_prev = st["theta"], st["theta_prev"]
    new_theta, kps, kis, mus, etas = [], [], [], [], []
    for n in range(6):
        blk = slice(n * nt, (n + 1) * nt)
        x_in = ca.vertcat(du_n[n], prev_n[n])
        th, mu, j = _learn(ident, x_in, pose_n[n], theta[blk], theta_prev[blk], par)
        k_p, k_i, eta = _tune(st["Kp"][n], st["Ki"][n], j, e[n], s[n], s_prev[n], par, n)
        new_theta.append(ca.if_else(started, th, theta[blk]))
        kps.append(ca.if_else(started, k_p, par["Kp"][n]))
        kis.append(ca.if_else(started, k_i, par["Ki"][n]))
        mus.append(ca.if_else(started, mu, par["mu"]))
        etas.append(ca.if_else(started, eta, par["eta"]))
    kp, ki = ca.vertcat(*kps), ca.vertcat(*kis)
    du = kp * (s - s_prev) + ki * (par["dt"] * s)
    u_k = ca.if_else(started, st["u"] + du, u_first)
    force = tau_c + u_k + tau_r
    y = OUTPUTS.compose(
        tau=dyn.crank_torques(x_a, force),
        force=force,
        s=s,
        e=e,
        Kp_k=kp,
        Ki_k=ki,
        mu_k=ca.vertcat(*mus),
        eta_k=ca.vertcat(*etas),
    )
    xi_next = state.compose(
        flag=1.0,
        u=u_k,
        s=s,
        du=ca.if_else(started, du, ca.DM.zeros(6)),
        x=sv["x_a"],
        Kp=kp,
        Ki=ki,
        theta=ca.vertcat(*new_theta),
        theta_prev=theta,
    )
    fun = ca.Function(name, [u, xi, p], [y, xi_next], ["u", "xi", "p"], ["y", "xi_next"])
    theta0 = np.tile(ident.theta0, 6)
    initial = {"Kp": values["Kp"], "Ki": values["Ki"], "theta": theta0, "theta_prev": theta0}
    return StepFunction.from_layouts(
        name,
        description,
        fun,
        inputs=ts.INPUTS,
        outputs=OUTPUTS,
        parameters=parameters,
        state=state,
        values=values,
        initial=initial,
    )


BUILD_OPTIONS = build_options("tuned_smc", PARAMETERS, ts.HoldPose)
