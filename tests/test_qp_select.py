"""frpqp/qp/select.py: "auto"'s choice of backend and the chain that falls back when one fails.

The chain runs on stand-in backends that fail where told (in setup, update or solve), next to a
real backend whose answer is checked against numpy's solution of the same equality QP.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from frpqp.errors import BackendError, BackendFallbackWarning, SolverError
from frpqp.qp import QPBackend, QPResult, available_backends, select
from frpqp.qp.base import SOCBlocks
from frpqp.qp.daqp_ import DAQPBackend
from frpqp.qp.select import (
    DAQP_MAX_VARIABLES,
    DAQP_ROW_ENTRIES,
    DAQP_VARIABLES,
    BackendChain,
    auto_backend,
    backend_names,
)


class StandIn(QPBackend):
    """Fails in ``fail`` ("setup", "update", "solve", "nan" or "infeasible"); else solves nothing."""

    def __init__(self, name, fail="", soc=False):
        super().__init__()
        self.name, self.fail, self.supports_soc = name, fail, soc
        self.solves = 0

    def _setup(self):
        if self.fail == "setup":
            raise RuntimeError("setup broke")

    def _update(self, **kw):
        if self.fail == "update":
            raise RuntimeError("update broke")

    def solve(self, x0=None):
        self.solves += 1
        if self.fail == "solve":
            raise ArithmeticError("solve broke")
        if self.fail == "nan":
            return QPResult(x=np.full(self.q.size, np.nan), ok=True, status="solved")
        if self.fail == "infeasible":
            return QPResult(x=None, ok=False, status="primal infeasible", infeasible=True)
        return QPResult(x=np.zeros(self.q.size), ok=True, status="solved")


def _qp():
    """minimise 1/2 ||x||^2 + q x subject to x_0 + x_1 = 1 (and 0 <= x_2 <= 5)."""
    P = sp.identity(3, format="csc")
    q = np.array([1.0, -1.0, 2.0])
    A = sp.csc_matrix(np.array([[1.0, 1.0, 0.0], [0.0, 0.0, 1.0]]))
    return P, q, A, np.array([1.0, 0.0]), np.array([1.0, 5.0])


@pytest.mark.parametrize("where", ["setup", "solve", "nan"])
def test_a_failing_backend_hands_over_with_a_warning(where):
    real = next(b for b in ("daqp", "clarabel", "osqp") if b in available_backends())
    chain = BackendChain((StandIn("broken", where), real))
    with pytest.warns(BackendFallbackWarning, match=f"QP backend 'broken' .*falling back to '{real}'"):
        chain.setup(*_qp())
        res = chain.solve(None)
    assert chain.backend.name == real and res.ok
    # The KKT system of the equality-constrained QP (x_2's bound inactive: x_2 = 0 at q_2 > 0).
    K = np.block([[np.eye(2), np.ones((2, 1))], [np.ones((1, 2)), np.zeros((1, 1))]])
    x01 = np.linalg.solve(K, [-1.0, 1.0, 1.0])[:2]
    assert np.allclose(res.x, [*x01, 0.0], atol=1e-6)


def test_an_update_failure_hands_the_updated_problem_over():
    second = StandIn("second")
    chain = BackendChain((StandIn("broken", "update"), second))
    P, q, A, l, u = _qp()
    chain.setup(P, q, A, l, u)
    with pytest.warns(BackendFallbackWarning, match="failed in update"):
        chain.update(q=2 * q, Ax=A.data, l=l, Px=P.data)
    assert chain.backend is second and np.array_equal(second.q, 2 * q)  # the new values, not the old


def test_an_infeasible_answer_is_returned_not_handed_over():
    first = StandIn("first", "infeasible")
    chain = BackendChain((first, StandIn("second")))
    chain.setup(*_qp())
    res = chain.solve(None)
    assert res.infeasible and chain.backend is first


def test_no_backend_left_is_a_solver_error():
    chain = BackendChain((StandIn("a", "solve"), StandIn("b", "solve")))
    chain.setup(*_qp())
    with (
        pytest.warns(BackendFallbackWarning),
        pytest.raises(SolverError, match="QP backend 'b' raised ArithmeticError"),
    ):
        chain.solve(None)


def test_cones_skip_the_backends_that_cannot_take_them():
    chain = BackendChain((StandIn("a", "solve", soc=True), StandIn("flat"), StandIn("cone", soc=True)))
    P, q, A, l, u = _qp()
    soc = SOCBlocks(G=sp.csc_matrix((3, 3)), b=np.array([1.0, 0.0, 0.0]), dims=(3,))
    chain.setup(P, q, A, l, u, soc)
    with pytest.warns(BackendFallbackWarning):
        chain.solve(None)
    assert chain.backend.name == "cone"


def test_auto_backend_by_size(monkeypatch):
    monkeypatch.setattr(select, "persistent_backends", lambda: ["daqp", "clarabel", "osqp"])
    small, mid, per_row = DAQP_VARIABLES, DAQP_MAX_VARIABLES, DAQP_ROW_ENTRIES
    assert auto_backend((2000, small), 2000 * 5) == "daqp"  # small: whatever its rows
    assert auto_backend((900, mid), 900 * per_row) == "daqp"  # mid-size, rows coupling many coefficients
    assert auto_backend((900, mid), 900 * per_row - 1) == "clarabel"  # ... sparser rows
    assert auto_backend((900, small + 1), 900 * (per_row - 1)) == "clarabel"
    assert auto_backend((100, mid + 1), 100 * mid) == "clarabel"  # beyond: however dense its rows
    rows = DAQPBackend.max_dense // 50 + 1  # too many rows for dense storage
    assert auto_backend((rows, 50), rows * 50) == "clarabel"
    monkeypatch.setattr(select, "persistent_backends", lambda: ["osqp", "clarabel"])
    assert auto_backend((10, 10), 100) == "clarabel"
    monkeypatch.setattr(select, "persistent_backends", lambda: ["osqp"])
    assert auto_backend((10, 10), 100) == "osqp"


def test_backend_names(monkeypatch):
    monkeypatch.setattr(select, "persistent_backends", lambda: ["auto", "osqp", "clarabel"])
    assert backend_names("OSQP") == ("OSQP", "clarabel")  # the others installed, persistent, not auto
    assert backend_names("auto") == ("auto", "osqp", "clarabel")
    assert backend_names(["daqp", "osqp"]) == ("daqp", "osqp")  # a sequence as it is
    mine = StandIn("mine")
    assert backend_names(mine) == (mine,)
    with pytest.raises(SolverError, match="backend: no backend given"):
        backend_names(())
    for bad in (3, [1, "osqp"], None):
        with pytest.raises(BackendError, match="backend: expected a solver name, a QPBackend or a sequence"):
            backend_names(bad)
