"""frpqp/plan/assignment.py: goal assignment, dense, sparse (candidates, column generation, a dual bound), multiscale.

Every sparse answer is compared with scipy's dense ``linear_sum_assignment`` on the same
points, and its lower bound is checked to be below the dense optimum (a feasible dual).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

import frpqp
from frpqp.instances import random_transition
from frpqp.instances.shapes import SHAPES, show_shape
from frpqp.plan import assignment as asg
from frpqp.plan.assignment import optimal_assignment


def dense_optimum(start, goal):
    cost = np.sum((start[:, None, :] - goal[None, :, :]) ** 2, axis=-1)
    r, c = linear_sum_assignment(cost)
    return float(cost[r, c].sum())


@pytest.mark.parametrize("n, density, seed", [(600, 5.0, 0), (900, 2.0, 1), (1200, 5.0, 2)])
def test_sparse_assignment_is_proven_optimal_on_the_protocol(n, density, seed, monkeypatch):
    monkeypatch.setattr(asg, "DENSE_MAX", 256)  # the sparse path at sizes the dense check takes quickly
    start, goal = random_transition(n, density=density, seed=seed)
    a = optimal_assignment(start, goal)
    assert a.method == "sparse" and a.gap <= 1e-12 and a.candidates < n * n / 10
    assert sorted(a.permutation) == list(range(n))
    assert a.cost == pytest.approx(float(np.sum((start - goal[a.permutation]) ** 2)), rel=1e-14)
    best = dense_optimum(start, goal)
    assert a.cost == pytest.approx(best, rel=1e-12)
    assert a.lower_bound <= best * (1 + 1e-12)


def test_what_the_sparse_rounds_leave_open_is_solved_coarse_to_fine(monkeypatch):
    """One sparse round only (shapes far apart do not close in one): the multiscale path finishes, optimal."""
    start = show_shape("sphere", 700, spacing=1.0, center=(0.0, 0.0, 30.0))
    goal = show_shape("logo", 700, spacing=1.0, center=(0.0, 30.0, 30.0))
    monkeypatch.setattr(asg, "_ROUNDS", 1)
    monkeypatch.setattr(asg, "_COVERED", 0.0)  # past the coverage rule: the sparse round runs
    monkeypatch.setattr(asg, "DENSE_MAX", 256)
    a = optimal_assignment(start, goal)
    best = dense_optimum(start, goal)
    assert a.method == "multiscale" and sorted(a.permutation) == list(range(700))
    assert a.lower_bound <= best * (1 + 1e-12) and best <= a.cost * (1 + 1e-12)
    assert a.cost == pytest.approx(best, rel=1e-9) and a.gap <= 1e-9


def test_small_n_is_dense_and_solve_uses_it():
    start, goal = random_transition(40, density=5.0, seed=4)
    a = optimal_assignment(start, goal)
    assert a.method == "dense" and a.cost == pytest.approx(dense_optimum(start, goal))
    sol = frpqp.solve(start, goal, T=10, eps=0.35, K=6, assign=True)
    np.testing.assert_array_equal(sol.permutation, a.permutation)


def test_coincident_points_cost_zero(monkeypatch):
    monkeypatch.setattr(asg, "DENSE_MAX", 256)
    start, goal = random_transition(700, density=5.0, seed=5)
    a = optimal_assignment(start, start[::-1].copy())
    assert a.cost == 0.0 and a.gap == 0
    np.testing.assert_array_equal(a.permutation, np.arange(700)[::-1])


@pytest.mark.parametrize("name", SHAPES)
def test_show_shapes_keep_their_spacing(name):
    from scipy.spatial import cKDTree

    p = show_shape(name, 777, spacing=1.5, center=(1.0, 2.0, 30.0))
    assert p.shape == (777, 3) and np.all(np.isfinite(p))
    d, _ = cKDTree(p).query(p, k=2)
    assert d[:, 1].min() >= 1.5 * (1 - 1e-9)
    assert d[:, 1].min() <= 1.5 * 1.3  # packed, not spread out
    if name != "sphere":
        assert np.ptp(p[:, 1]) == 0  # planar shapes: the vertical x-z plane
    assert np.allclose(p.mean(axis=0)[[1]], 2.0, atol=1.5 * 2)


def test_show_shape_bad_arguments():
    with pytest.raises(frpqp.InputError, match="name"):
        show_shape("cube", 10)
    with pytest.raises(frpqp.InputError, match="spacing"):
        show_shape("grid", 10, spacing=0)
    with pytest.raises(frpqp.InputError, match="n:"):
        show_shape("grid", 0)


def test_assign_goals_permutes_the_final_configuration_to_the_best_permutation():
    """Five vehicles: every one of the 120 permutations tried, the problem's final slots permuted with v and a."""
    import itertools

    from frpqp.plan.assignment import assign_goals

    rng = np.random.default_rng(9)
    start, goal = rng.uniform(0, 10, (5, 2)), rng.uniform(0, 10, (5, 2))
    vel, acc = rng.normal(size=(5, 2)), rng.normal(size=(5, 2))
    problem = frpqp.Problem(start, frpqp.Configuration(goal, vel, acc), T=10.0, eps=0.1)
    assigned, perm = assign_goals(problem)
    costs = {p: float(np.sum((start - goal[list(p)]) ** 2)) for p in itertools.permutations(range(5))}
    assert float(np.sum((start - goal[perm]) ** 2)) == pytest.approx(min(costs.values()), rel=1e-12)
    np.testing.assert_array_equal(assigned.final.p, goal[perm])
    np.testing.assert_array_equal(assigned.final.v, vel[perm])
    np.testing.assert_array_equal(assigned.final.a, acc[perm])
    np.testing.assert_array_equal(assigned.initial.p, start)


