"""Chebyshev-Lobatto pseudospectral tools: knots, barycentric weights, differentiation,
quadrature and interpolation (thesis eqs. 4.7-4.20).

Ordering: the thesis numbers the points xi_i = cos(pi i / N) (eq. 4.8), which runs BACKWARDS in
time (i = 0 is t = t_f). Every function here returns and expects the points in ascending time,
x_i = -cos(pi i / N) = xi_{N-i}, so index 0 is t = 0 and index N is t = t_f. The barycentric
weights, the differentiation matrix and the quadrature weights are those of eqs. 4.12, 4.16 and
4.18 for the reordered points (the formulas do not depend on the order).

Quadrature: the Clenshaw-Curtis weights (eqs. 4.17-4.20) integrate polynomials of degree <= N
exactly, but the squared jerk of a degree-N trajectory has degree 2N - 6, so eq. 4.17 is not
exact for the cost of eq. 4.2 (an optimizer can exploit the error). `mass_matrix` gives the
exact integral of a product of two interpolants, W_ij = int L_i L_j dxi, and the planner uses it
for the jerk term; `clenshaw_curtis_weights` is kept for eq. 4.17 and checked by the tests.
"""

from __future__ import annotations

import numpy as np


def lobatto_points(n: int) -> np.ndarray:
    """The N + 1 Chebyshev-Lobatto points of eq. 4.8 on [-1, 1], ascending (see module doc)."""
    if n < 1:
        raise ValueError(f"need N >= 1 (N + 1 knots), got {n}")
    return -np.cos(np.pi * np.arange(n + 1) / n)


def knot_times(n: int, t_f: float) -> np.ndarray:
    """Knots K_i = t_f / 2 (xi_i + 1) of eq. 4.9, ascending in time."""
    return 0.5 * t_f * (lobatto_points(n) + 1.0)


def barycentric_weights(x: np.ndarray) -> np.ndarray:
    """mu_i = 1 / prod_{n != i} (x_i - x_n) (eq. 4.12), scaled to max |mu| = 1 (eqs. 4.13 and
    4.16 use only ratios, and the scaling keeps large N away from under/overflow)."""
    diff = x[:, None] - x[None, :]
    np.fill_diagonal(diff, 1.0)
    # product in log form: the raw products reach 2^-N
    log_mag = -np.sum(np.log(np.abs(diff)), axis=1)
    sign = np.prod(np.sign(diff), axis=1)
    return sign * np.exp(log_mag - log_mag.max())


def differentiation_matrix(x: np.ndarray) -> np.ndarray:
    """D with (D f)_k = p'(x_k) for the interpolant p of the values f (eq. 4.16).

    Off-diagonal (mu_m / mu_k) / (x_k - x_m); the diagonal is minus the row sum, so D maps
    constants to zero exactly (the 'negative sum trick', better conditioned than the formula).
    """
    mu = barycentric_weights(x)
    diff = x[:, None] - x[None, :]
    np.fill_diagonal(diff, 1.0)
    d = (mu[None, :] / mu[:, None]) / diff
    np.fill_diagonal(d, 0.0)
    np.fill_diagonal(d, -d.sum(axis=1))
    return d


def interpolation_matrix(x: np.ndarray, points: np.ndarray) -> np.ndarray:
    """E with (E f)_j = p(points_j): barycentric interpolation (eqs. 4.10-4.13, second form).

    A point equal to a knot takes that knot's value exactly (L_i(K_i) = 1, eq. 4.11).
    """
    mu = barycentric_weights(x)
    pts = np.asarray(points, dtype=float)
    diff = pts[:, None] - x[None, :]
    exact = diff == 0.0
    diff[exact] = 1.0
    terms = mu[None, :] / diff
    e = terms / terms.sum(axis=1, keepdims=True)
    rows = exact.any(axis=1)
    e[rows] = exact[rows].astype(float)
    return e


def _gauss_legendre_basis(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lagrange basis of the knots at N + 1 Gauss-Legendre nodes (exact to degree 2N + 1)."""
    g, wg = np.polynomial.legendre.leggauss(len(x))
    return interpolation_matrix(x, g), wg


def quadrature_weights(x: np.ndarray) -> np.ndarray:
    """w_i = int_{-1}^{1} L_i(xi) dxi (eqs. 4.18-4.19), integrated exactly (the basis has degree
    N). On Chebyshev-Lobatto points these are the Clenshaw-Curtis weights."""
    basis, wg = _gauss_legendre_basis(x)
    return wg @ basis


def mass_matrix(x: np.ndarray) -> np.ndarray:
    """W_ij = int_{-1}^{1} L_i L_j dxi: f^T W f is the exact integral of the interpolant's
    square (degree 2N, integrated by N + 1 Gauss-Legendre nodes)."""
    basis, wg = _gauss_legendre_basis(x)
    return basis.T @ (wg[:, None] * basis)


def clenshaw_curtis_weights(n: int) -> np.ndarray:
    """Clenshaw-Curtis weights of the N + 1 points by the closed-form cosine sum (the rule of
    eq. 4.17; the sum differs for odd and even N), ascending order like `lobatto_points`."""
    theta = np.pi * np.arange(n + 1) / n
    w = np.zeros(n + 1)
    interior = np.arange(1, n)
    v = np.ones(n - 1)
    if n % 2 == 0:
        w[0] = w[n] = 1.0 / (n**2 - 1)
        for k in range(1, n // 2):
            v -= 2.0 * np.cos(2 * k * theta[interior]) / (4 * k * k - 1)
        v -= np.cos(n * theta[interior]) / (n**2 - 1)
    else:
        w[0] = w[n] = 1.0 / n**2
        for k in range(1, (n - 1) // 2 + 1):
            v -= 2.0 * np.cos(2 * k * theta[interior]) / (4 * k * k - 1)
    w[interior] = 2.0 * v / n
    return w[::-1].copy()  # the formula is symmetric; reversed to state the ordering
