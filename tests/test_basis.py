"""Basis and coefficient conversion, against numerical integration."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.polynomial import legendre as L
from scipy.integrate import quad, solve_ivp

from frpqp.basis import Basis, from_paper, to_paper
from frpqp.poly import legendre_to_monomial


@pytest.mark.parametrize("K", [4, 5, 6, 8, 10])
def test_energy_is_diagonal_and_matches_quadrature(K):
    b = Basis(K, 30.0)
    rng = np.random.default_rng(K)
    c = rng.normal(size=K + 1)
    exact = float(np.sum(c**2 * b.energy_diag))
    T = 30.0
    num, _ = quad(lambda t: L.legval(2 * t / T - 1, c) ** 2, 0, T, limit=200)
    assert exact == pytest.approx(num / T, rel=1e-10)


@pytest.mark.parametrize("K", [4, 6, 9])
def test_elimination_is_energy_orthonormal(K):
    b = Basis(K, 12.0)
    E, G, Z = b.boundary_matrix, b.particular, b.nullspace
    H = np.diag(b.energy_diag)
    assert Z.shape == (K + 1, K - 3)
    np.testing.assert_allclose(E @ Z, 0, atol=1e-13)
    np.testing.assert_allclose(E @ G, np.eye(4), atol=1e-13)
    np.testing.assert_allclose(Z.T @ H @ Z, np.eye(K - 3), atol=1e-13)
    np.testing.assert_allclose(G.T @ H @ Z, 0, atol=1e-13)


@pytest.mark.parametrize("K", [4, 7])
def test_series_match_ode_integration(K):
    """p and v from the Legendre series equal a numerical integration of the input."""
    T = 17.0
    b = Basis(K, T)
    rng = np.random.default_rng(1)
    c = rng.normal(size=K + 1)
    p0, v0 = 1.5, -0.3
    P, V, A = b.series(c, p0, v0)
    sol = solve_ivp(
        lambda t, y: [y[1], L.legval(2 * t / T - 1, c)], (0, T), [p0, v0], rtol=1e-12, atol=1e-12, dense_output=True
    )
    t = np.linspace(0, T, 41)
    np.testing.assert_allclose(L.legval(2 * t / T - 1, P), sol.sol(t)[0], rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(L.legval(2 * t / T - 1, V), sol.sol(t)[1], rtol=1e-8, atol=1e-8)
    phi_p, phi_v, phi_a = b.input_matrices(t / T)
    np.testing.assert_allclose(p0 + v0 * t + phi_p @ c, sol.sol(t)[0], rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(v0 + phi_v @ c, sol.sol(t)[1], rtol=1e-8, atol=1e-8)


@pytest.mark.parametrize("K", [4, 6, 8])
def test_paper_coefficients_round_trip_and_evaluate(K):
    T = 30.0
    rng = np.random.default_rng(2)
    c = rng.normal(size=(3, 2, K + 1))
    p0, v0 = rng.normal(size=(3, 2)), rng.normal(size=(3, 2))
    a, p = to_paper(c, p0, v0, T)
    assert a.shape == (3, 2, K + 1) and p.shape == (3, 2, K + 3)
    np.testing.assert_allclose(from_paper(a, T), c, rtol=1e-9, atol=1e-9)
    k = np.arange(K + 1)
    np.testing.assert_allclose(p[..., 2:], a / ((k + 1) * (k + 2)))  # the paper's p_(k+2) = a_k/((k+1)(k+2))
    b = Basis(K, T)
    P, _, _ = b.series(c, p0, v0)
    t = np.linspace(0, T, 9)
    mono = np.polynomial.polynomial.polyval(t, p[..., :].reshape(-1, K + 3).T, tensor=True)
    leg = L.legval(2 * t / T - 1, P.reshape(-1, K + 3).T, tensor=True)
    np.testing.assert_allclose(mono, leg, rtol=1e-9, atol=1e-7)


def test_shifted_legendre_monomials():
    m = legendre_to_monomial(5)
    s = np.linspace(0, 1, 7)
    for k in range(6):
        e = np.zeros(6)
        e[k] = 1
        np.testing.assert_allclose(np.polynomial.polynomial.polyval(s, m[:, k]), L.legval(2 * s - 1, e), atol=1e-12)


@pytest.mark.parametrize("K", [4, 6])
def test_boundary_conditions_hold_to_1e8(K):
    """Any z gives trajectories meeting all boundary conditions (1e-8 relative)."""
    T = 20.0
    b = Basis(K, T)
    rng = np.random.default_rng(3)
    p0, v0, a0, pT, vT, aT = rng.normal(size=(6, 4, 3)) * np.array([50, 1, 0.2, 50, 1, 0.2])[:, None, None]
    r = b.boundary_data(p0, v0, a0, pT, vT, aT)
    z = rng.normal(size=(4, 3, K - 3))
    c = r @ b.particular.T + z @ b.nullspace.T
    P, V, A = b.series(c, p0, v0)
    for ser, start, end in ((P, p0, pT), (V, v0, vT), (A, a0, aT)):
        for x, target in ((-1.0, start), (1.0, end)):
            val = L.legval(x, np.moveaxis(ser, -1, 0))
            assert np.max(np.abs(val - target)) <= 1e-8 * (1 + np.max(np.abs(target)))


@pytest.mark.parametrize("K", [4, 7, 12, 13, 16])
def test_position_features_match_the_legendre_recurrence(K):
    """Phi_p from the fast features (monomials up to K = 12, Legendre beyond) equals the recurrence's."""
    b = Basis(K, 17.0)
    s = np.linspace(0.0, 1.0, 257)
    reference = b.input_matrices(s)[0]
    got = b.position_matrix(s)
    assert np.max(np.abs(got - reference)) <= 1e-12 * np.max(np.abs(reference))
    X = b.position_features(s)
    np.testing.assert_allclose(X[:, 0], 1.0)
    np.testing.assert_allclose(X[:, 1], 2 * s - 1, atol=1e-15)  # p0 + v0 T s lives in the first two


