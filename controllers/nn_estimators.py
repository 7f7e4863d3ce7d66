"""The uncertainty estimators of chapter 6: DRNN (eqs. 6.11-6.18), shallow RNN and RBF networks.

All three map the error vector X = [e_1, e_dot_1, ..., e_6, e_dot_6] (eq. 6.11's input) and the
previous output Y_(k-1) to the estimate of the lumped uncertainty:

    X_1 = X + W_n Y_(k-1)                                   (eq. 6.12; RNN and DRNN only)
    G_l,i = exp(-||G_(l-1) - c_l,i||^2 / (2 b_l,i^2)),  G_0 = X_1    (eqs. 6.13-6.15)
    Y = W^T G_L                                             (eqs. 6.16-6.17)
    dU_hat = D Y,  D = diag(u_scale)                        (eq. 6.18, output scaled per axis)

DRNN: three Gaussian layers (L = 3) with the output -> input feedback; RNN: one recurrent
Gaussian layer (L = 1, with W_n); RBF: one Gaussian layer without feedback (section 6.6.2).
The width form is exp(-r^2 / (2 b^2)) throughout (DESIGN.md section 13).

Parameters theta, stored in this order (thesis k1..k8): W (n_L x 6, column-major), b_1..b_L,
c_1..c_L (c_l is n_l x n_(l-1), node i's centre in row i, column-major), W_n (12 x 6).

Adaptation (eq. 6.30 applied to the ESTIMATES). Eq. 6.30 is written for the errors
theta~ = theta* - theta_hat; with theta*'s constant, d theta_hat/dt = -d theta~/dt, so

    dW_hat/dt = k_1 G_3 s^T,   d b_l/dt = k (s^T W^T dG/db_l)^T,  ...,  dW_n/dt = k_8 (...)

which is one rule for every group g: d theta_g/dt = k_g grad_theta_g (s^T dU_hat(theta)), s
held. It cancels the theta~ terms of dV/dt (eq. 6.28 -> 6.31), so V of eq. 6.22 decreases. The
gradient comes from CasADi's AD of the network itself (the dG_b, dG_c, dG_Wn of eq. 6.23);
Y_(k-1) is an input of that gradient, not differentiated through time (the delayed feedback is
a measured signal of the current sample). Discretisation at the controller period T by
forward Euler, then projection onto a box (the parameters stay bounded on any run):

    theta_(k+1) = clip(theta_k + T Gamma grad_theta (s_k^T dU_hat(X_k, Y_(k-1); theta_k)), lo, hi)

Clipping is the Euclidean projection onto the box; if theta* lies in the box the projected
step does not increase ||theta~|| (the property the Lyapunov argument needs).

Rates. Gamma = diag(k_g) is set per group from a rate lambda_g (1/s^2) and re-normalised at
every sample from the current Jacobian J_g = dY/dtheta_g (`group_gains`): adapting group g
moves dU_hat by T D J_g Gamma_g J_g^T D s, an integral action on s, and k_g = lambda_g / a_g
keeps it at lambda_g m_j (the SMC's integral gain has the same form, Ki = lambda_i m_j). With
constant k_g that action changes with the parameters themselves: the inner groups' gradients
scale with W, which grows by orders of magnitude while learning, and with k_b = k_c = 1e-2 k_W
(constant) the Gaussians of the serial DRNN were driven to where they vanish within a second
(the estimate died). The normalised form is eq. 6.30 with time-varying k_g (it adds
-(1/2) sum_g d(1/k_g)/dt ||theta~_g||^2 to dV/dt; tests/test_asmc.py checks V numerically).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import casadi as ca
import numpy as np

from cosim.errors import CosimError

N_IN = 12
N_OUT = 6
GROUPS = ("W", "b", "c", "Wn")
KINDS = {"drnn": (3, True), "rnn": (1, True), "rbf": (1, False)}  # layers, recurrent


class NetworkConfigError(CosimError, ValueError):
    """A bad network setting; `key` is its path under the controller's `build:` mapping."""

    def __init__(self, key: str, message: str):
        self.key = key
        super().__init__(f"{key}: {message}")


