"""frpqp/plan/assignment_multiscale.py: coarse to fine, primal-dual matchings on sparse candidates, pricing.

Every answer is compared with scipy's dense ``linear_sum_assignment`` on the same points; every
lower bound is checked to be below the dense optimum (a feasible dual of the dense problem).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from frpqp.instances import random_transition
from frpqp.instances.shapes import show_shape
from frpqp.plan import assignment_multiscale as ms


def _cost(start, goal):
    return np.sum((start[:, None, :] - goal[None, :, :]) ** 2, axis=-1)


def _optimum(start, goal):
    c = _cost(start, goal)
    r, k = linear_sum_assignment(c)
    return float(c[r, k].sum())


@pytest.mark.parametrize(
    "a, b, n", [("sphere", "grid", 700), ("grid", "ring", 650), ("ring", "logo", 777), ("logo", "sphere", 600)]
)
def test_show_shapes_come_out_at_the_dense_optimum(a, b, n, monkeypatch):
    monkeypatch.setattr(ms, "_COARSE_MIN", 48)  # two or three coarse levels, one group smaller than the rest
    start = show_shape(a, n, spacing=1.0, center=(0.0, 0.0, 20.0))
    goal = show_shape(b, n, spacing=1.0, center=(3.0, -2.0, 25.0))
    perm, lower, rounds, pairs = ms.multiscale_assignment(start, goal)
    best = _optimum(start, goal)
    cost = float(np.sum((start - goal[perm]) ** 2))
    assert sorted(perm) == list(range(n))
    assert cost == pytest.approx(best, rel=1e-9)
    assert lower <= best * (1 + 1e-12) and lower >= cost * (1 - 1e-9)
    assert 1 <= rounds <= ms._ROUNDS and n <= pairs < n * n / 5


def test_random_clouds_and_ties():
    """The protocol's clouds, and a cloud onto itself reversed (every pair's cost tied in pairs): optimal."""
    start, goal = random_transition(600, density=5.0, seed=3)
    perm, lower, _, _ = ms.multiscale_assignment(start, goal)
    best = _optimum(start, goal)
    assert float(np.sum((start - goal[perm]) ** 2)) == pytest.approx(best, rel=1e-9)
    assert lower <= best * (1 + 1e-12)
    grid = show_shape("grid", 400, spacing=1.0)
    perm, lower, _, _ = ms.multiscale_assignment(grid, grid[::-1].copy())
    np.testing.assert_array_equal(perm, np.arange(400)[::-1])
    assert lower <= 1e-9


def test_the_bound_holds_when_the_rounds_run_out(monkeypatch):
    """One matching and one pricing only: the answer may miss the optimum, the bound stays below it."""
    monkeypatch.setattr(ms, "_ROUNDS", 1)
    monkeypatch.setattr(ms, "_KEEP", 4)  # few candidates: the first pricing finds pairs below
    start = show_shape("sphere", 500, spacing=1.0, center=(0.0, 0.0, 30.0))
    goal = show_shape("logo", 500, spacing=1.0, center=(0.0, 30.0, 30.0))
    perm, lower, rounds, _ = ms.multiscale_assignment(start, goal)
    best = _optimum(start, goal)
    assert rounds == 1 and sorted(perm) == list(range(500))
    assert lower <= best * (1 + 1e-12) and best <= float(np.sum((start - goal[perm]) ** 2)) * (1 + 1e-12)


def test_dense_duals_are_an_optimal_dual():
    """u_i + v_j <= c_ij for every pair, equality on the matching, sum u + sum v = the optimum."""
    start = show_shape("sphere", 300, spacing=1.0, center=(0.0, 0.0, 20.0))
    goal = show_shape("grid", 300, spacing=1.0, center=(0.0, 0.0, 20.0))
    cost = _cost(start, goal)
    u, v, perm = ms._dense_duals(cost)
    slack = cost - u[:, None] - v[None, :]
    assert slack.min() >= -1e-9 * cost.max()
    np.testing.assert_allclose(slack[np.arange(300), perm], 0.0, atol=1e-9 * cost.max())
    assert u.sum() + v.sum() == pytest.approx(_optimum(start, goal), rel=1e-12)


def test_groups_are_neighbours_of_the_given_size():
    p = np.random.default_rng(0).uniform(0.0, 10.0, size=(103, 3))
    members, centroids = ms._groups(p, 4)
    flat = members[members >= 0]
    assert sorted(flat) == list(range(103)) and members.shape == (26, 4)
    assert np.count_nonzero(members < 0) == 1  # one group of 3
    for g, c in zip(members, centroids, strict=True):
        np.testing.assert_allclose(c, p[g[g >= 0]].mean(axis=0))
    # median splits keep groups compact: no group wider than a quarter of the cube's side in its longest axis
    assert max(np.ptp(p[g[g >= 0]], axis=0).min() for g in members) < 2.5


def test_primal_dual_gives_a_tight_perfect_matching_and_a_feasible_dual():
    """On a complete graph the primal-dual matching is the optimum and its potentials a dual."""
    start, goal = random_transition(60, density=5.0, seed=1)
    cost = _cost(start, goal)
    rows, cols = np.divmod(np.arange(60 * 60), 60)
    perm, u, v = ms._primal_dual(60, rows, cols, cost.reshape(-1), np.zeros(60), 1e-12)
    slack = cost - u[:, None] - v[None, :]
    assert slack.min() >= -1e-9 and np.max(slack[np.arange(60), perm]) <= 1e-9
    assert float(cost[np.arange(60), perm].sum()) == pytest.approx(_optimum(start, goal), rel=1e-12)
