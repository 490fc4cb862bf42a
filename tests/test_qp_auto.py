"""frpqp/qp/auto.py: DAQP or Clarabel per pattern; a DAQP answer Clarabel must replace leaves DAQP for good."""

import numpy as np
import pytest
import scipy.sparse as sp

from frpqp.qp import QPResult, available_backends, make_backend

pytestmark = pytest.mark.skipif(not {"daqp", "clarabel"} <= set(available_backends()), reason="needs daqp and clarabel")


def _qp(shift: float = 0.0):
    """min 1/2 |x|^2 - (1, 2) x  s.t.  x_0 + x_1 >= 4 + shift, x_0 <= 1: the optimum is (1, 3 + shift)."""
    P = sp.csc_matrix(np.eye(2))
    q = np.array([-1.0, -2.0])
    A = sp.csc_matrix(np.array([[1.0, 1.0], [1.0, 0.0]]))
    return P, q, A, np.array([4.0 + shift, -np.inf]), np.array([np.inf, 1.0])


def test_small_qps_go_to_daqp():
    auto = make_backend("auto")
    auto.setup(*_qp())
    res = auto.solve()
    assert auto.name == "daqp" and res.ok
    np.testing.assert_allclose(res.x, [1.0, 3.0], atol=1e-8)


def test_a_daqp_failure_is_answered_by_clarabel_and_daqp_is_left(monkeypatch):
    from frpqp.qp import daqp_

    calls = []

    def stalls(self, x0=None):
        calls.append(1)
        return QPResult(x=None, ok=False, status="exitflag -6")

    monkeypatch.setattr(daqp_.DAQPBackend, "solve", stalls)
    auto = make_backend("auto")
    auto.setup(*_qp())
    res = auto.solve()
    assert res.ok and auto.left == "daqp" and auto.name == "clarabel" and len(calls) == 1
    np.testing.assert_allclose(res.x, [1.0, 3.0], atol=1e-6)
    auto.update(l=np.array([5.0, -np.inf]))  # new values: Clarabel, DAQP is not asked again
    np.testing.assert_allclose(auto.solve().x, [1.0, 4.0], atol=1e-6)
    auto.setup(*_qp(2.0))  # a new pattern: still Clarabel
    np.testing.assert_allclose(auto.solve().x, [1.0, 5.0], atol=1e-6)
    assert auto.name == "clarabel" and len(calls) == 1


def test_an_infeasible_qp_stays_infeasible_after_the_second_opinion():
    P, q, A, l, u = _qp()
    auto = make_backend("auto")
    auto.setup(P, q, A, np.array([4.0, 2.0]), np.array([np.inf, 1.0]))  # x_0 >= 2 and x_0 <= 1
    res = auto.solve()
    assert res.infeasible and not res.ok and auto.left is None
