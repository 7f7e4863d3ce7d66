"""Chebyshev-Lobatto tools (eqs. 4.7-4.20) against polynomials whose answers are known."""

from __future__ import annotations

import numpy as np
import pytest

from planning.chebyshev import (
    barycentric_weights,
    clenshaw_curtis_weights,
    differentiation_matrix,
    interpolation_matrix,
    knot_times,
    lobatto_points,
    mass_matrix,
    quadrature_weights,
)


def test_points_ascend_in_time_unlike_eq_4_8():
    x = lobatto_points(9)
    assert x[0] == -1.0 and x[-1] == 1.0 and np.all(np.diff(x) > 0)
    np.testing.assert_allclose(x, np.cos(np.pi * np.arange(10) / 9)[::-1], atol=1e-15)
    t = knot_times(9, 2.0)
    assert t[0] == 0.0 and t[-1] == pytest.approx(2.0)
    assert not np.any(np.isclose(t, 1.0))  # 10 knots: none at mid-time


@pytest.mark.parametrize("n", [5, 9, 10, 39])
def test_differentiation_and_interpolation_are_exact_to_degree_n(n):
    x = lobatto_points(n)
    d = differentiation_matrix(x)
    rng = np.random.default_rng(n)
    coeffs = rng.normal(size=n + 1)
    p = np.polynomial.Polynomial(coeffs)
    np.testing.assert_allclose(d @ p(x), p.deriv()(x), atol=1e-9 * np.abs(coeffs).sum() * n**2)
    pts = np.linspace(-1, 1, 57)
    np.testing.assert_allclose(interpolation_matrix(x, pts) @ p(x), p(pts), atol=1e-10 * n)
    e = interpolation_matrix(x, x[[0, 3]])
    np.testing.assert_array_equal(e, np.eye(n + 1)[[0, 3]])  # knots exact (eq. 4.11)


def test_barycentric_weights_match_the_chebyshev_closed_form():
    n = 12
    mu = barycentric_weights(lobatto_points(n))
    closed = (-1.0) ** np.arange(n + 1) * np.r_[0.5, np.ones(n - 1), 0.5]
    np.testing.assert_allclose(mu / mu[0], closed / closed[0], rtol=1e-12)


@pytest.mark.parametrize("n", [8, 9, 10, 11])
def test_clenshaw_curtis_weights_odd_and_even_n(n):
    x = lobatto_points(n)
    w = quadrature_weights(x)
    np.testing.assert_allclose(w, clenshaw_curtis_weights(n), atol=1e-13)
    assert w.sum() == pytest.approx(2.0)
    for k in range(n + 1):  # exact for x^k, k <= N (eq. 4.17)
        exact = (1 - (-1) ** (k + 1)) / (k + 1)
        assert w @ x**k == pytest.approx(exact, abs=1e-12)


def test_mass_matrix_is_exact_for_squared_jerk_where_clenshaw_curtis_is_not():
    n = 9  # jerk of a degree-9 trajectory: degree 6, squared: 12 > N
    x = lobatto_points(n)
    jerk = np.polynomial.Polynomial(np.random.default_rng(1).normal(size=7))
    exact = (jerk**2).integ()(1.0) - (jerk**2).integ()(-1.0)
    f = jerk(x)
    assert f @ mass_matrix(x) @ f == pytest.approx(exact, rel=1e-12)
    cc = clenshaw_curtis_weights(n) @ f**2
    assert abs(cc - exact) > 1e-6 * exact
