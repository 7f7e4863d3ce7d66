"""Model-based sliding mode control of the serial robot (thesis 6.5.1, eqs. 6.4-6.10).

    e = q_d - q,  s = e_dot + zeta e                                  (eqs. 6.4, 6.5)
    qd_r = qd_d + zeta e,  qdd_r = qdd_d + zeta e_dot                  (eq. 6.6)
    tau_n = M0(q) qdd_r + C0(q, qd) qd_r + G0(q) + tau_f0(qd)          (eq. 6.8)
    tau = tau_n + Ks s + Ki int(s) dt + Kr sw(s),  clipped to +-tau_max (eq. 6.7 without dU)

sw(s) = sgn(s) (eq. 6.10, `switching` = 0) or sat(s / phi) (boundary layer, `switching` = 1).
The nominal model is `nominal_scale` times the plant model (thesis 6.6.1: 0.8): M, C, G and
tau_f are linear in masses, inertias and friction, so this is SerialDynamics(params.scaled(k)).

Discretisation at dt: the state xi is the integral of s by forward Euler,
xi_{k+1} = xi_k + dt s_k, and tau_k uses xi_k (the integral up to t_k).

Default gains. The thesis' Ks = 180, Ki = 120, Kr = 50 (all joints) were set for its model;
here the joint inertias span 4 decades (M_jj(0) ~ 30, 108, 23, 0.12, 0.46, 0.03 kg m^2), so
one gain cannot suit all joints: on J6, Ks dt / M = 6 at dt = 1 ms is an unstable discrete
loop. Gains are therefore rates times the nominal inertia m_j = M0_jj(q = 0):
Ks = lambda_s m_j, Ki = lambda_i m_j, Kr = lambda_r m_j, with lambda_s = 100 1/s (lambda_s dt
= 0.1, far inside the discrete limit of 2 even where M_jj(q) is a few times smaller),
lambda_i = lambda_s^2 / 4 (the loop M s_dot + Ks s + Ki int s = dU is critically damped, double
pole at -lambda_s / 2), lambda_r = 25 1/s (Kr / Ks = 0.25, close to the thesis' 50/180; chatter
in s per sample ~ lambda_r dt = 0.025 rad/s), zeta = 20 1/s, phi = 0.5 rad/s.

Boundary layer (why phi = 0.5 rad/s). Inside the layer sat(s / phi) is a proportional gain
Kr / phi on s, so the discrete loop s_{k+1} = (I - dt M^-1 K) s_k has K = Ks + Kr / phi. The
gains are scaled by the diagonal of M, but the joints are coupled: (M^-1)_jj M_jj reaches 3.4
on J3 along the 0.5 rad/s reference, and dt * max eig(M^-1 K) is then 2.75 for phi = 0.05
(Kr / phi = 5 Ks): above the discrete limit 2, the torque alternates every sample with the
sat() clipping it (J2 at t = 5 s: -1699, +934, -1699 N m). With phi = 0.5 (Kr / phi = Ks / 2)
the maximum is 0.69 < 1: the loop inside the layer is monotone and the torque's sample-to-
sample change equals that of the inverse dynamics along the reference
(tests/test_serial_smc.py). The sgn option (switching = 0, eq. 6.10 as printed) switches by
2 Kr between samples whenever s changes sign: at 1 ms it chatters by design.

Error bound after the transient (linear part, decoupled joints, switching term dissipative):
the impulse response of s / dU = p / (m p^2 + Ks p + Ki) at critical damping has L1 norm
4 / (e Ks), and e / s = 1 / (p + zeta) has 1 / zeta, so
    |e_j| <= 4 D_j / (e zeta_j Ks_j),  D_j = sup |dU_j| (eq. 6.9),
with dU = (1 - nominal_scale) (M qdd_r + C qd_r + G + tau_f) + tau_d. `error_bound` computes it.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from afp_cell.m20ia import M20iAParameters
from controllers.build_options import build_options
from controllers.layout import Field, Layout
from controllers.serial_dynamics import SerialDynamics
from controllers.spec import StepFunction

LAMBDA_S = 100.0
LAMBDA_I = LAMBDA_S**2 / 4.0
LAMBDA_R = 25.0
ZETA = 20.0
PHI = 0.5


def default_gains(params: M20iAParameters, nominal_scale: float = 0.8) -> dict[str, np.ndarray]:
    """Per-joint Ks, Ki, Kr from the nominal inertia at q = 0 (see module docstring)."""
    m = nominal_scale * np.diag(np.array(SerialDynamics(params).M(np.zeros(6))))
    return {"Ks": LAMBDA_S * m, "Ki": LAMBDA_I * m, "Kr": LAMBDA_R * m}


def error_bound(ks: np.ndarray, zeta: np.ndarray, d_max: np.ndarray) -> np.ndarray:
    """|e_j| <= 4 D_j / (e zeta_j Ks_j) after the transient (module docstring)."""
    return 4.0 * np.asarray(d_max) / (np.e * np.asarray(zeta) * np.asarray(ks))


INPUTS = Layout(
    "smc input",
    (
        Field("q_d", 6, "rad", "desired joint angles"),
        Field("qd_d", 6, "rad/s", "desired joint speeds"),
        Field("qdd_d", 6, "rad/s2", "desired joint accelerations"),
        Field("q", 6, "rad", "measured joint angles"),
        Field("qd", 6, "rad/s", "measured joint speeds"),
    ),
)
OUTPUTS = Layout(
    "smc output",
    (
        Field("tau", 6, "N.m", "control torque"),
        Field("s", 6, "rad/s", "sliding variable (eq. 6.5)"),
        Field("e", 6, "rad", "position error q_d - q (eq. 6.4)"),
    ),
)
PARAMETERS = Layout(
    "smc parameter",
    (
        Field("dt", 1, "s", "sample period", 0.001),
        Field("zeta", 6, "1/s", "sliding-surface slope (eq. 6.5)", ZETA),
        Field("Ks", 6, "N.m.s/rad", "proportional gain on s", None),  # default_gains
        Field("Ki", 6, "N.m/rad", "integral gain on s", None),
        Field("Kr", 6, "N.m", "switching gain", None),
        Field("phi", 6, "rad/s", "boundary-layer width of sat(s/phi)", PHI),
        Field("switching", 1, "", "0 = sgn (eq. 6.10), 1 = sat(s/phi)", 0.0),
        Field("nominal_scale", 1, "", "nominal model = scale x plant model (eq. 6.8)", 0.8),
        Field("tau_max", 6, "N.m", "torque saturation", 1e6),
    ),
)
STATE = Layout("smc state", (Field("integral", 6, "rad", "integral of s up to t_k"),))


def make_serial_smc(params: M20iAParameters | None = None, **overrides: object) -> StepFunction:
    """The SMC step function; `overrides` replace parameter defaults (e.g. Ks=[...], dt=0.002).
    The default gains follow the overridden `nominal_scale` (module docstring)."""
    params = params or M20iAParameters()
    nominal_scale = float(np.asarray(overrides.get("nominal_scale", 0.8)))
    values = PARAMETERS.resolve(overrides, default_gains(params, nominal_scale))
    return StepFunction.from_layouts(
        "smc",
        "model-based sliding mode control of the serial robot (eqs. 6.4-6.10)",
        _build(SerialDynamics(params)),
        inputs=INPUTS,
        outputs=OUTPUTS,
        parameters=PARAMETERS,
        state=STATE,
        values=values,
    )


def _build(model: SerialDynamics) -> ca.Function:
    u, xi, p = INPUTS.symbol("u"), STATE.symbol("xi"), PARAMETERS.symbol("p")
    inp, par = INPUTS.split(u), PARAMETERS.split(p)
    q, qd = inp["q"], inp["qd"]
    e = inp["q_d"] - q
    e_dot = inp["qd_d"] - qd
    s = e_dot + par["zeta"] * e
    qd_r = inp["qd_d"] + par["zeta"] * e
    qdd_r = inp["qdd_d"] + par["zeta"] * e_dot
    m = model.mass_matrix(q)
    c = model.coriolis_matrix(q, qd)
    tau_n = par["nominal_scale"] * (
        m @ qdd_r + c @ qd_r + model.gravity(q) + model.friction_torque(qd)
    )
    sat = ca.fmin(ca.fmax(s / par["phi"], -1.0), 1.0)
    sw = ca.if_else(par["switching"] > 0.5, sat, ca.sign(s))
    tau = tau_n + par["Ks"] * s + par["Ki"] * xi + par["Kr"] * sw
    tau = ca.fmin(ca.fmax(tau, -par["tau_max"]), par["tau_max"])
    y = OUTPUTS.compose(tau=tau, s=s, e=e)
    xi_next = STATE.compose(integral=xi + par["dt"] * s)
    return ca.Function("smc_step", [u, xi, p], [y, xi_next], ["u", "xi", "p"], ["y", "xi_next"])


BUILD_OPTIONS = build_options("smc", PARAMETERS)  # units.<name>.build of this controller
