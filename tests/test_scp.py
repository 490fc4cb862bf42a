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