@pytest.mark.parametrize("seed", [0, 1])
def test_reduced_costs_give_the_same_optimal_matching(seed):
    # a matching of costs reduced by any potentials is a matching of least cost of the costs themselves
    start, goal = random_transition(400, density=5.0, seed=seed)
    rows, cols = asg.unique_pairs(*asg._candidate_graph(start, goal)[:2], 400)
    cost = asg.pair_costs(start, goal, rows, cols)
    plain = asg._match(400, rows, cols, cost)
    v = asg.slot_potentials(400, plain, rows, cols, cost)
    rng = np.random.default_rng(seed)
    for potentials in (v, v + rng.normal(0.0, 0.05, 400)):  # the last round's, and off by a little
        reduced = asg._match(400, rows, cols, cost, potentials)
        matched = np.sum((start - goal[reduced]) ** 2)
        assert matched == pytest.approx(np.sum((start - goal[plain]) ** 2), rel=1e-12)


def test_far_apart_shapes_are_assigned_optimally(monkeypatch):
    # every vehicle prices a pair below its matched one after a round: the next starts afresh
    monkeypatch.setattr(asg, "DENSE_MAX", 100)
    start, goal = show_shape("sphere", 300, spacing=1.0), show_shape("grid", 300, spacing=1.0)
    a = optimal_assignment(start, goal)
    assert a.cost == pytest.approx(dense_optimum(start, goal), rel=1e-12)


@pytest.mark.parametrize("a, b", [("sphere", "grid"), ("grid", "ring"), ("ring", "logo"), ("logo", "sphere")])
def test_shapes_apart_go_coarse_to_fine_and_stay_optimal(a, b, monkeypatch):
    """Shapes apart (candidate coverage): multiscale at once, no sparse matching, the dense optimum."""
    from frpqp.plan import assignment_multiscale as ms

    monkeypatch.setattr(asg, "DENSE_MAX", 128)
    monkeypatch.setattr(ms, "_COARSE_MIN", 32)  # 520 points: two coarse levels (130, then 33 centroids)

    def no_sparse(*args):
        raise AssertionError("the sparse matching ran")

    monkeypatch.setattr(asg, "_match", no_sparse)
    start = show_shape(a, 520, spacing=1.0, center=(0.0, 0.0, 20.0))
    goal = show_shape(b, 520, spacing=1.0, center=(0.0, 0.0, 20.0))
    got = optimal_assignment(start, goal)
    best = dense_optimum(start, goal)
    assert got.method == "multiscale" and sorted(got.permutation) == list(range(520))
    assert got.cost == pytest.approx(best, rel=1e-9) and got.lower_bound <= best * (1 + 1e-12)
    assert got.gap <= 1e-9


def test_candidate_coverage_tells_shapes_apart_from_the_protocol(monkeypatch):
    """The rho = 5 protocol's candidate graphs cover both clouds; a grid and a ring's do not."""
    monkeypatch.setattr(asg, "DENSE_MAX", 128)
    for seed in range(3):
        start, goal = random_transition(520, density=5.0, seed=seed)
        assert asg._candidate_graph(start, goal)[2] >= asg._COVERED
    start = show_shape("grid", 520, spacing=1.0, center=(0.0, 0.0, 20.0))
    goal = show_shape("ring", 520, spacing=1.0, center=(0.0, 0.0, 20.0))
    assert asg._candidate_graph(start, goal)[2] < asg._COVERED
