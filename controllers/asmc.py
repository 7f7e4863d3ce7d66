"""Adaptive sliding mode control of the serial robot with a neural uncertainty estimate
(thesis 6.5.3, eq. 6.20): DRNN-ASMC, and the RNN-ASMC and RBF-ASMC of section 6.6.2.

    e = q_d - q,  s = e_dot + zeta e,  qd_r = qd_d + zeta e,  qdd_r = qdd_d + zeta e_dot
                                                                        (eqs. 6.4-6.6)
    tau_n = M0 qdd_r + C0 qd_r + G0 + tau_f0                            (eq. 6.8)
    tau = tau_n + dU_hat + Ks s + Ki int(s) dt + Kr sw(s)               (eq. 6.20)

dU_hat is the network's estimate of the lumped uncertainty dU of eq. 6.9 (eq. 6.18), from the
inputs X = [e_1, e_dot_1, ..., e_6, e_dot_6] and its own previous output, adapted by eq. 6.30
on the estimates (controllers/nn_estimators.py: law, discretisation, projection box).

The SMC part is controllers/smc.py's, with the same parameter ports and defaults (gains as
rates times the nominal inertia: the thesis' Ks = 180, Ki = 120, Kr0 = 50 on every joint would
be unstable on the wrist at 1 ms, see smc.py); Kr is constant. sw(s) = sat(s / phi) by default
(switching = 1): with sgn (eq. 6.10) the torque jumps by 2 Kr between 1 ms samples whenever s
changes sign (smc.py, "Boundary layer").

Discretisation at dt (the controller period, 1 ms): the integral of s by forward Euler
(xi_I(k+1) = xi_I(k) + dt s_k, tau_k uses xi_I(k), as smc.py); the network by forward Euler
with projection (nn_estimators.py); the feedback Y_(k-1) is the previous sample's output.

Network scale. u_scale_j = ACCEL m_j / sum_i G_L,i(0) (m_j the nominal inertia of joint j):
the thesis' initial weights 1 then estimate ACCEL m_j = 0.1 rad/s^2 x m_j. Rates are the
integral actions lambda_g (1/s^2) each parameter group contributes at the initial parameters
(nn_estimators.adaptation_gains): lambda_W = LAMBDA_NN = lambda_i of the SMC, so the estimate's
initial action equals the SMC integral's; the inner groups (b, c, W_n) get INNER x that.

State xi = [int(s) (6), Y_(k-1) (6), theta (n_theta)]; outputs tau, s, e and dU_hat.
Build options: `network` (nn_estimators.network_config: nodes, init, box, rates).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import casadi as ca
import numpy as np

from afp_cell.m20ia import M20iAParameters
from controllers import smc
from controllers.build_options import build_options
from controllers.layout import Field, Layout
from controllers.nn_estimators import (
    N_IN,
    NetworkConfig,
    adaptation_gains,
    estimator_step,
    network_config,
    output_scale,
)
from controllers.serial_dynamics import SerialDynamics
from controllers.spec import StepFunction
from cosim.kind import option

ACCEL = 0.1  # rad/s^2: what the initial weights estimate, times the joint inertia
LAMBDA_NN = smc.LAMBDA_I
INNER = 1e-4
DESCRIPTIONS = {
    "drnn": "DRNN-based adaptive SMC of the serial robot (eqs. 6.4-6.30)",
    "rnn": "adaptive SMC of the serial robot with a shallow recurrent network (6.6.2)",
    "rbf": "adaptive SMC of the serial robot with a shallow RBF network (6.6.2)",
}


INPUTS = smc.INPUTS.named("asmc input")
OUTPUTS = Layout(
    "asmc output",
    smc.OUTPUTS.fields + (Field("dU_hat", 6, "N.m", "estimated lumped uncertainty (eq. 6.18)"),),
)
PARAMETERS = Layout(
    "asmc parameter",
    tuple(replace(f, default=1.0) if f.name == "switching" else f for f in smc.PARAMETERS.fields),
)


def switching_term(s: ca.SX, phi: ca.SX, switching: ca.SX) -> ca.SX:
    """sat(s / phi) if switching = 1, sgn(s) (eq. 6.10) if 0."""
    sat = ca.fmin(ca.fmax(s / phi, -1.0), 1.0)
    return ca.if_else(switching > 0.5, sat, ca.sign(s))


def default_rates(lam: float) -> dict[str, float]:
    return {"W": lam, "b": INNER * lam, "c": INNER * lam, "Wn": INNER * lam}


def estimator_setup(kind: str, network, inertia: np.ndarray, lam: float):
    """(NetworkConfig, u_scale, Gamma's diagonal) of a `kind` network for axes of `inertia`."""
    cfg = network_config(kind, network, default_rates(lam))
    u_scale = output_scale(cfg, inertia, ACCEL)
    return cfg, u_scale, adaptation_gains(cfg, u_scale, inertia)


def interleave(e: ca.SX, e_dot: ca.SX) -> ca.SX:
    """X = [e_1, e_dot_1, ..., e_6, e_dot_6] (the input of eq. 6.12)."""
    return ca.vertcat(*[v for k in range(6) for v in (e[k], e_dot[k])])


def state_layout(cfg: NetworkConfig) -> Layout:
    return Layout(
        "asmc state",
        (
            Field("integral", 6, "rad", "integral of s up to t_k"),
            Field("y", 6, "", "network output Y of the previous sample (fed back, eq. 6.12)"),
            Field("theta", cfg.network.n_theta, "", "network parameters (nn_estimators.py)"),
        ),
    )


def make_asmc(
    kind: str, params: M20iAParameters | None = None, network=None, **overrides: object
) -> StepFunction:
    """The `kind` ('drnn', 'rnn', 'rbf') ASMC; `overrides` replace smc.py's parameter defaults."""
    params = params or M20iAParameters()
    scale = float(np.asarray(overrides.get("nominal_scale", 0.8)))
    dyn = SerialDynamics(params)
    inertia = scale * np.diag(np.asarray(dyn.M(np.zeros(6)), float))
    cfg, u_scale, _ = estimator_setup(kind, network, inertia, LAMBDA_NN)
    values = PARAMETERS.resolve(overrides, smc.default_gains(params, scale))
    state = state_layout(cfg)
    return StepFunction.from_layouts(
        f"{kind}_asmc",
        DESCRIPTIONS[kind],
        _build(dyn, cfg, inertia, u_scale, kind),
        inputs=INPUTS,
        outputs=OUTPUTS,
        parameters=PARAMETERS,
        state=state,
        values=values,
        initial={"theta": cfg.theta0},
    )


def _build(dyn: SerialDynamics, cfg: NetworkConfig, inertia, u_scale, kind: str) -> ca.Function:
    state = state_layout(cfg)
    u, xi, p = INPUTS.symbol("u"), state.symbol("xi"), PARAMETERS.symbol("p")
    inp, st, par = INPUTS.split(u), state.split(xi), PARAMETERS.split(p)
    q, qd = inp["q"], inp["qd"]
    e, e_dot = inp["q_d"] - q, inp["qd_d"] - qd
    s = e_dot + par["zeta"] * e
    qd_r, qdd_r = inp["qd_d"] + par["zeta"] * e, inp["qdd_d"] + par["zeta"] * e_dot
    m, c = dyn.mass_matrix(q), dyn.coriolis_matrix(q, qd)
    tau_n = par["nominal_scale"] * (m @ qdd_r + c @ qd_r + dyn.gravity(q) + dyn.friction_torque(qd))
    x = interleave(e, e_dot)
    assert x.shape[0] == N_IN
    du_hat, y, theta_next = estimator_step(
        cfg, inertia, x, st["y"], st["theta"], s, ca.DM(u_scale), par["dt"]
    )
    sw = switching_term(s, par["phi"], par["switching"])
    tau = tau_n + du_hat + par["Ks"] * s + par["Ki"] * st["integral"] + par["Kr"] * sw
    tau = ca.fmin(ca.fmax(tau, -par["tau_max"]), par["tau_max"])
    y_out = OUTPUTS.compose(tau=tau, s=s, e=e, dU_hat=du_hat)
    xi_next = state.compose(integral=st["integral"] + par["dt"] * s, y=y, theta=theta_next)
    return ca.Function(
        f"{kind}_asmc", [u, xi, p], [y_out, xi_next], ["u", "xi", "p"], ["y", "xi_next"]
    )


def make_drnn_asmc(
    params: M20iAParameters | None = None, network=None, **overrides
) -> StepFunction:
    """DRNN-ASMC: three Gaussian layers of 6 nodes with output -> input feedback (6.5.2)."""
    return make_asmc("drnn", params, network, **overrides)


def make_rnn_asmc(params: M20iAParameters | None = None, network=None, **overrides) -> StepFunction:
    """RNN-ASMC: one recurrent Gaussian layer (section 6.6.2)."""
    return make_asmc("rnn", params, network, **overrides)


def make_rbf_asmc(params: M20iAParameters | None = None, network=None, **overrides) -> StepFunction:
    """RBF-ASMC: one Gaussian layer, no feedback (section 6.6.2)."""
    return make_asmc("rbf", params, network, **overrides)


@dataclass(frozen=True)
class NetworkOption:
    """The estimator's network, checked in depth by nn_estimators.network_config."""

    network: dict[str, Any] = option(None, "nodes, init, box, rates of the estimator network")


BUILD_OPTIONS = build_options("asmc", PARAMETERS, NetworkOption)
