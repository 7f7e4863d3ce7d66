"""Task-space adaptive SMCs of the 6-RSS parallel robot with a neural uncertainty estimate
(thesis 6.5.3 in task space, eqs. 6.3 and 6.20): DRNN-, RNN- and RBF-ASMC of section 6.6.

The law is the task SMC of controllers/task_smc.py (eqs. 5.4-5.10: filtered pose X_a from the
AKF, nominal model 0.8 x true, boundary layer sat(s / eps), bumpless start, crank torques
J_inv^-T F for the torque-to-position transformer) with the network's estimate added:

    F = tau_c + Kp s + Ki int(s) dt + Kr sat(s / eps) + dU_hat                 (eq. 6.20)

dU_hat (eq. 6.18) from X = [e_1, e_dot_1, ..., e_6, e_dot_6] (pose errors and rates) and the
previous output, adapted by eq. 6.30 on the estimates (controllers/nn_estimators.py), with the
same scale choices as the joint-space controllers (controllers/asmc.py): output scale from the
nominal task inertia m_n at home, W's rate lambda_W = task_smc's lambda_i (1/s^2), inner
groups asmc.INNER x that. Discretised at the 29 Hz sample period T (forward Euler + box).

Gains. The thesis' Ks = 160, Ki = 100, Kr0 = 40 (parallel, simulation) would be unstable at
T = 34.483 ms on this model's inertia (Kp T / M ~ 23 on the rotations, task_smc.py): the task
SMC's defaults (rates times the nominal inertia) are used, the same for all four controllers.
At the first sample the integral is set so that F equals the holding force (bumpless = 1),
now with the initial estimate included.

State xi = [started, int(s) (6), Y_(k-1) (6), theta]; outputs task_smc's plus dU_hat.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca

from controllers import asmc
from controllers import task_smc as ts
from controllers.build_options import build_options
from controllers.layout import Field, Layout
from controllers.nn_estimators import NetworkConfig, estimator_step
from controllers.parallel_dynamics import ParallelDynamics
from controllers.spec import StepFunction

LAMBDA_NN = ts.LAMBDA_I
INPUTS = ts.INPUTS.named("task_asmc input")
OUTPUTS = Layout(
    "task_asmc output",
    ts.OUTPUTS.fields + (Field("dU_hat", 6, "", "estimated lumped uncertainty [N, N m]"),),
)
PARAMETERS = ts.PARAMETERS.named("task_asmc parameter")
DESCRIPTIONS = {
    "drnn": "DRNN-based adaptive task-space SMC of the 6-RSS robot (eqs. 6.11-6.30)",
    "rnn": "task-space adaptive SMC of the 6-RSS robot, shallow recurrent network (6.6.2)",
    "rbf": "task-space adaptive SMC of the 6-RSS robot, shallow RBF network (6.6.2)",
}


def state_layout(cfg: NetworkConfig) -> Layout:
    return Layout(
        "task_asmc state",
        (
            Field("started", 1, "", "1 after the first sample"),
            Field("integral", 6, "", "integral I of s (eq. 5.8)"),
            Field("y", 6, "", "network output Y of the previous sample (fed back, eq. 6.12)"),
            Field("theta", cfg.network.n_theta, "", "network parameters (nn_estimators.py)"),
        ),
    )


def make_task_asmc(
    kind: str,
    dyn: ParallelDynamics | None = None,
    hold_pose: Sequence[float] | None = None,
    network=None,
    **overrides: object,
) -> StepFunction:
    """The `kind` ('drnn', 'rnn', 'rbf') task ASMC; `overrides` replace task_smc's defaults."""
    dyn = dyn or ParallelDynamics()
    values = PARAMETERS.resolve(overrides, ts.base_defaults(dyn, overrides, hold_pose))
    inertia = ts.nominal_inertia(dyn, float(values["nominal_scale"][0]))
    cfg, u_scale, _ = asmc.estimator_setup(kind, network, inertia, LAMBDA_NN)
    state = state_layout(cfg)
    u, xi, p = INPUTS.symbol("u"), state.symbol("xi"), PARAMETERS.symbol("p")
    st, par = state.split(xi), PARAMETERS.split(p)
    sv = ts.sliding(INPUTS.split(u), par["gamma"])
    s, x_a = sv["s"], ts.model_pose(sv["x_a"])
    tau_c = par["nominal_scale"] * ts.nominal_force(
        dyn, x_a, sv["xd_a"], sv["xr_dot"], sv["xr_ddot"]
    )
    tau_r = par["Kr"] * ts.sat(s / par["eps"])
    x = asmc.interleave(sv["e"], sv["e_dot"])
    du_hat, y, theta_next = estimator_step(
        cfg, inertia, x, st["y"], st["theta"], s, ca.DM(u_scale), par["dt"]
    )
    u0 = ts.start_force(dyn, x_a, par["tau_hold"]) - tau_c - tau_r - du_hat
    started = st["started"] > 0.5
    first = ca.if_else(par["bumpless"] > 0.5, (u0 - par["Kp"] * s) / par["Ki"], par["dt"] * s)
    integral = ca.if_else(started, st["integral"] + par["dt"] * s, first)
    force = tau_c + par["Kp"] * s + par["Ki"] * integral + tau_r + du_hat
    y_out = OUTPUTS.compose(
        tau=dyn.crank_torques(x_a, force), force=force, s=s, e=sv["e"], dU_hat=du_hat
    )
    xi_next = state.compose(started=1.0, integral=integral, y=y, theta=theta_next)
    name = f"task_{kind}_asmc"
    fun = ca.Function(name, [u, xi, p], [y_out, xi_next], ["u", "xi", "p"], ["y", "xi_next"])
    return StepFunction.from_layouts(
        name,
        DESCRIPTIONS[kind],
        fun,
        inputs=INPUTS,
        outputs=OUTPUTS,
        parameters=PARAMETERS,
        state=state,
        values=values,
        initial={"theta": cfg.theta0},
    )


def make_task_drnn_asmc(dyn=None, hold_pose=None, network=None, **overrides) -> StepFunction:
    """DRNN-ASMC in task space (three Gaussian layers, W_n feedback)."""
    return make_task_asmc("drnn", dyn, hold_pose, network, **overrides)


def make_task_rnn_asmc(dyn=None, hold_pose=None, network=None, **overrides) -> StepFunction:
    """RNN-ASMC in task space (one recurrent Gaussian layer)."""
    return make_task_asmc("rnn", dyn, hold_pose, network, **overrides)


def make_task_rbf_asmc(dyn=None, hold_pose=None, network=None, **overrides) -> StepFunction:
    """RBF-ASMC in task space (one Gaussian layer, no feedback)."""
    return make_task_asmc("rbf", dyn, hold_pose, network, **overrides)


@dataclass(frozen=True)
class TaskAsmcOptions(ts.HoldPose, asmc.NetworkOption):
    """hold_pose as the task SMC's, network as the joint-space ASMC's."""


BUILD_OPTIONS = build_options("task_asmc", PARAMETERS, TaskAsmcOptions)
