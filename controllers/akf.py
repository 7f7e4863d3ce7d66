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
  angles are wrapped back into [-pi, pi) after every step (pose convention of poses.py).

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

import casadi as ca
import numpy as np

from controllers.spec import StepFunction, slices
from cosim.unit import Port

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


def state_layout(window: int) -> dict[str, slice]:
    """Where each part of the filter state lives in xi (P column-major, buffers oldest first)."""
    sizes = {"flag": 1, "psi": 12, "P": 144, "q": 12, "zbar": 12}
    return slices(sizes | {"zeta": 12 * window, "delta": 12 * window})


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
    lay = state_layout(n)
    nx = lay["delta"].stop
    u, xi = ca.SX.sym("u", 7), ca.SX.sym("xi", nx)
    p = ca.SX.sym("p", 1 + 6 + 12 + 12)
    z, valid = u[0:6], u[6]
    t, s, q0, p0 = p[0], p[1:7], p[7:19], p[19:31]

    flag = xi[lay["flag"]][0]
    psi = xi[lay["psi"]]
    pk = ca.reshape(xi[lay["P"]], 12, 12)
    q, zbar = xi[lay["q"]], xi[lay["zbar"]]
    q_used = q if rectify_state else ca.fabs(q)  # diagonal of the Q_{k-1} of eq. 3.7
    zeta_buf = ca.reshape(xi[lay["zeta"]], 12, n)
    delta_buf = ca.reshape(xi[lay["delta"]], 12, n)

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

    measured = ca.vertcat(1.0, _wrap_pose(psi_upd), ca.vec(p_upd), q_upd, zbar_upd)
    measured = ca.vertcat(measured, ca.vec(zeta_buf_upd), ca.vec(delta_buf_upd))
    predicted = ca.vertcat(1.0, _wrap_pose(psi_pred), ca.vec(p_pred), xi[lay["q"].start :])
    psi0 = _wrap_pose(ca.vertcat(z, ca.SX.zeros(6)))
    first = ca.vertcat(1.0, psi0, ca.vec(ca.diag(p0)), q0, ca.SX.zeros(12 + 12 * n))
    first = ca.vertcat(first, ca.repmat(-q0, n, 1))
    running = ca.if_else(valid > 0.5, measured, predicted)
    xi_next = ca.if_else(flag > 0.5, running, ca.if_else(valid > 0.5, first, xi))

    psi_next = xi_next[lay["psi"]]
    q_next = xi_next[lay["q"]] if rectify_state else ca.fabs(xi_next[lay["q"]])
    q_out = ca.if_else(xi_next[0] > 0.5, q_next, q0)
    y = ca.vertcat(psi_next, q_out)
    fun = ca.Function("akf", [u, xi, p], [y, xi_next], ["u", "xi", "p"], ["y", "xi_next"])

    def vec(values: Sequence[float], size: int, what: str) -> tuple[float, ...]:
        out = tuple(float(v) for v in values)
        if len(out) != size:
            raise ValueError(f"akf: {what} needs {size} values, got {len(out)}")
        return out

    inputs = (
        Port("z", 6, "", "measured pose [x, y, z, alpha, beta, gamma] (m, rad)"),
        Port("valid", 1, "", "1 = z is a new measurement, 0 = predict only", (1.0,)),
    )
    outputs = (
        Port("pose", 6, "", "filtered pose (m, rad)"),
        Port("rate", 6, "", "filtered rate (m/s, rad/s)"),
        Port("q_diag", 12, "", "diagonal of the process covariance Q the next step uses"),
    )
    parameters = (
        Port("dt", 1, "s", "sampling interval T of A (eq. 3.6)", (float(dt),)),
        Port("s_diag", 6, "", "measurement covariance S diagonal", vec(s_diag, 6, "s_diag")),
        Port("q0_diag", 12, "", "initial process covariance Q0 diagonal", vec(q0_diag, 12, "q0")),
        Port("p0_diag", 12, "", "initial error covariance P0 diagonal", vec(p0_diag, 12, "p0")),
    )
    initial = np.zeros(nx)
    initial[lay["q"]] = vec(q0_diag, 12, "q0_diag")
    return StepFunction(
        name="akf",
        description=(
            f"adaptive Kalman filter of a 6D pose, window N = {n}, |Q| rule {q_rule!r} "
            "(thesis eqs. 3.5-3.15)"
        ),
        function=fun,
        inputs=inputs,
        outputs=outputs,
        parameters=parameters,
        initial_state=tuple(float(v) for v in initial),
    )
