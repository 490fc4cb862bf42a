"""frpqp.instances: the point draw under the swarm protocol and the benchmarks' corpus."""

from __future__ import annotations

import numpy as np
import pytest

import frpqp.swarm
from frpqp import instances
from frpqp.errors import InputError
from frpqp.instances import random_points, random_transition


def _corpus_scatter_as_it_was(rng, n, d, side, gap):
    """benchmarks/corpus.py's own draw before it used random_points (kept here as the reference)."""
    out = np.empty((0, d))
    for _ in range(200):
        cand = rng.uniform(0.0, side, size=(4 * n, d))
        for c in cand:
            if out.shape[0] == 0 or np.min(np.sum((out - c) ** 2, axis=1)) >= gap * gap:
                out = np.vstack([out, c])
                if out.shape[0] == n:
                    return out
        side *= 1.1
    raise RuntimeError("scatter: could not place the points")


@pytest.mark.parametrize("seed, n, d, side, gap", [(0, 5, 2, 10.0, 1.0), (1, 30, 3, 4.0, 1.0), (2, 40, 2, 3.0, 1.0)])
def test_batches_that_widen_give_the_corpus_draw_bit_for_bit(seed, n, d, side, gap):
    # (2, 40, 2, 3.0, 1.0) is crowded: the box has to widen several times.
    a_rng, b_rng = np.random.default_rng(seed), np.random.default_rng(seed)
    got = random_points(a_rng, n, side, gap, dim=d, max_draws=800 * n, batch=4 * n, widen=1.1)
    want = _corpus_scatter_as_it_was(b_rng, n, d, side, gap)
    assert np.array_equal(got, want)
    assert a_rng.uniform() == b_rng.uniform()  # the generator is left where the old draw left it


def test_points_keep_their_distance_and_their_box():
    rng = np.random.default_rng(7)
    p = random_points(rng, 50, 5.0, 0.6)
    d = np.linalg.norm(p[:, None] - p[None], axis=-1)[np.triu_indices(50, 1)]
    assert p.shape == (50, 3) and d.min() >= 0.6 and p.min() >= 0 and p.max() <= 5.0


def test_a_full_cube_is_refused():
    with pytest.raises(InputError, match=r"density: only \d+ of 10 points at least 1.0 apart fit after 100 draws"):
        random_points(np.random.default_rng(0), 10, 1.0, 1.0, max_draws=100)


def test_the_old_module_name_is_the_same_code():
    for name in instances.__all__:
        assert getattr(frpqp.swarm, name) is getattr(instances, name)
    start, goal = random_transition(20, 5.0, seed=0)
    assert np.array_equal(start, frpqp.swarm.random_transition(20, 5.0, seed=0)[0])