@dataclass(frozen=True)
class Network:
    """Layer sizes of one estimator; `nodes` per hidden layer (thesis: 6 each)."""

    kind: str
    nodes: tuple[int, ...]

    @property
    def recurrent(self) -> bool:
        return KINDS[self.kind][1]

    def sizes(self) -> dict[str, int]:
        """Parameter groups (name -> size) in storage order."""
        out = {"W": self.nodes[-1] * N_OUT}
        prev = [N_IN, *self.nodes[:-1]]
        out |= {f"b{i + 1}": n for i, n in enumerate(self.nodes)}
        out |= {f"c{i + 1}": n * m for i, (n, m) in enumerate(zip(self.nodes, prev, strict=True))}
        if self.recurrent:
            out["Wn"] = N_IN * N_OUT
        return out

    @property
    def n_theta(self) -> int:
        return sum(self.sizes().values())

    def split(self, theta):
        """Named parts of theta (works for CasADi and numpy vectors)."""
        out, k = {}, 0
        for name, n in self.sizes().items():
            out[name] = theta[k : k + n]
            k += n
        return out

    def features(self, x, y_prev, theta):
        """G_L, the last hidden layer's output (eqs. 6.12-6.15)."""
        par = self.split(theta)
        g = x + ca.reshape(par["Wn"], N_IN, N_OUT) @ y_prev if self.recurrent else x
        prev = N_IN
        for i, n in enumerate(self.nodes):
            c = ca.reshape(par[f"c{i + 1}"], n, prev)
            b = par[f"b{i + 1}"]
            r2 = ca.vertcat(*[ca.sumsqr(g - c[j, :].T) for j in range(n)])
            g = ca.exp(-r2 / (2.0 * b**2))
            prev = n
        return g

    def output(self, x, y_prev, theta):
        """Y = W^T G_L (eqs. 6.16-6.17), before the output scale."""
        w = ca.reshape(self.split(theta)["W"], self.nodes[-1], N_OUT)
        return w.T @ self.features(x, y_prev, theta)


@dataclass(frozen=True)
class NetworkConfig:
    """Network, initial values, projection box and learning rates (all checked)."""

    network: Network
    theta0: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    rates: dict[str, float]


def _number(value: object, key: str) -> float:
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise NetworkConfigError(key, f"expected a number, got {value!r}") from None
    if not np.isfinite(v):
        raise NetworkConfigError(key, f"expected a finite number, got {value!r}")
    return v


def _vector(value: object, size: int, key: str) -> np.ndarray:
    arr = np.atleast_1d(np.asarray(value, dtype=object)).ravel()
    if arr.size not in (1, size):
        raise NetworkConfigError(key, f"expected 1 or {size} values, got {arr.size}")
    vals = np.array([_number(v, key) for v in arr])
    return np.broadcast_to(vals, (size,)).copy()


def _nodes(kind: str, given: object) -> tuple[int, ...]:
    layers = KINDS[kind][0]
    if isinstance(given, (list, tuple)):
        items = list(given)
    else:
        items = [given] * layers
    if len(items) != layers:
        raise NetworkConfigError(
            "network.nodes", f"a {kind} network has {layers} hidden layer(s), got {len(items)}"
        )
    out = []
    for i, n in enumerate(items):
        if not isinstance(n, int) or isinstance(n, bool) or n < 1:
            raise NetworkConfigError(f"network.nodes[{i}]", f"expected an integer >= 1, got {n!r}")
        out.append(n)
    return tuple(out)


def default_centres(net: Network, centre: float, spread: float) -> dict[str, np.ndarray]:
    """Node i of every layer centred at centre + spread (i / (n - 1) - 1/2) in every coordinate.

    The thesis sets every centre to one value (1.5); identical nodes see identical gradients and
    stay identical forever, so the centres are spread by `spread` around it."""
    out = {}
    prev = N_IN
    for i, n in enumerate(net.nodes):
        offs = np.linspace(-0.5, 0.5, n) * spread if n > 1 else np.zeros(1)
        out[f"c{i + 1}"] = np.repeat(centre + offs[:, None], prev, axis=1).ravel(order="F")
        prev = n
    return out


DEFAULT_INIT = {"W": 1.0, "b": 1.2, "c": 1.5, "Wn": 0.0, "c_spread": 0.5}
DEFAULT_BOX = {"W": (-1e6, 1e6), "b": (0.2, 20.0), "c": (-20.0, 20.0), "Wn": (-1e-3, 1e-3)}


