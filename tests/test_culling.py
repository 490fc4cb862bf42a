"""frpqp/plan/culling.py: the swept boxes hold every path, and no pair that comes near is culled.

The boxes are checked against positions evaluated by frpqp.Trajectory on a dense grid, the
near pairs against a brute-force comparison of every pair's boxes window by window, and against
every pair's exact minimum distance (frpqp.plan.certificate.pair_minima).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import frpqp
from frpqp.instances import random_transition
from frpqp.plan import culling
from frpqp.plan.certificate import certify as certify_every_pair
from frpqp.plan.certificate import pair_minima
from frpqp.plan.culling import ALL_PAIRS, all_pairs, near_pairs, near_pairs_of, swept_boxes
from frpqp.plan.variables import Variables
from frpqp.trajectory import Trajectory


def _random_trajectory(rng, n, K, dim=3):
    p0, pT = rng.uniform(0, 6, size=(2, n, dim))
    return Trajectory(frpqp.Problem(p0, pT, T=10.0, eps=1e-9, K=K), rng.normal(scale=0.1, size=(n, dim, K + 1)))


def _brute_force_near(lower, upper, radius):
    """Every pair, every window: the distance between two boxes, below radius somewhere."""
    gap = np.maximum(np.maximum(lower[:, None] - upper[None, :], lower[None, :] - upper[:, None]), 0.0)  # (N, N, W, D)
    close = (np.sqrt((gap**2).sum(axis=-1)) < radius).any(axis=-1)
    i, j = np.nonzero(np.triu(close, 1))
    return {(int(a), int(b)) for a, b in zip(i, j, strict=True)}


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    n=st.integers(2, 40),
    K=st.integers(4, 8),
    radius=st.floats(0.05, 3.0),
    windows=st.integers(1, 24),
)
def test_culling_is_conservative(seed, n, K, radius, windows):
    """Every pair that comes within the radius (exact minimum) is among the near pairs."""
    rng = np.random.default_rng(seed)
    p0, pT = rng.uniform(0, 6, size=(2, n, 3))
    traj = Trajectory(frpqp.Problem(p0, pT, T=10.0, eps=1e-9, K=K), rng.normal(scale=0.1, size=(n, 3, K + 1)))
    lo, hi = swept_boxes(traj.series[0], windows)
    t = np.linspace(0, 10, 401)
    w = np.minimum((t / 10 * windows).astype(int), windows - 1)
    p = traj.position(t)
    assert np.all(p >= lo[:, w].transpose(1, 0, 2) - 1e-9) and np.all(p <= hi[:, w].transpose(1, 0, 2) + 1e-9)
    near = {tuple(x) for x in near_pairs(lo, hi, radius)}
    iu, ju = np.triu_indices(n, 1)
    dist, _, _ = pair_minima(traj.series[0], np.stack([iu, ju], 1))
    assert {(int(i), int(j)) for i, j, d in zip(iu, ju, dist, strict=True) if d < radius} <= near


def test_certificate_over_culled_pairs_equals_all_pairs():
    sol = frpqp.solve(*random_transition(80, 5.0, seed=3), T=10, eps=0.35, K=6, assign=True)
    cert = frpqp.certify(sol)  # culled pairs proven by their boxes
    full = certify_every_pair(sol, all_pairs(sol.n_vehicles))  # every one of the 3160 pairs, exactly
    assert cert.holds and full.holds
    assert cert.min_separation == pytest.approx(full.min_separation, rel=1e-12)
    assert cert.pair == full.pair


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("radius", [0.1, 0.7, 2.5])
def test_near_pairs_are_the_pairs_whose_boxes_come_near(seed, radius):
    """The k-d tree keeps exactly the pairs a brute-force comparison of all boxes keeps."""
    rng = np.random.default_rng(seed)
    traj = _random_trajectory(rng, 60, 6)
    lower, upper = swept_boxes(traj.series[0], 8)
    got = near_pairs(lower, upper, radius)
    assert got.dtype == np.int64 and np.all(got[:, 0] < got[:, 1])
    assert np.array_equal(got, np.unique(got, axis=0))  # sorted, no repeats
    assert {tuple(map(int, p)) for p in got} == _brute_force_near(lower, upper, radius)


def test_more_windows_give_tighter_boxes():
    """A window's box lies within the box of the window that contains it (Bernstein subdivision)."""
    traj = _random_trajectory(np.random.default_rng(7), 5, 5)
    lo4, hi4 = swept_boxes(traj.series[0], 4)
    lo8, hi8 = swept_boxes(traj.series[0], 8)
    parent = np.arange(8) // 2
    assert np.all(lo8 >= lo4[:, parent] - 1e-9) and np.all(hi8 <= hi4[:, parent] + 1e-9)
    assert np.sum(hi8 - lo8) < 2 * np.sum(hi4 - lo4)  # half the windows, less than twice the extent


def test_boxes_end_where_the_paths_are():
    """At a window's ends the path touches its box's control points: the box's corners hold p(t)."""
    traj = _random_trajectory(np.random.default_rng(3), 4, 4, dim=2)
    w = 5
    lower, upper = swept_boxes(traj.series[0], w)
    ends = traj.position(np.linspace(0, 10, w + 1))  # (w+1, N, D)
    for k in range(w):
        for p in (ends[k], ends[k + 1]):
            assert np.all(lower[:, k] <= p + 1e-9) and np.all(p <= upper[:, k] + 1e-9)
    # A straight rest-to-rest path (monotone along its chord) fills its one box exactly.
    problem = frpqp.Problem(np.zeros((1, 2)), np.ones((1, 2)), T=1.0, eps=1.0, K=4)
    line = Trajectory(problem, Variables(problem).c_part)
    lo, hi = swept_boxes(line.series[0], 1)
    assert lo[0, 0] == pytest.approx([0, 0], abs=1e-12) and hi[0, 0] == pytest.approx([1, 1], abs=1e-12)


def test_all_pairs():
    pairs = all_pairs(7)
    assert pairs.shape == (21, 2) and pairs.dtype == np.int64 and not pairs.flags.writeable
    assert {tuple(p) for p in pairs.tolist()} == {(i, j) for i in range(7) for j in range(i + 1, 7)}
    assert all_pairs(7) is pairs  # cached
    assert all_pairs(1).shape == (0, 2)


def test_near_pairs_of_takes_every_pair_of_a_small_group_and_culls_a_large_one(monkeypatch):
    traj = _random_trajectory(np.random.default_rng(1), 40, 5)
    assert np.array_equal(near_pairs_of(traj.series[0], 0.5), all_pairs(40))  # 780 pairs <= ALL_PAIRS
    assert 40 * 39 // 2 <= ALL_PAIRS
    monkeypatch.setattr(culling, "ALL_PAIRS", 100)
    lower, upper = swept_boxes(traj.series[0])
    assert np.array_equal(near_pairs_of(traj.series[0], 0.5), near_pairs(lower, upper, 0.5))


def test_fewer_than_two_vehicles_have_no_pairs():
    lower = upper = np.zeros((1, 4, 3))
    assert near_pairs(lower, upper, 1.0).shape == (0, 2)
    far = np.stack([np.zeros((4, 3)), np.full((4, 3), 10.0)])
    assert near_pairs(far, far, 1.0).shape == (0, 2)
