"""frpqp/plan/policy.py: "auto" as an ordered list of attempts, run in order and recorded on the Solution."""

import numpy as np
import pytest

import frpqp
from frpqp.plan import policy
from frpqp.plan.scp import run_scp
from frpqp.solution import Attempt


def _swarm(n: int, K: int = 6) -> frpqp.Problem:
    rng = np.random.default_rng(0)
    start = np.stack(np.meshgrid(np.arange(n), [0.0]), -1).reshape(-1, 2) * 3.0
    goal = start + rng.uniform(-1, 1, size=start.shape)
    return frpqp.Problem(initial=start, final=goal, T=10.0, eps=1.0, K=K)


def test_auto_small_groups_are_central_then_clarabel_before_a_verdict(pieces):
    plans = policy.attempts(pieces.problem, "auto", "auto")
    assert [(p.method, p.backend) for p in plans] == [("central", "auto"), ("central", "clarabel")]
    assert plans[1].after == ("separation", "max_iter") and not plans[1].verdict
    assert not plans[1].runs_after("limits") and plans[1].runs_after("max_iter")


@pytest.mark.parametrize("seed", range(20))
def test_a_swap_on_a_line_is_found_and_gets_no_second_opinion(seed):
    """On a line, a pair whose order differs at the ends must meet: no backend can certify, none is asked twice."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 12))
    start = np.sort(rng.choice(200, size=n, replace=False)).astype(float)[:, None] * 1.5
    perm = np.arange(n) if seed % 4 == 0 else rng.permutation(n)
    goal = start[perm] + 100.0
    problem = frpqp.Problem(initial=start, final=goal, T=10.0, eps=1.0, K=5)
    pair = policy.swap_on_a_line(problem)
    # Brute force over every pair: which pairs change order between t = 0 and t = T.
    d0 = start[:, 0][:, None] - start[:, 0][None, :]
    dT = goal[:, 0][:, None] - goal[:, 0][None, :]
    swapped = np.sign(d0) != np.sign(dT)
    assert (pair is None) == (not swapped.any())
    if pair is not None:
        i, j = pair
        assert i < j and swapped[i, j]
    second = [p for p in policy.attempts(problem, "auto", "auto") if p.backend == "clarabel"]
    assert bool(second) == (pair is None)


def test_no_swap_on_a_line_in_the_plane():
    start = np.array([[0.0, 0.0], [10.0, 0.0]])
    assert policy.swap_on_a_line(frpqp.Problem(initial=start, final=start[::-1], T=10.0, eps=1.0)) is None


def test_auto_large_groups_consensus_then_central():
    problem = _swarm(60)  # 60 x 2 x 3 = 360 free coefficients > CENTRAL_MAX
    assert problem.n_vehicles * problem.dim * (problem.K - 3) > policy.CENTRAL_MAX
    plans = policy.attempts(problem, "auto", "osqp")
    assert [p.method for p in plans] == ["consensus", "central"]
    assert plans[1].after is None and not plans[1].runs_after("solver")


@pytest.mark.parametrize("own", [dict(v_max=50.0), dict(regions=[frpqp.Region(0, [-10.0, -10.0], [500.0, 10.0])])])
def test_auto_large_groups_with_own_rows_split_then_central(own):
    from dataclasses import replace

    problem = replace(_swarm(60), **own)
    plans = [p for p in policy.attempts(problem, "auto", "osqp") if p.backend == "osqp"]
    assert [p.method for p in plans] == ["split", "central"] and plans[0].centralise


def test_limits_try_the_cones_first():
    from conftest import small_problem

    plans = policy.attempts(small_problem(v_max=5.0), "auto", "auto")
    assert [(p.method, p.backend) for p in plans] == [("central", "clarabel"), ("central", "auto")]
    assert plans[1].runs_after("solver") and plans[1].runs_after("limits")


def test_explicit_method_and_backend_are_one_attempt(pieces):
    assert [(p.method, p.backend) for p in policy.attempts(pieces.problem, "central", "osqp")] == [("central", "osqp")]
    assert [p.method for p in policy.attempts(_swarm(60), "split", "osqp")] == ["split"]


def test_the_attempts_are_recorded_on_the_solution(pieces):
    sol = run_scp(pieces.problem)
    assert sol.certificate.holds and len(sol.attempts) >= 1 and sol.iterations >= 1
    last = sol.attempts[-1]
    assert isinstance(last, Attempt) and last.certified and last.method == "central"
    assert last.backend.startswith("auto") and last.iterations == sol.iterations
    assert 0 < sum(a.seconds for a in sol.attempts) <= sol.solve_time
    assert all(not a.certified for a in sol.attempts[:-1])


def test_an_attempt_that_fails_is_recorded_with_why(pieces, monkeypatch):
    from frpqp.plan import step as step_module
    from frpqp.plan.central import CentralStep

    class Broken(CentralStep):
        def solve(self, *args):
            raise frpqp.SolverError("no QP today")

    monkeypatch.setitem(step_module.STEPS, "broken", lambda var, options: Broken(var, options.backend))
    plans = (
        policy.Plan("broken", "osqp", "a step that fails"),
        policy.Plan("central", "clarabel", "after any failure", after=("*",)),
    )
    monkeypatch.setattr("frpqp.plan.scp.attempts", lambda *a: plans)
    sol = run_scp(pieces.problem)
    first, last = sol.attempts
    assert first.method == "broken" and first.outcome == "solver: no QP today" and not first.certified
    assert last.reason == "after any failure" and last.certified and last.backend.startswith("clarabel")
    assert sol.backend == "clarabel"


def test_infeasible_carries_the_attempts():
    problem = frpqp.Problem(initial=[[0.0], [2.0]], final=[[2.0], [0.0]], T=5.0, eps=1.0, K=4)  # 1-D swap
    with pytest.raises(frpqp.InfeasibleError) as info:
        run_scp(problem)
    tried = info.value.attempts
    assert [a.method for a in tried][0] == "central" and all(not a.certified for a in tried)
    assert all(a.seconds > 0 and a.outcome for a in tried)


def test_auto_asks_clarabel_before_calling_a_problem_infeasible(pieces, monkeypatch):
    from frpqp.plan import step as step_module
    from frpqp.plan.central import CentralStep

    class Stuck(CentralStep):
        def solve(self, *args):
            raise frpqp.InfeasibleError("stuck in a corner", kind="separation")

    monkeypatch.setitem(
        step_module.STEPS,
        "central",
        lambda var, o: CentralStep(var, o.backend) if o.backend == "clarabel" else Stuck(var, o.backend),
    )
    sol = run_scp(pieces.problem)
    first, second = sol.attempts
    assert first.outcome.startswith("separation: stuck") and second.certified and sol.backend == "clarabel"
    assert second.reason.startswith("Clarabel's second opinion")


def test_no_second_opinion_from_the_backend_that_gave_the_verdict(pieces, monkeypatch):
    from frpqp.plan import step as step_module
    from frpqp.plan.central import CentralStep

    class StuckOnClarabel(CentralStep):  # its chain had handed the QPs to Clarabel, and Clarabel got stuck
        @property
        def name(self):
            return "clarabel"

        def solve(self, *args):
            raise frpqp.InfeasibleError("stuck in a corner", kind="separation")

    second = policy.attempts(pieces.problem, "auto", "auto")[1]
    assert second.repeats("clarabel") and not second.repeats("daqp")
    assert not policy.Plan("central", "clarabel", "the verdict").repeats("clarabel")
    monkeypatch.setitem(
        step_module.STEPS,
        "central",
        lambda var, o: CentralStep(var, o.backend) if o.backend == "clarabel" else StuckOnClarabel(var, o.backend),
    )
    with pytest.raises(frpqp.InfeasibleError) as info:
        run_scp(pieces.problem)
    (only,) = info.value.attempts
    assert only.outcome.startswith("separation: stuck") and only.backend == "auto -> clarabel"