def network_config(
    kind: str, settings: Mapping[str, object] | None, default_rates: Mapping[str, float]
) -> NetworkConfig:
    """Check and expand a controller's `network:` build option.

    settings = {nodes: 6 | [n1, n2, n3], init: {W, b, c, Wn, c_spread}, box: {W: [lo, hi], ...},
    rates: {W, b, c, Wn}}; values of init/box groups may be one number or one per parameter.
    Errors name the key (NetworkConfigError.key), e.g. network.box.b."""
    given = dict(settings or {})
    unknown = set(given) - {"nodes", "init", "box", "rates"}
    if unknown:
        raise NetworkConfigError(f"network.{sorted(unknown)[0]}", "unknown network setting")
    net = Network(kind, _nodes(kind, given.get("nodes", 6)))
    init = _section(given, "init", DEFAULT_INIT)
    box = _section(given, "box", DEFAULT_BOX)
    rates = {g: _number(v, f"network.rates.{g}") for g, v in
             _section(given, "rates", dict(default_rates)).items()}  # fmt: skip
    for g, v in rates.items():
        if v < 0.0:
            raise NetworkConfigError(f"network.rates.{g}", f"learning rates are >= 0, got {v}")
    spread = _number(init["c_spread"], "network.init.c_spread")
    centres = default_centres(net, _number(init["c"], "network.init.c"), spread) if np.isscalar(
        init["c"]) else None  # fmt: skip
    theta0, lo, hi = [], [], []
    for name, n in net.sizes().items():
        group = name[0] if name[0] in "bc" else name
        if group == "c" and centres is not None:
            theta0.append(centres[name])
        else:
            theta0.append(_part(init[group], net, name, n, f"network.init.{group}"))
        bounds = box[group]
        if not isinstance(bounds, (list, tuple)) or len(bounds) != 2:
            raise NetworkConfigError(
                f"network.box.{group}", f"expected [lower, upper], got {bounds!r}"
            )
        lo.append(_vector(bounds[0], n, f"network.box.{group}"))
        hi.append(_vector(bounds[1], n, f"network.box.{group}"))
        if group == "b" and np.any(lo[-1] <= 0.0):
            raise NetworkConfigError("network.box.b", "widths must stay > 0: lower bound <= 0")
        if np.any(lo[-1] > hi[-1]):
            raise NetworkConfigError(f"network.box.{group}", "lower bound above upper bound")
        if np.any(theta0[-1] < lo[-1]) or np.any(theta0[-1] > hi[-1]):
            raise NetworkConfigError(
                f"network.box.{group}", f"the box excludes the initial values of {name}"
            )
    return NetworkConfig(net, np.concatenate(theta0), np.concatenate(lo), np.concatenate(hi), rates)


def _section(given: dict, key: str, defaults: Mapping[str, object]) -> dict[str, object]:
    value = given.get(key) or {}
    if not isinstance(value, Mapping):
        raise NetworkConfigError(f"network.{key}", f"expected a mapping, got {value!r}")
    unknown = set(value) - set(defaults)
    if unknown:
        bad = sorted(unknown)[0]
        raise NetworkConfigError(f"network.{key}.{bad}", f"unknown; known: {sorted(defaults)}")
    return {**defaults, **value}


def _part(value: object, net: Network, name: str, n: int, key: str) -> np.ndarray:
    """One group's initial values: one number, or the values of all layers of the group."""
    if np.isscalar(value):
        return np.full(n, _number(value, key))
    layers = [m for m in net.sizes() if m[0] == name[0]] if name[0] in "bc" else [name]
    total = sum(net.sizes()[m] for m in layers)
    allv = _vector(value, total, key)
    start = sum(net.sizes()[m] for m in layers[: layers.index(name)])
    return allv[start : start + n]


def estimator_function(cfg: NetworkConfig) -> ca.Function:
    """(X, Y_prev, theta, s, u_scale) -> (Y, grad_theta (s^T diag(u_scale) Y), J = dY/dtheta),
    the derivatives by AD."""
    xs, ys = ca.SX.sym("x", N_IN), ca.SX.sym("y", N_OUT)
    ts = ca.SX.sym("theta", cfg.network.n_theta)
    ss, us = ca.SX.sym("s", N_OUT), ca.SX.sym("u", N_OUT)
    y = cfg.network.output(xs, ys, ts)
    grad = ca.gradient(ca.dot(ss, us * y), ts)
    jac = ca.jacobian(y, ts)
    return ca.Function(f"{cfg.network.kind}_estimator", [xs, ys, ts, ss, us], [y, grad, jac])


