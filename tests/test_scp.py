"""frpqp/plan/scp.py: the loop: its stopping rule, its history entries, its attempts."""

import numpy as np
import pytest

import frpqp
from frpqp.plan.scp import SCPOptions, run_scp
from frpqp.solution import Iteration


def _reversal(n: int = 6, K: int = 7):
    q = np.c_[4.0 * np.arange(n), np.zeros(n), np.zeros(n)]
    return frpqp.Problem(initial=q, final=q[::-1], T=5.0, eps=3.0, K=K)


@pytest.mark.parametrize("backend", ["daqp", "clarabel"])
def test_a_converged_answer_changed_the_cost_by_less_than_tol(backend):
    """A certified rise is not "converged": the answer's last step changed the cost by at most tol."""
    tol = 1e-4
    sol = run_scp(_reversal(), SCPOptions(backend=backend, tol=tol))
    assert sol.certificate.holds
    if sol.status == "converged" and sol.iterations >= 2:
        last, before = sol.history[-1].cost, sol.history[-2].cost
        assert abs(before - last) <= tol * last
    certified = [h.cost for h in sol.history if h.certified]
    assert sol.cost == pytest.approx(certified[-1])


def test_history_entries_are_iterations_that_read_as_mappings(pieces):
    sol = run_scp(pieces.problem)
    h = sol.history[0]
    assert isinstance(h, Iteration) and h.iteration == 1
    assert h["cost"] == h.cost and set(h) == {
        "iteration",
        "cost",
        "violation",
        "certified",
        "rows",
        "pairs",
        "slack",
        "rho",
    }
    assert dict(h) == {k: getattr(h, k) for k in h} and h == dict(h)
    with pytest.raises(KeyError):
        h["nope"]


def test_a_solve_counts_the_time_of_every_attempt(pieces):
    sol = run_scp(pieces.problem)
    assert sol.solve_time >= sum(a.seconds for a in sol.attempts) > 0


def _dense_min(sol, samples=20001):
    """The smallest pair distance over a dense time grid, every pair (an independent check)."""
    from scipy.spatial.distance import pdist

    pos = sol.position(np.linspace(0.0, sol.problem.T, samples))
    return min(float(pdist(p).min()) for p in pos)


def test_a_converged_iterate_that_breaks_a_bound_ends_at_a_feasible_iterate_within_tol(monkeypatch):
    """Three collinear vehicles reversing (K 11): an iterate converges in cost, every row held, yet
    comes too near between rows; the answer is an earlier grid-feasible iterate within tol of its
    cost, certified, its history entry marked so, instead of more QPs refining rows at that cost."""
    from frpqp.plan import scp

    q = np.c_[np.arange(3.0), np.zeros(3)]
    problem = frpqp.Problem(initial=q, final=q[::-1], T=10.0, eps=0.8159, K=11)
    tol = 1e-4
    sol = run_scp(problem, SCPOptions(backend="daqp", tol=tol))
    assert sol.certificate.holds and sol.status == "converged"
    assert _dense_min(sol) >= problem.eps * (1.0 - 1e-9)
    certified = [h for h in sol.history if h.certified]
    assert certified and certified[-1].cost == pytest.approx(sol.cost, rel=1e-12)
    assert certified[-1].iteration < sol.iterations  # an earlier iterate: the last one broke a bound
    last = sol.history[-1]
    assert not last.certified and abs(last.cost - sol.history[-2].cost) <= tol * last.cost  # it had converged
    assert sol.cost <= last.cost * (1.0 + tol)
    monkeypatch.setattr(scp._Loop, "_near_candidate", lambda self, *args: None)
    refined = run_scp(problem, SCPOptions(backend="daqp", tol=tol))
    assert refined.certificate.holds and refined.iterations > sol.iterations
    assert sol.cost <= refined.cost * (1.0 + 2.0 * tol)


def test_a_candidate_the_grid_proves_broken_is_not_certified(monkeypatch):
    """Four collinear vehicles reversing (K 5): settled iterates whose grid distances fall short of
    eps by more than rounding are not certified exactly; the solve and its history are the same as
    when every candidate is certified (so each one skipped did fail its certificate), with fewer
    certificates."""
    from frpqp.plan import scp
    from frpqp.plan.incremental import Incremental

    problem = _reversal(4, K=5)
    calls: list[int] = []
    real = Incremental.certify
    monkeypatch.setattr(Incremental, "certify", lambda self, traj: calls.append(1) or real(self, traj))
    sol = run_scp(problem, SCPOptions(backend="daqp"))
    proved = len(calls)
    monkeypatch.setattr(scp, "_PROOF", 1e300)  # no grid distance proves anything: every candidate certified
    calls.clear()
    every = run_scp(problem, SCPOptions(backend="daqp"))
    assert sol.certificate.holds and sol.cost == every.cost and sol.iterations == every.iterations
    assert list(sol.history) == list(every.history)
    assert sum(h.certified is False for h in every.history) >= 2
    assert proved < len(calls)
