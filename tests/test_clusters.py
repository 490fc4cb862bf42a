"""frpqp/plan/clusters.py: only the vehicles whose straight paths conflict are solved; the answer certified."""

import numpy as np
import pytest

import frpqp
from frpqp.plan import clusters, policy
from frpqp.plan.assignment import optimal_assignment
from frpqp.plan.scp import SCPOptions, run_scp
from frpqp.plan.variables import Variables
from frpqp.swarm import random_transition


def _assigned(n, seed=0):
    start, goal = random_transition(n, density=5.0, seed=seed)
    perm = optimal_assignment(start, goal).permutation
    return frpqp.Problem(initial=start, final=goal[perm], T=10.0, eps=0.35, K=6)


def _dense_min(sol, samples=2001):
    """The smallest pair distance over a dense time grid, every pair (an independent check)."""
    from scipy.spatial.distance import pdist

    pos = sol.position(np.linspace(0.0, sol.problem.T, samples))
    return min(float(pdist(p).min()) for p in pos)


@pytest.fixture
def small_clusters(monkeypatch):
    """Clustered solves from 60 vehicles (the default starts at 512, too slow for a unit test)."""
    monkeypatch.setattr(policy, "CLUSTER_MIN", 60)


def test_a_clustered_solve_certifies_and_keeps_the_others_straight(small_clusters):
    problem = _assigned(200)
    sol = run_scp(problem)
    assert sol.attempts[0].method.startswith("clusters (") and sol.attempts[0].outcome == "certified"
    assert sol.certificate.holds
    assert _dense_min(sol) >= problem.eps * (1 - 1e-9)
    var = Variables(problem)
    straight = var.coef(np.zeros(var.shape))
    kept = np.all(np.isclose(sol.coef, straight, rtol=0, atol=0), axis=(1, 2))
    assert 0 < kept.sum() < problem.n_vehicles  # some vehicles solved, the others exactly on their paths
    # the cost: the whole group's solved by the loop (no clusters) as the yardstick
    whole = run_scp(problem, clusters=False)
    assert whole.attempts[0].method == "consensus"
    assert sol.cost <= whole.cost * (1 + 1e-3)
    assert sol.cost >= var.cost(np.zeros(var.shape))


def test_the_history_counts_the_whole_groups_cost(small_clusters):
    problem = _assigned(200)
    seen = []
    sol = run_scp(problem, SCPOptions(callback=lambda it, traj: seen.append((it, traj.n_vehicles, traj.cost))))
    assert sol.iterations == len(sol.history) >= 1
    assert all(n == problem.n_vehicles for _, n, _ in seen)  # the callback sees the whole group
    assert sol.history[-1]["cost"] == pytest.approx(sol.cost, rel=1e-12)
    assert seen[-1][2] == pytest.approx(sol.cost, rel=1e-12)


def test_vehicles_met_on_the_way_join_the_next_round(small_clusters, monkeypatch):
    # no halo: the moved vehicles meet some of the others, who join a second sub-problem
    monkeypatch.setattr(clusters, "HALO", 1.0)
    problem = _assigned(400, seed=1)
    sol = run_scp(problem)
    note = sol.attempts[0].method
    assert note.count("vehicles") >= 2, note  # two rounds (the second warm-started from the first)
    assert sol.certificate.holds and _dense_min(sol) >= problem.eps * (1 - 1e-9)
    assert [h["iteration"] for h in sol.history] == list(range(1, sol.iterations + 1))  # both rounds'


def test_straight_paths_that_certify_need_no_qp(small_clusters):
    start = np.stack([np.arange(80.0), np.zeros(80), np.zeros(80)], axis=1)
    problem = frpqp.Problem(initial=start, final=start + [0.0, 1.0, 0.0], T=10.0, eps=0.35, K=6)
    sol = run_scp(problem)
    assert sol.iterations == 0 and sol.certificate.holds
    assert "straight paths certify" in sol.attempts[0].method


def test_a_group_that_mostly_conflicts_is_solved_whole(small_clusters):
    problem = frpqp.swarm.protocol_problem(100, 5.0, 0)  # fixed goals: most vehicles meet another one
    sol = run_scp(problem)
    assert [a.method for a in sol.attempts] == ["consensus"]
    assert sol.certificate.holds


def test_limits_and_warm_starts_are_solved_whole(small_clusters):
    problem = _assigned(100)
    assert policy.attempts(problem, "auto", "auto")[0].method == policy.CLUSTERS
    limited = frpqp.Problem(
        initial=problem.initial, final=problem.final, T=problem.T, eps=problem.eps, K=problem.K, v_max=5.0
    )
    assert policy.CLUSTERS not in [p.method for p in policy.attempts(limited, "auto", "auto")]
    assert policy.CLUSTERS not in [p.method for p in policy.attempts(problem, "consensus", "auto")]
    sol, note = clusters.solve_clusters(problem, SCPOptions(start=np.zeros((100, 3, 7))), None)
    assert sol is None and "warm start" in note
