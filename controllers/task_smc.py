"""Task-space sliding mode control of the 6-RSS parallel robot (thesis 5.5.1, eqs. 5.4-5.10).

    e = X_d - X_a,  e_dot = X_d_dot - X_a_dot                                     (eq. 5.4)
    s = e_dot + gamma e                                                             (eq. 5.5)
    X_r_dot = s + X_a_dot,  X_r_ddot = X_d_ddot + gamma e_dot
    tau_c = M0(X_a) X_r_ddot + C0(X_a, X_a_dot) X_r_dot + G0(X_a) + tau_f0(X_a_dot)  (eq. 5.7)
    u = Kp s + Ki int(s) dt                                                         (eq. 5.8)
    tau_r = Kr sat(s / eps)                                                  (eqs. 5.9, 5.10)
    F = tau_c + u + tau_r (task-space generalized force, eq. 5.6)
    tau = J_inv(X_a)^-T F (crank torques, for the torque-to-position transformer)

X_a, X_a_dot are the AKF's filtered pose and rate. Euler convention: every pose here is
[x, y, z, alpha, beta, gamma] with R = Rz(alpha) Ry(beta) Rx(gamma) (eq. 3.3, the sensor's and
the plant's convention), and every rate is the time derivative of that vector. The nominal
model of controllers/parallel_dynamics.py is written in exactly these coordinates (its M, C, G
are those of the Euler-rate Lagrangian), so no angular-velocity map is needed: eq. 5.1's J_e
belongs to X-Y-Z angles and is not used. C0 is the Christoffel matrix of M0 (Property 2 holds),
built by AD from the mass matrix; `C0(X, X_dot) X_dot` equals the model's own C_Xd.

The stage angle is taken as phi = 0, phi_dot = 0 in M0 (the stage is servoed to 0 in the
chapter-5 cases). The nominal model is `nominal_scale` times the true one (thesis: 0.8); every
term is linear in that factor. The crank torques are mapped here, at the controller's sample,
so the transformer is purely joint space.

Discretisation at the sample period T = dt: I_k = I_(k-1) + T s_k, u_k = Kp s_k + Ki I_k (the
integral includes the current sample, so the incremental form of tuned_smc.py,
u_k = u_(k-1) + Kp (s_k - s_(k-1)) + Ki T s_k, gives the same u for constant gains).

Start (bumpless transfer). The robot rests on its built-in PID, which applies the holding
torques tau_hold when the law takes over. At the first sample the integral is set so that the
force equals J_inv^T tau_hold (u_0 = F_hold - tau_c - tau_r; parameter bumpless = 1). With
bumpless = 0 (the thesis' zero integral) the 0.2 G deficit of the nominal model is a 25 N
step on z that a loop limited by the 29 Hz sample and the AKF's lag (it underestimates fast
rates until Q adapts) cannot catch: the platform falls out of the crank range within 0.5 s
here. State xi = [flag, I (6)].

Default gains. The thesis' Kp0 = Ki0 = 100 I (section 5.6.1) were set for its model; here the
nominal inertia at home is ~8.8 kg (translation) and ~0.15 kg m^2 (rotation), and at the 29 Hz
sensor rate the discrete loop M s_dot = -Kp s needs Kp T / M < 2: 100 I would be unstable on
the rotations (Kp T / M ~ 23). Gains are therefore rates times the nominal inertia m_n (the
diagonal of M0 at home): Kp = lambda_p m, Ki = lambda_i m, Kr = lambda_r eps m, with
lambda_p = 6 1/s (lambda_p T = 0.21), lambda_i = lambda_p^2 / 4 (critically damped integral
loop), gamma = 3 1/s, and a boundary layer eps = 0.01 (m/s, rad/s) whose slope Kr / eps adds
lambda_r = 3 1/s inside the layer: the total linear gain stays well inside the discrete limit.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Annotated

import casadi as ca
import numpy as np

from afp_cell.mandrel import YMandrel
from afp_cell.rss_geometry import RSSGeometry
from afp_cell.rss_statics import static_crank_torques
from controllers.build_options import build_options
from controllers.layout import Field, Layout
from controllers.parallel_dynamics import ParallelDynamics
from controllers.spec import StepFunction
from cosim.kind import Length, option

DT = 0.034483  # s, the sensor (and controller) sample period, 29 Hz
LAMBDA_P = 6.0
LAMBDA_I = LAMBDA_P**2 / 4.0
LAMBDA_R = 3.0
GAMMA = 3.0
EPS = 0.01
HOME = (0.0, 0.0, 0.116, 0.0, 0.0, 0.0)
MODEL_RADIUS = (0.06, 0.06, 0.06, 0.2, 0.2, 0.2)  # m, rad: where the nominal model is used

# Pose inputs start at the home pose (where the nominal model is defined), rates at 0.
INPUTS = Layout(
    "task_smc input",
    (
        Field("pose_d", 6, "", "desired pose X_d [m, rad] (Z-Y-X, eq. 3.3)", HOME),
        Field("pose_d_dot", 6, "", "desired pose rate [m/s, rad/s]"),
        Field("pose_d_ddot", 6, "", "desired pose acceleration [m/s2, rad/s2]"),
        Field("pose", 6, "", "filtered pose X_a (AKF) [m, rad]", HOME),
        Field("rate", 6, "", "filtered pose rate X_a_dot (AKF) [m/s, rad/s]"),
    ),
)
OUTPUTS = Layout(
    "task_smc output",
    (
        Field("tau", 6, "N.m", "crank torques J_inv^-T F (to the transformer)"),
        Field("force", 6, "", "task-space generalized force F (eq. 5.6) [N, N m]"),
        Field("s", 6, "", "sliding variable (eq. 5.5) [m/s, rad/s]"),
        Field("e", 6, "", "pose error X_d - X_a (eq. 5.4) [m, rad]"),
    ),
)
# The parameters every task-space SMC shares; gains default from the nominal inertia
# (`base_defaults`), so they have no table default.
PARAMETERS = Layout(
    "task_smc parameter",
    (
        Field("dt", 1, "s", "sample period T", DT),
        Field("gamma", 6, "1/s", "sliding-surface slope (eq. 5.5)", None),
        Field("Kp", 6, "", "proportional gain on s (eq. 5.8)", None),
        Field("Ki", 6, "", "integral gain on s (eq. 5.8)", None),
        Field("Kr", 6, "", "switching gain (eq. 5.9)", None),
        Field("eps", 6, "", "boundary-layer width of sat(s / eps) (eq. 5.10)", None),
        Field("nominal_scale", 1, "", "nominal model = scale x true model (eq. 5.7)", 0.8),
        Field("tau_hold", 6, "N.m", "crank torques applied when the law takes over", 0.0),
        Field(
            "bumpless",
            1,
            "",
            "1 = first force J_inv^T tau_hold, 0 = integral from zero (thesis)",
            0.0,
        ),
    ),
)
STATE = Layout(
    "task_smc state",
    (
        Field("started", 1, "", "1 after the first sample"),
        Field("integral", 6, "", "integral I of s (eq. 5.8)"),
    ),
)


def nominal_inertia(dyn: ParallelDynamics, nominal_scale: float, pose=HOME) -> np.ndarray:
    """Diagonal of M0 at `pose`: the per-axis inertia the default gains are scaled by."""
    m = dyn.task_terms(np.asarray(pose, float), np.zeros(6), 0.0, 0.0)[0]
    return nominal_scale * np.diag(np.asarray(m, dtype=float))


def default_gains(dyn: ParallelDynamics, nominal_scale: float = 0.8) -> dict[str, np.ndarray]:
    """gamma, Kp, Ki, Kr, eps from the nominal inertia at home (module docstring)."""
    m = nominal_inertia(dyn, nominal_scale)
    return {
        "gamma": np.full(6, GAMMA),
        "Kp": LAMBDA_P * m,
        "Ki": LAMBDA_I * m,
        "Kr": LAMBDA_R * EPS * m,
        "eps": np.full(6, EPS),
    }


def christoffel_product(dyn: ParallelDynamics, x: ca.SX, x_dot: ca.SX, v: ca.SX) -> ca.SX:
    """C(X, X_dot) v with C_ij = sum_k (dM_ij/dX_k + dM_ik/dX_j - dM_jk/dX_i) X_dot_k / 2."""
    q = ca.SX.sym("q", 6)
    m = dyn.mass_matrix(ca.vertcat(q, 0.0))[:6, :6]
    qd, w = ca.SX.sym("qd", 6), ca.SX.sym("w", 6)
    cw = 0.5 * (
        ca.jacobian(ca.mtimes(m, w), q) @ qd
        + ca.jacobian(ca.mtimes(m, qd), q) @ w
        - ca.gradient(ca.dot(w, ca.mtimes(m, qd)), q)
    )
    f = ca.Function("christoffel", [q, qd, w], [cw])
    return f(x, x_dot, v)


def nominal_force(
    dyn: ParallelDynamics, x: ca.SX, x_dot: ca.SX, xr_dot: ca.SX, xr_ddot: ca.SX
) -> ca.SX:
    """tau_c of eq. 5.7 with the unit-scale model (multiply by nominal_scale)."""
    m, _, g, tau_f, _ = dyn.task_terms(x, x_dot, 0.0, 0.0)
    return m @ xr_ddot + christoffel_product(dyn, x, x_dot, xr_dot) + g + tau_f


def model_pose(x: ca.SX) -> ca.SX:
    """X_a pulled radially into the ellipsoid |(X - home) / MODEL_RADIUS| <= 1 around home.

    The nominal model (through the closed-form IK) is real only where every leg reaches;
    sampled densely, this ellipsoid lies inside both the IK's domain and the crank range, and
    it holds every pose the plant can reach in the chapter-5 cases (|dx| <= 0.03 m, angles <=
    0.06 rad), where the law is unchanged. Outside it (e.g. the zero pose an unstarted filter
    reports) the model is evaluated at the ellipsoid's surface, so the law stays finite."""
    d = x - ca.DM(HOME)
    r = ca.norm_2(d / ca.DM(MODEL_RADIUS))
    return ca.DM(HOME) + d / ca.fmax(r, 1.0)


