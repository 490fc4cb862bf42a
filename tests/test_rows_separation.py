"""frpqp/plan/rows/separation.py: each separation row is n̄ᵀ(p_i(t) - p_j(t)) + slack >= eps (1 + margin).

Checked against the trajectories evaluated by frpqp.Trajectory (not the rows' own geometry):
the row's value at any iterate z is the projection of the pair's separation at the row's time on
the unit normal of the linearisation point's separation.
"""

import numpy as np

from frpqp.plan.rows import MARGIN, Rows

PAIRS = np.array([[0, 1], [0, 2], [1, 2]])


def _rows(pieces, spread=(-0.25, 0.0, 0.25)):
    rows = Rows(pieces.var, pieces.grid, PAIRS, spread=spread)
    rows.add("sep", np.array([0, 2, 2]), np.array([0.3, 0.41, 0.77]))  # static rows too
    rows.build()
    moving = pieces.rng.uniform(0.1, 0.9, size=(len(rows.pairs), rows.n_moving))
    return rows, moving


def test_separation_rows_are_the_linearised_half_spaces(pieces):
    rows, moving = _rows(pieces)
    Ax, l = rows.linearise(pieces.z_lin, moving)
    l = l[: rows.n_sep]
    A = rows.matrix(Ax)
    slack = 0.125
    val = (A @ pieces.x(rows, slack))[: rows.n_sep]
    sep = rows.sep
    times = np.concatenate([sep.s, np.clip(moving.ravel(), *sep.s_range)])
    T, eps = pieces.problem.T, pieces.problem.eps
    I, J = PAIRS[sep.row_pair, 0], PAIRS[sep.row_pair, 1]
    n_rows = len(times)
    assert rows.n_sep == n_rows == sep.s.size + 3 * rows.n_moving
    lin = pieces.trajectory(pieces.z_lin).position(times * T)  # (R, N, D)
    now = pieces.trajectory(pieces.z).position(times * T)
    r = np.arange(n_rows)
    dbar = lin[r, I] - lin[r, J]
    n = dbar / np.linalg.norm(dbar, axis=1, keepdims=True)
    expected = np.einsum("rd,rd->r", n, now[r, I] - now[r, J])
    # A x = n̄ᵀ psi (z_i - z_j) + slack and l = eps (1 + MARGIN) - n̄ᵀ base: their difference is the projection.
    np.testing.assert_allclose(val - slack - l + eps * (1 + MARGIN), expected, rtol=1e-9, atol=1e-9)
    assert np.all(rows.u[: rows.n_sep] == np.inf)


def test_separation_pattern_is_fixed_while_rows_move(pieces):
    rows, moving = _rows(pieces)
    indices, indptr = rows.indices.copy(), rows.indptr.copy()
    Ax1, _ = rows.linearise(pieces.z_lin, moving)
    Ax2, _ = rows.linearise(pieces.z, np.roll(moving, 1))
    assert Ax1.shape == Ax2.shape == (len(indices),) and not np.allclose(Ax1, Ax2)
    assert np.array_equal(rows.indices, indices) and np.array_equal(rows.indptr, indptr)


def test_separation_static_rows_skip_repeats(pieces):
    rows, _ = _rows(pieces)
    n = rows.sep.s.size
    assert rows.add("sep", np.array([0, 0]), np.array([0.3 + 1e-12, 0.3])) == 0  # already there
    assert rows.add("sep", np.array([1, 1]), np.array([0.5, 0.5])) == 1  # two new ones that coincide
    assert rows.sep.s.size == n + 1


def test_separation_pairs_index_and_grow(pieces):
    rows = Rows(pieces.var, pieces.grid, PAIRS[:1])
    assert rows.add_pairs(PAIRS) == 2 and rows.add_pairs(PAIRS) == 0
    np.testing.assert_array_equal(rows.index_of(np.array([[1, 2], [0, 1], [0, 2]])), [2, 0, 1])
    assert rows.n_slacks == 3


def test_separation_with_an_ellipsoid_scales_the_normal(make_pieces):
    from conftest import small_problem

    pieces = make_pieces(small_problem(ellipsoid=(1.0, 2.0)))
    rows, moving = _rows(pieces)
    Ax, l = rows.linearise(pieces.z_lin, moving)
    l = l[: rows.n_sep]
    val = (rows.matrix(Ax) @ pieces.x(rows))[: rows.n_sep]
    sep = rows.sep
    times = np.concatenate([sep.s, np.clip(moving.ravel(), *sep.s_range)])
    T, eps = pieces.problem.T, pieces.problem.eps
    I, J = PAIRS[sep.row_pair, 0], PAIRS[sep.row_pair, 1]
    r = np.arange(len(times))
    S = np.array([1.0, 0.5])
    lin = pieces.trajectory(pieces.z_lin).position(times * T)
    now = pieces.trajectory(pieces.z).position(times * T)
    sd = (lin[r, I] - lin[r, J]) * S
    n = sd / np.linalg.norm(sd, axis=1, keepdims=True)
    expected = np.einsum("rd,rd->r", n, (now[r, I] - now[r, J]) * S)  # n̄ᵀ S (p_i - p_j) <= ||S (p_i - p_j)||
    np.testing.assert_allclose(val - l + eps * (1 + MARGIN), expected, rtol=1e-9, atol=1e-9)