def test_grid_matrices_are_the_input_matrices_times_the_nullspace():
    b = Basis(6, 9.0)
    s, psi_p, psi_v, psi_a = b.grid(41)
    np.testing.assert_array_equal(s, np.linspace(0.0, 1.0, 41))
    for phi, psi in zip(b.input_matrices(s), (psi_p, psi_v, psi_a), strict=True):
        np.testing.assert_allclose(psi, phi @ b.nullspace, rtol=1e-13, atol=1e-13)
    assert b.grid(41)[1] is psi_p and not psi_p.flags.writeable  # cached, read-only


@pytest.mark.parametrize("n, parts", [(1, 3), (5, 16), (13, 7)])
def test_bernstein_on_parts_bounds_the_polynomial_and_ends_are_its_values(n, parts):
    from frpqp.poly import bernstein_on_parts

    c = np.random.default_rng(n).normal(size=n)
    B = bernstein_on_parts(n, parts) @ c  # (parts, n)
    edges = np.linspace(-1.0, 1.0, parts + 1)
    for w in range(parts):
        x = np.linspace(edges[w], edges[w + 1], 201)
        v = np.polynomial.polynomial.polyval(x, c)
        assert B[w].min() <= v.min() + 1e-12 and B[w].max() >= v.max() - 1e-12
        np.testing.assert_allclose(B[w, [0, -1]], v[[0, -1]], rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("n", [1, 2, 3, 7, 15, 24])
def test_legendre_to_monomial_in_x_is_leg2poly_bit_for_bit_and_near_the_exact_coefficients(n):
    from fractions import Fraction

    from frpqp.poly import legendre_x_to_monomial

    m = legendre_x_to_monomial(n)
    for k in range(n):
        e = np.zeros(k + 1)
        e[k] = 1.0
        want = np.zeros(n)
        want[: k + 1] = L.leg2poly(e)
        np.testing.assert_array_equal(m[:, k].view(np.int64), want.view(np.int64))  # signed zeros too
    # Exact P_k by the three-term recurrence in rationals: (k+1) P_{k+1} = (2k+1) x P_k - k P_{k-1}.
    exact = [[Fraction(1)], [Fraction(0), Fraction(1)]]
    for k in range(1, n):
        nxt = [Fraction(0)] * (k + 2)
        for j, c in enumerate(exact[k]):
            nxt[j + 1] += Fraction(2 * k + 1, k + 1) * c
        for j, c in enumerate(exact[k - 1]):
            nxt[j] -= Fraction(k, k + 1) * c
        exact.append(nxt)
    for k in range(n):
        np.testing.assert_allclose(m[: k + 1, k], [float(c) for c in exact[k]], rtol=1e-15, atol=0.0)
    assert not m.flags.writeable


@pytest.mark.parametrize("n, a, b", [(1, 0.5, 2.0), (6, 0.125, -0.875), (12, -1.7, 0.3)])
def test_affine_composition_is_the_binomial_expansion(n, a, b):
    from math import comb

    from frpqp.poly import affine_composition

    want = np.array([[comb(k, j) * a**j * b ** (k - j) if j <= k else 0.0 for j in range(n)] for k in range(n)])
    np.testing.assert_array_equal(affine_composition(n, a, b), want)
    c = np.random.default_rng(n).normal(size=n)
    t = np.linspace(-1.0, 1.0, 7)
    P = np.polynomial.polynomial.polyval
    np.testing.assert_allclose(P(t, c @ affine_composition(n, a, b)), P(a * t + b, c), rtol=1e-11, atol=1e-11)


def test_legendre_rows_are_legvanders_columns_bit_for_bit():
    """poly.legendre_rows (Trajectory.state's row, legendre_affine's rows): numpy's own floats, float or array."""
    from frpqp.poly import legendre_rows

    rng = np.random.default_rng(3)
    x = rng.uniform(-1.0, 1.0, 9)
    for n in (1, 2, 5, 13):
        want = L.legvander(x, n - 1)
        got = np.array(legendre_rows(x, n))
        assert got.shape == (n, x.size) and got.T.tobytes() == np.ascontiguousarray(want).tobytes()
        row = legendre_rows(float(x[0]), n)
        assert all(isinstance(r, float) for r in row) and np.array(row).tobytes() == want[0].tobytes()