def sat(z: ca.SX) -> ca.SX:
    """sat() of eq. 5.10 applied to z = s / eps."""
    return ca.fmin(ca.fmax(z, -1.0), 1.0)


def sliding(inp: dict[str, ca.SX], gamma: ca.SX) -> dict[str, ca.SX]:
    """Errors, sliding variable and reference motion of eqs. 5.4-5.5 from the named inputs."""
    x_a, xd_a = inp["pose"], inp["rate"]
    e = inp["pose_d"] - x_a
    e_dot = inp["pose_d_dot"] - xd_a
    s = e_dot + gamma * e
    return {
        "x_a": x_a,
        "xd_a": xd_a,
        "x_d": inp["pose_d"],
        "e": e,
        "e_dot": e_dot,
        "s": s,
        "xr_dot": s + xd_a,
        "xr_ddot": inp["pose_d_ddot"] + gamma * e_dot,
    }


def start_force(dyn: ParallelDynamics, x_a: ca.SX, tau_hold: ca.SX) -> ca.SX:
    """The task force J_inv^T tau_hold the robot feels when the law takes over (bumpless start).

    At the first sample the integral term is set so that F_0 equals it (u_0 = F_hold - tau_c -
    tau_r) when `bumpless` is 1; with 0 the integral starts from zero (the thesis)."""
    return dyn.task_force(x_a, tau_hold)