def group_gains(cfg: NetworkConfig, jac, u_scale, inertia, floor=None):
    """Gamma's diagonal for the Jacobian `jac` = dY/dtheta (6 x n_theta), symbolic or numeric.

    Adapting group g alone moves dU_hat by T D J_g Gamma_g J_g^T D s per sample
    (D = diag(u_scale)): an integral action on s. Gamma_g = lambda_g / a_g makes it
    lambda_g m_j on the axis it acts on most, a_g = max_j (D J_g J_g^T D)_jj / m_j, the same
    form as the SMC's integral gain Ki = lambda_i m_j; W's column j drives output j only and
    gets lambda_W m_j exactly. `floor` (per group, or None) bounds a_g from below."""
    net, m = cfg.network, ca.DM(np.asarray(inertia, float))
    d = ca.DM(np.asarray(u_scale, float))
    parts, k, g = [], 0, 0
    for name, n in net.sizes().items():
        jg = ca.diag(d) @ jac[:, k : k + n]
        lam = cfg.rates[name[0] if name[0] in "bc" else name]
        if name == "W":
            nl = net.nodes[-1]
            for col in range(N_OUT):
                a = ca.sumsqr(jg[col, col * nl : (col + 1) * nl]) / m[col]
                a = a if floor is None else ca.fmax(a, floor[g])
                parts.append(ca.repmat(lam / a, nl, 1))
                g += 1
        else:
            a = ca.mmax(ca.sum2(jg**2) / m)
            a = a if floor is None else ca.fmax(a, floor[g])
            parts.append(ca.repmat(lam / a, n, 1))
            g += 1
        k += n
    return ca.vertcat(*parts)


def initial_actions(cfg: NetworkConfig, u_scale, inertia) -> np.ndarray:
    """a_g of `group_gains` at the initial parameters, X = 0 and a unit feedback Y = 1 (at Y = 0
    the W_n part would vanish): one per W column, then one per inner group."""
    f = estimator_function(cfg)
    jac = np.asarray(f(np.zeros(N_IN), np.ones(N_OUT), cfg.theta0, np.zeros(N_OUT), u_scale)[2])
    lam1 = NetworkConfig(
        cfg.network, cfg.theta0, cfg.lower, cfg.upper, dict.fromkeys(cfg.rates, 1.0)
    )
    gains = np.asarray(group_gains(lam1, ca.DM(jac), u_scale, inertia), float).ravel()
    out, k = [], 0
    for name, n in cfg.network.sizes().items():
        step = cfg.network.nodes[-1] if name == "W" else n
        out += [1.0 / gains[i] for i in range(k, k + n, step)]
        k += n
    return np.array(out)


def estimator_step(cfg: NetworkConfig, inertia, x, y_prev, theta, s, u_scale, dt):
    """(dU_hat, Y, theta_next) of one sample (module docstring); CasADi expressions. Gamma is
    re-normalised at every sample from the current Jacobian (`group_gains`), each a_g floored
    at 1e-6 of its initial value."""
    y_k, g_k, j_k = estimator_function(cfg)(x, y_prev, theta, s, u_scale)
    floor = 1e-6 * initial_actions(cfg, u_scale, inertia)
    gains = group_gains(cfg, j_k, u_scale, inertia, floor)
    step = theta + dt * gains * g_k
    return u_scale * y_k, y_k, ca.fmin(ca.fmax(step, ca.DM(cfg.lower)), ca.DM(cfg.upper))


def initial_features(cfg: NetworkConfig) -> np.ndarray:
    """G_L at X = 0, Y = 0 with the initial parameters."""
    g = cfg.network.features(ca.DM.zeros(N_IN), ca.DM.zeros(N_OUT), ca.DM(cfg.theta0))
    return np.asarray(g, float).ravel()


def output_scale(cfg: NetworkConfig, inertia: np.ndarray, accel: float) -> np.ndarray:
    """u_scale_j = accel m_j / sum_i G_L,i(0): the initial weights (W = 1) estimate an
    uncertainty of `accel` (rad/s^2 or m/s^2) times axis j's inertia m_j."""
    return accel * np.asarray(inertia, float) / float(np.sum(initial_features(cfg)))


def adaptation_gains(cfg: NetworkConfig, u_scale: np.ndarray, inertia: np.ndarray) -> np.ndarray:
    """Gamma's diagonal at the initial parameters (X = 0, Y = 1): `group_gains` there."""
    f = estimator_function(cfg)
    jac = np.asarray(f(np.zeros(N_IN), np.ones(N_OUT), cfg.theta0, np.zeros(N_OUT), u_scale)[2])
    return np.asarray(group_gains(cfg, ca.DM(jac), u_scale, inertia), float).ravel()
