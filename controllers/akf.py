"""Adaptive Kalman filter of the measured pose (thesis section 3.5, eqs. 3.5-3.15).

State Psi = [pose (6), rate (6)] (eq. 3.5), constant-velocity model with the sampling interval
T = dt: A = [[I, T I], [0, I]] (eq. 3.6), H = [I 0] (eq. 3.8), fixed measurement covariance S
(eq. 3.9), process covariance Q adapted over a window of N samples (eqs. 3.12-3.15).

Choices the thesis leaves open, stated once:
- eq. 3.12 as printed (Psi_{j,j-1} - A Psi_{j-1,j-1}) is identically zero; the Myers-Tapley
  method it cites uses the filtered state, zeta_j = Psi_{j,j} - A Psi_{j-1,j-1} (= K_j times
  the innovation). That is what is used here.
- Q is kept diagonal: eq. 3.15 is applied to the diagonal (Delta_k and the outer products
  contribute their diagonals). A diagonal Q with non-negative entries is what the thesis' rule
  "set the diagonal elements to their absolute values" can guarantee to be positive
  (semi-)definite, and it keeps the window at 24 numbers per sample instead of 300.
- Where the absolute value acts (`q_rule`):
  'recursion' (default): on the result of each recursion step, and that rectified value is the
  Q_{k-1} of the next step: q_k = |q_{k-1} + increment_k|. Every rectification stays in the
  sum for good, so Q ratchets upwards after transients (start-up, a speed step) and forgets
  them only slowly.
  'estimate': eq. 3.15 runs on the unrectified estimate (then it is exactly the windowed
  Myers-Tapley estimate, the identity eq. 3.15 is derived from), and the filter uses its
  absolute values: Q = |q_k|. A transient leaves Q after N samples. Its sampling noise is
  ~sqrt(2/(N-1)) times the terms that cancel in it, so it needs a longer window (N ~ 80 at
  29 Hz; at N <= 40 the rectified noise can feed back into the gain and grow).
- Window start: the window buffer is filled with N virtual predict-only samples under Q0
  (zeta = 0, Delta = A P A^T - P_pred = -Q0). Their Myers-Tapley estimate is exactly Q0, so Q
  starts at Q0 and, once N real samples have passed, equals the windowed estimate of eq. 3.15.
- Initialisation from the first valid measurement: pose = z, rate = 0, P = diag(P0), Q = Q0
  (a flag in the state). Before it the filter outputs zeros (q_diag shows Q0).
- valid = 0: predict only (eqs. 3.6-3.7); Q and the window are left unchanged, since a sample
  without a measurement carries no information about the process noise.
- Euler angles: the innovation's angle components are wrapped to [-pi, pi) and the filtered
  angles are wrapped back into [-pi, pi) after every step (pose convention of afp_cell/poses.py).

Defaults: S and Q0 are the numbers of thesis section 5.6.3, S = 1e-4 diag(2, 2, 2.8, 2.5, 2.5,
3) and Q0 = 1e-5 diag(6, 6, 8, 10, 12, 15, 5, 5, 5, 8, 8, 8), read in mm^2 and deg^2 (and
(mm/s)^2, (deg/s)^2) and converted to the SI pose units used here (m, rad, m/s, rad/s). Read as
m^2, S would be a 14 mm standard deviation, far from a sub-millimetre sensor; read in mm^2 and
deg^2 it is 0.014 mm and 0.016 deg, the C-Track's magnitude. The thesis obtains S from the
residuals of static measurements [99]; do the same for a given sensor model (override s_diag).
P0 is an estimate: pose part = S, rate part = (1 mm/s)^2 and (1 deg/s)^2.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Annotated

import casadi as ca
import numpy as np

from controllers.build_options import build_options
from controllers.layout import Field, Layout, LayoutError
from controllers.spec import StepFunction
from cosim.kind import Bound, Length, OneOf, option

DT = 0.034483  # s, C-Track 780 sample period (29 Hz)
MM2, DEG2 = 1e-6, np.deg2rad(1.0) ** 2  # mm^2 -> m^2, deg^2 -> rad^2
_SI = np.array([MM2] * 3 + [DEG2] * 3)
S_DIAG = tuple((1e-4 * np.array([2, 2, 2.8, 2.5, 2.5, 3]) * _SI).tolist())
Q0_DIAG = tuple(
    (1e-5 * np.array([6, 6, 8, 10, 12, 15, 5, 5, 5, 8, 8, 8]) * np.tile(_SI, 2)).tolist()
)
P0_DIAG = S_DIAG + tuple(_SI.tolist())
WINDOW = 20
Q_RULES = ("recursion", "estimate")

INPUTS = Layout(
    "akf input",
    (
        Field("z", 6, "", "measured pose [x, y, z, alpha, beta, gamma] (m, rad)"),
        Field("valid", 1, "", "1 = z is a new measurement, 0 = predict only", 1.0),
    ),
)
OUTPUTS = Layout(
    "akf output",
    (
        Field("pose", 6, "", "filtered pose (m, rad)"),
        Field("rate", 6, "", "filtered rate (m/s, rad/s)"),
        Field("q_diag", 12, "", "diagonal of the process covariance Q the next step uses"),
    ),
)
PARAMETERS = Layout(
    "akf parameter",
    (
        Field("dt", 1, "s", "sampling interval T of A (eq. 3.6)", DT),
        Field("s_diag", 6, "", "measurement covariance S diagonal", S_DIAG),
        Field("q0_diag", 12, "", "initial process covariance Q0 diagonal", Q0_DIAG),
        Field("p0_diag", 12, "", "initial error covariance P0 diagonal", P0_DIAG),
    ),
)


def state_layout(window: int) -> Layout:
    """The filter state xi (P column-major, window buffers oldest first)."""
    return Layout(
        "akf state",
        (
            Field("flag", 1, "", "1 once initialised from the first valid measurement"),
            Field("psi", 12, "", "filtered state [pose, rate] (eq. 3.5)"),
            Field("P", 144, "", "error covariance, column-major"),
            Field("q", 12, "", "diagonal of Q (before |.| with q_rule 'estimate')"),
            Field("zbar", 12, "", "window mean of zeta (eq. 3.13)"),
            Field("zeta", 12 * window, "", "window of zeta_j (eq. 3.12, filtered form)"),
            Field("delta", 12 * window, "", "window of Delta_j (eq. 3.14)"),
        ),
    )


def _wrap(a: ca.SX) -> ca.SX:
    """Angles to [-pi, pi)."""
    return a - 2.0 * np.pi * ca.floor((a + np.pi) / (2.0 * np.pi))


def _wrap_pose(psi: ca.SX) -> ca.SX:
    return ca.vertcat(psi[0:3], _wrap(psi[3:6]), psi[6:12])


def make_akf(
    window: int = WINDOW,
    dt: float = DT,
    s_diag: Sequence[float] = S_DIAG,
    q0_diag: Sequence[float] = Q0_DIAG,
    p0_diag: Sequence[float] = P0_DIAG,
    q_rule: str = "recursion",
) -> StepFunction:
    """The AKF as a StepFunction; `window` (N >= 2) sizes the state and `q_rule` says where the
    absolute value of Q's diagonal acts (module docstring); the rest are parameter defaults."""
    n = int(window)
    if n < 2:
        raise ValueError(f"akf: window N must be >= 2 (eq. 3.15 divides by N - 1), got {window}")
    if q_rule not in Q_RULES:
        raise ValueError(f"akf: q_rule must be one of {Q_RULES}, got {q_rule!r}")
    rectify_state = q_rule == "recursion"
    state = state_layout(n)
    given: dict[str, object] = {"dt": dt, "s_diag": s_diag, "q0_diag": q0_diag, "p0_diag": p0_diag}
    for name in ("s_diag", "q0_diag", "p0_diag"):  # a covariance diagonal is given whole
        size = PARAMETERS.field(name).size
        got = np.asarray(given[name], dtype=float).size
        if got != size:
            raise LayoutError(f"akf: {name} needs {size} values, got {got}")
    values = PARAMETERS.resolve(given)
    u, xi, p = INPUTS.symbol("u"), state.symbol("xi"), PARAMETERS.symbol("p")
    inp, st, par = INPUTS.split(u), state.split(xi), PARAMETERS.split(p)
    z, valid = inp["z"], inp["valid"]
    t, s, q0, p0 = par["dt"], par["s_diag"], par["q0_diag"], par["p0_diag"]

    flag = st["flag"]
    psi = st["psi"]
    pk = ca.reshape(st["P"], 12, 12)
    q, zbar = st["q"], st["zbar"]
    q_used = q if rectify_state else ca.fabs(q)  # diagonal of the Q_{k-1} of eq. 3.7
    zeta_buf = ca.reshape(st["zeta"], 12, n)
    delta_buf = ca.reshape(st["delta"], 12, n)

    eye6 = ca.SX.eye(6)
    a = ca.blockcat([[eye6, t * eye6], [ca.SX.zeros(6, 6), eye6]])
    h = ca.horzcat(eye6, ca.SX.zeros(6, 6))

    # Prediction, eqs. 3.6-3.7.
    psi_pred = a @ psi
    apa = a @ pk @ a.T
    p_pred = apa + ca.diag(q_used)
    # Update, eqs. 3.9-3.11, with the angle part of the innovation wrapped.
    e = z - h @ psi_pred
    e = ca.vertcat(e[0:3], _wrap(e[3:6]))
    m = h @ p_pred @ h.T + ca.diag(s)
    gain = ca.solve(m.T, (p_pred @ h.T).T).T
    psi_upd = psi_pred + gain @ e
    p_upd = p_pred - gain @ h @ p_pred
    # Adaptation, eqs. 3.12 (filtered form), 3.13-3.15 on the diagonal.
    zeta = psi_upd - psi_pred
    delta = ca.diag(apa) - ca.diag(p_upd)
    zeta_old, delta_old = zeta_buf[:, 0], delta_buf[:, 0]
    zbar_upd = zbar + (zeta - zeta_old) / n
    incr = (
        (zeta - zbar_upd) ** 2
        - (zeta_old - zbar_upd) ** 2
        + (n - 1) / n * (delta_old - delta)
        + (zeta - zeta_old) ** 2 / n
    ) / (n - 1)
    q_upd = ca.fabs(q + incr) if rectify_state else q + incr
    zeta_buf_upd = ca.horzcat(zeta_buf[:, 1:], zeta)
    delta_buf_upd = ca.horzcat(delta_buf[:, 1:], delta)

    measured = state.compose(
        flag=1.0,
        psi=_wrap_pose(psi_upd),
        P=p_upd,
        q=q_upd,
        zbar=zbar_upd,
        zeta=zeta_buf_upd,
        delta=delta_buf_upd,
    )
    predicted = state.compose(
        flag=1.0,
        psi=_wrap_pose(psi_pred),
        P=p_pred,
        q=q,
        zbar=zbar,
        zeta=st["zeta"],
        delta=st["delta"],
    )
    first = state.compose(
        flag=1.0,
        psi=_wrap_pose(ca.vertcat(z, ca.SX.zeros(6))),
        P=ca.diag(p0),
        q=q0,
        zbar=ca.SX.zeros(12),
        zeta=ca.SX.zeros(12 * n),
        delta=ca.repmat(-q0, n, 1),
    )
    running = ca.if_else(valid > 0.5, measured, predicted)
    xi_next = ca.if_else(flag > 0.5, running, ca.if_else(valid > 0.5, first, xi))

    nxt = state.split(xi_next)
    q_next = nxt["q"] if rectify_state else ca.fabs(nxt["q"])
    q_out = ca.if_else(nxt["flag"] > 0.5, q_next, q0)
    y = OUTPUTS.compose(pose=nxt["psi"][0:6], rate=nxt["psi"][6:12], q_diag=q_out)
    fun = ca.Function("akf", [u, xi, p], [y, xi_next], ["u", "xi", "p"], ["y", "xi_next"])
    return StepFunction.from_layouts(
        "akf",
        f"adaptive Kalman filter of a 6D pose, window N = {n}, |Q| rule {q_rule!r} "
        "(thesis eqs. 3.5-3.15)",
        fun,
        inputs=INPUTS,
        outputs=OUTPUTS,
        parameters=PARAMETERS,
        state=state,
        values=values,
        initial={"q": values["q0_diag"]},
    )


@dataclass(frozen=True)
class AkfOptions:
    """The AKF's build options (it takes no other parameter overrides)."""

    window: Annotated[int, Bound(ge=2)] = option(
        None, f"window N of eq. 3.15 (sizes the state; default {WINDOW})"
    )
    dt: Annotated[float, Bound(gt=0.0)] = option(None, "sample period [s] (the unit's period)")
    s_diag: Annotated[tuple[float, ...], Length(PARAMETERS.field("s_diag").size)] = option(
        None, "diagonal of the measurement noise covariance S (default S_DIAG)"
    )
    q0_diag: Annotated[tuple[float, ...], Length(PARAMETERS.field("q0_diag").size)] = option(
        None, "initial process noise diagonal Q0"
    )
    p0_diag: Annotated[tuple[float, ...], Length(PARAMETERS.field("p0_diag").size)] = option(
        None, "initial state covariance diagonal P0"
    )
    q_rule: Annotated[str, OneOf(Q_RULES)] = option(
        None, "where |.| acts on Q's diagonal (default recursion)"
    )


BUILD_OPTIONS = build_options("akf", None, AkfOptions)