def base_defaults(
    dyn: ParallelDynamics, overrides: Mapping[str, object], hold_pose: Sequence[float] | None
) -> dict[str, object]:
    """Derived defaults of the shared parameters, with an overridden `nominal_scale` applied;
    `tau_hold` = the cell's static crank torques at `hold_pose` (what the built-in PID applies
    to a robot resting there)."""
    scale = float(np.asarray(overrides.get("nominal_scale", 0.8)))
    hold = (
        np.zeros(6)
        if hold_pose is None
        else static_crank_torques(RSSGeometry(), YMandrel(), np.asarray(hold_pose, float))
    )
    return {
        **default_gains(dyn, scale),
        "nominal_scale": scale,
        "tau_hold": hold,
        "bumpless": float(hold_pose is not None),
    }


def make_task_smc(
    dyn: ParallelDynamics | None = None,
    hold_pose: Sequence[float] | None = None,
    **overrides: object,
) -> StepFunction:
    """The SMC of eqs. 5.4-5.10 as a StepFunction; `overrides` replace parameter defaults.

    `hold_pose` sets the default `tau_hold` to the static crank torques at that pose (what the
    built-in PID applies to a robot resting there; see `start_force`)."""
    dyn = dyn or ParallelDynamics()
    values = PARAMETERS.resolve(overrides, base_defaults(dyn, overrides, hold_pose))
    u, xi, p = INPUTS.symbol("u"), STATE.symbol("xi"), PARAMETERS.symbol("p")
    st, par = STATE.split(xi), PARAMETERS.split(p)
    sv = sliding(INPUTS.split(u), par["gamma"])
    s, x_a = sv["s"], model_pose(sv["x_a"])
    tau_c = par["nominal_scale"] * nominal_force(dyn, x_a, sv["xd_a"], sv["xr_dot"], sv["xr_ddot"])
    tau_r = par["Kr"] * sat(s / par["eps"])
    u0 = start_force(dyn, x_a, par["tau_hold"]) - tau_c - tau_r
    started = st["started"] > 0.5
    first = ca.if_else(par["bumpless"] > 0.5, (u0 - par["Kp"] * s) / par["Ki"], par["dt"] * s)
    integral = ca.if_else(started, st["integral"] + par["dt"] * s, first)
    force = tau_c + par["Kp"] * s + par["Ki"] * integral + tau_r
    y = OUTPUTS.compose(tau=dyn.crank_torques(x_a, force), force=force, s=s, e=sv["e"])
    xi_next = STATE.compose(started=1.0, integral=integral)
    fun = ca.Function("task_smc", [u, xi, p], [y, xi_next], ["u", "xi", "p"], ["y", "xi_next"])
    return StepFunction.from_layouts(
        "task_smc",
        "task-space sliding mode control of the 6-RSS robot (eqs. 5.4-5.10)",
        fun,
        inputs=INPUTS,
        outputs=OUTPUTS,
        parameters=PARAMETERS,
        state=STATE,
        values=values,
    )


@dataclass(frozen=True)
class HoldPose:
    """The build option of the task-space controllers beside their parameter defaults."""

    hold_pose: Annotated[tuple[float, ...], Length(6)] = option(
        None, "pose [m, rad] whose static crank torques are the default tau_hold (bumpless start)"
    )


BUILD_OPTIONS = build_options("task_smc", PARAMETERS, HoldPose)
