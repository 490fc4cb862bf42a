"""The QP backends (frpqp/qp/osqp_.py, clarabel_.py, daqp_.py, generic.py) behind frpqp/qp/base.py, made by __init__.py.

Each backend's answer is checked against the optimality (KKT) conditions of the QP, computed
here with numpy alone: feasibility, a multiplier for the rows at their bounds that cancels the
gradient, with the sign each bound allows. Then the same after :meth:`QPBackend.update` (new
values in the fixed pattern), and a QP that cannot be feasible is never reported solved.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from frpqp.qp import available_backends, make_backend

BACKENDS = [b for b in ("osqp", "clarabel", "daqp", "qpsolvers:clarabel") if b in available_backends()]
#: OSQP's operator splitting is accurate to its tolerances, not to rounding.
TOL = {"osqp": 1e-3}


def _qp(seed: int, n: int = 6, m: int = 9):
    rng = np.random.default_rng(seed)
    M = rng.normal(size=(n, n))
    P = M @ M.T + np.eye(n)
    q = rng.normal(size=n) * 5
    A = rng.normal(size=(m, n))
    A[np.abs(A) < 0.3] = 0.0  # some sparsity, the same pattern for the update
    x_in = rng.normal(size=n)
    Ax = A @ x_in
    l, u = Ax - rng.uniform(0.1, 1.0, m), Ax + rng.uniform(0.1, 1.0, m)
    l[0] = u[0] = Ax[0]  # an equality row
    l[1] = -np.inf  # one-sided rows
    u[2] = np.inf
    return P, q, A, l, u


def _kkt_error(P, q, A, l, u, x, scale):
    """Largest violation of the KKT conditions at x (relative to the data's scale)."""
    Ax = A @ x
    feas = max(np.max(l - Ax, initial=0.0), np.max(Ax - u, initial=0.0))
    at_l = np.isfinite(l) & (np.abs(Ax - l) <= 1e-6 * scale)
    at_u = np.isfinite(u) & (np.abs(Ax - u) <= 1e-6 * scale)
    active = at_l | at_u
    g = P @ x + q
    if active.any():
        y, *_ = np.linalg.lstsq(A[active].T, -g, rcond=None)  # P x + q + A_act^T y = 0
        resid = np.linalg.norm(g + A[active].T @ y)
        # y >= 0 pushes up against an upper bound, y <= 0 against a lower one; equalities either way.
        eq = at_l[active] & at_u[active]
        sign = np.where(eq, 0.0, np.where(at_u[active], -np.minimum(y, 0.0), np.maximum(y, 0.0)))
        sign_err = float(np.max(sign, initial=0.0))
    else:
        resid, sign_err = np.linalg.norm(g), 0.0
    return max(feas, resid / scale, sign_err / scale)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("seed", range(4))
def test_the_answer_meets_the_kkt_conditions_before_and_after_an_update(backend, seed):
    P, q, A, l, u = _qp(seed)
    qp = make_backend(backend)
    Pc, Ac = sp.csc_matrix(P), sp.csc_matrix(A)
    qp.setup(Pc, q, Ac, l, u)
    res = qp.solve()
    assert res.ok and res.x is not None, res.status
    scale = 1.0 + np.abs(q).max()
    assert _kkt_error(P, q, A, l, u, res.x, scale) < TOL.get(backend, 1e-6)
    # New values in the same pattern (what the SCP loop does every iteration).
    rng = np.random.default_rng(100 + seed)
    A2 = A.copy()
    A2[A2 != 0] *= rng.uniform(0.5, 1.5, np.count_nonzero(A2))
    q2 = rng.normal(size=q.size) * 5
    x_in = np.linalg.lstsq(A2[:1], [0.0], rcond=None)[0]
    l2, u2 = l.copy(), u.copy()
    l2[0] = u2[0] = float(A2[0] @ x_in)
    fin = np.isfinite(l2) & np.isfinite(u2) & (l2 < u2)
    mid = (A2 @ x_in)[fin]
    l2[fin], u2[fin] = mid - 1.0, mid + 1.0
    l2[2] = min(l2[2], float(A2[2] @ x_in) - 1.0)
    u2[1] = max(u2[1], float(A2[1] @ x_in) + 1.0)
    qp.update(q=q2, Ax=sp.csc_matrix(A2).data, l=l2, u=u2)
    res2 = qp.solve(res.x)
    assert res2.ok and res2.x is not None, res2.status
    assert _kkt_error(P, q2, A2, l2, u2, res2.x, 1.0 + np.abs(q2).max()) < TOL.get(backend, 1e-6)


@pytest.mark.parametrize("backend", BACKENDS)
def test_an_infeasible_qp_is_never_reported_solved(backend):
    P = sp.csc_matrix(np.eye(2))
    A = sp.csc_matrix(np.array([[1.0, 0.0], [1.0, 0.0]]))
    qp = make_backend(backend)
    qp.setup(P, np.zeros(2), A, np.array([1.0, -np.inf]), np.array([np.inf, 0.0]))  # x0 >= 1 and x0 <= 0
    res = qp.solve()
    assert not res.ok


def test_update_before_setup_is_refused():
    with pytest.raises(RuntimeError, match="update before setup"):
        make_backend("daqp").update(q=np.zeros(2))


@pytest.mark.skipif("daqp" not in available_backends(), reason="needs daqp")
def test_daqp_adds_up_entries_stored_twice_and_rows_out_of_order():
    """DAQP's dense copy of a CSC matrix is scipy's: repeated entries add up, unsorted rows stay where they are."""
    from frpqp.qp.daqp_ import _entries

    P = sp.csc_matrix(np.eye(2))
    q = np.array([-1.0, -2.0])
    # Column 0 stores row 0 twice (0.5 + 0.5) and lists row 1 first: A = [[1, 1], [1, 0]].
    A = sp.csc_matrix((np.array([1.0, 0.5, 0.5, 1.0]), np.array([1, 0, 0, 0]), np.array([0, 3, 4])), shape=(2, 2))
    canonical = sp.csc_matrix(A.toarray())
    assert _entries(A)[1] and not _entries(canonical)[1]
    np.testing.assert_array_equal(_entries(A)[0], [2, 0, 0, 1])  # row-major flat positions of the stored entries
    l, u = np.array([4.0, -np.inf]), np.array([np.inf, 1.0])
    got, want = make_backend("daqp"), make_backend("daqp")
    got.setup(P, q, A, l, u)
    want.setup(P, q, canonical, l, u)
    np.testing.assert_allclose(got.solve().x, want.solve().x, atol=1e-12)
    got.update(Ax=A.data * 2.0)  # [[2, 2], [2, 0]]: x_0 + x_1 >= 2, x_0 <= 0.5
    want.update(Ax=canonical.data * 2.0)
    np.testing.assert_allclose(got.solve().x, want.solve().x, atol=1e-12)


@pytest.mark.skipif("daqp" not in available_backends(), reason="needs daqp")
def test_daqp_warm_start_puts_each_active_row_at_its_own_bound():
    """min ||x - c||^2 with x_0 >= 1 (active at its lower bound) and x_1 <= -1 (at its upper one): the
    warm start names each row's bound (DAQP: 1 upper, 1 | 2 lower), and from it DAQP starts at the optimum."""
    import daqp

    P = sp.csc_matrix(2.0 * np.eye(3))
    q = -2.0 * np.array([0.0, 0.0, 5.0])  # c = (0, 0, 5)
    A = sp.csc_matrix(np.eye(3))
    l, u = np.array([1.0, -np.inf, -10.0]), np.array([np.inf, -1.0, 10.0])
    b = make_backend("daqp")
    b.setup(P, q, A, l, u)
    res = b.solve()
    np.testing.assert_allclose(res.x, [1.0, -1.0, 5.0], atol=1e-12)
    np.testing.assert_array_equal(b._sense, [3, 1, 0])
    sense = b._sense.copy()
    _, _, flag, info = daqp.solve(b._H, b.q, b._A, b._up, b._lo, sense)
    assert flag == 1 and info["iterations"] <= 1  # the working set given is the optimal one
    np.testing.assert_allclose(b.solve(res.x).x, res.x, atol=1e-12)


def test_csc_from_a_pattern_its_maker_guarantees_is_the_validated_one():
    from frpqp.qp.base import csc_pattern, csc_with_values

    A = sp.random(30, 8, density=0.3, format="csc", random_state=3)
    indices, indptr = A.indices.copy(), A.indptr.copy()
    B = csc_pattern(indices, indptr, A.shape)
    assert type(B) is type(A) and B.shape == A.shape and B.nnz == A.nnz and not B.data.any()
    assert B.indices is indices and B.indptr is indptr  # shared, and read-only from now on
    with pytest.raises(ValueError):
        indices[0] = 1
    B.check_format(full_check=True)  # what scipy would have checked holds
    assert B.has_canonical_format
    vals = np.arange(1.0, A.nnz + 1.0)
    C = csc_with_values(B, vals)
    valid = sp.csc_matrix((vals, A.indices, A.indptr), shape=A.shape)
    np.testing.assert_array_equal(C.toarray(), valid.toarray())
    np.testing.assert_array_equal(C @ np.arange(8.0), valid @ np.arange(8.0))


def test_persistent_backends_lead_the_available_ones():
    from frpqp.qp import persistent_backends

    names = available_backends()
    assert names[: len(persistent_backends())] == persistent_backends()
    assert all(":" not in b for b in persistent_backends()) and "auto" in persistent_backends()
