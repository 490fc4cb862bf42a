"""frpqp/qp/batched.py: a batch of small dense QPs, each answer checked by its KKT conditions.

The conditions are computed here with numpy and scipy's non-negative least squares: the point
keeps every row, and multipliers >= 0 on the rows it holds at their bound cancel the gradient.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import nnls

pytest.importorskip("daqp")

from frpqp.qp.batched import solve_each  # noqa: E402


def _batch(rng, nb, n, m, pad):
    M = rng.normal(size=(nb, n, n))
    H = M @ np.swapaxes(M, 1, 2) + 0.5 * np.eye(n)
    f = rng.normal(size=(nb, n))
    A = rng.normal(size=(nb, m, n))
    x0 = rng.normal(size=(nb, n))
    c = np.einsum("bmn,bn->bm", A, x0) - rng.uniform(0, 1, size=(nb, m))  # x0 keeps every row: feasible
    f = f - 5.0 * np.einsum("bmn,bm->bn", A, np.ones((nb, m)))  # pulled against the rows: some bind
    A[:, m - pad :] = 0.0  # the padded rows
    c[:, m - pad :] = -1.0
    return H, f, A, c


def _kkt_residual(H, f, A, c, x):
    rows = A @ x - c
    active = rows <= 1e-7 * (1 + np.abs(c))
    grad = H @ x + f
    if not active.any():
        return float(np.abs(rows.min(initial=0.0))), float(np.linalg.norm(grad))
    _, res = nnls(A[active].T, grad)  # grad = A_act^T lam, lam >= 0
    return float(max(0.0, -rows.min())), float(res)


@pytest.mark.parametrize("seed", range(3))
def test_every_answer_is_optimal(seed):
    rng = np.random.default_rng(seed)
    H, f, A, c = _batch(rng, nb=12, n=6, m=25, pad=5)
    x, ok = solve_each(H, f, A, c)
    assert x.shape == (12, 6) and ok.all()
    binding = 0
    for b in range(12):
        infeas, stationarity = _kkt_residual(H[b], f[b], A[b], c[b], x[b])
        assert infeas <= 1e-8 and stationarity <= 1e-7 * (1 + np.linalg.norm(f[b]))
        binding += int(np.any(A[b] @ x[b] - c[b] <= 1e-7 * (1 + np.abs(c[b]))))
    assert binding == 12  # not the unconstrained minima


def test_without_binding_rows_the_answer_is_the_unconstrained_minimum():
    rng = np.random.default_rng(5)
    H, f, _, _ = _batch(rng, nb=3, n=4, m=6, pad=0)
    A = np.zeros((3, 6, 4))
    c = np.full((3, 6), -1.0)  # padding only
    x, ok = solve_each(H, f, A, c)
    assert ok.all() and np.allclose(x, np.linalg.solve(H, -f[..., None])[..., 0], atol=1e-10)


def test_an_infeasible_problem_is_a_nan_row_and_the_others_are_solved():
    rng = np.random.default_rng(6)
    H, f, A, c = _batch(rng, nb=3, n=3, m=8, pad=2)
    A[1, 0], c[1, 0] = [1.0, 0.0, 0.0], 1.0  # x_0 >= 1
    A[1, 1], c[1, 1] = [-1.0, 0.0, 0.0], 0.0  # x_0 <= 0
    x, ok = solve_each(H, f, A, c)
    assert ok.tolist() == [True, False, True]
    assert np.isnan(x[1]).all() and np.isfinite(x[[0, 2]]).all()
