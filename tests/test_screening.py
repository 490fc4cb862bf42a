"""frpqp/plan/screening.py: the grid screen's dips, and the QP backends' cheap CSC copies."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from frpqp import paper
from frpqp.plan.screening import Grid
from frpqp.plan.variables import Variables as _SCP
from frpqp.qp.base import _copy_csc, csc_with_values, diagonal_csc, upper_triangle


def _grid(n: int = 101) -> Grid:
    problem = paper.problem("line", "diamond")
    scp = _SCP(problem)
    return Grid(problem, scp.basis, scp.c_part, n)


def test_dips_refine_a_parabola_exactly_and_count_end_points():
    g = _grid()
    s = g.s
    dist = np.stack(
        [
            1.0 + (s - 0.30371) ** 2,  # one interior dip, off the grid points
            2.0 + (s - 0.2) ** 2 * (s - 0.8) ** 2,  # two dips
            5.0 - s,  # falling: the end point is its minimum
        ]
    )
    dips = g._dips(np.pad(dist, ((0, 0), (1, 1)), mode="edge"), 2)  # rows edge-padded, as the screen keeps them
    np.testing.assert_allclose(dips[0], 0.30371, atol=1e-12)  # the parabola through 3 points is exact
    assert np.all(np.abs(np.sort(dips[1]) - [0.2, 0.8]) < 0.25 * g.h)
    np.testing.assert_allclose(dips[2], 1.0)  # repeated: only one minimum


def test_screen_reports_separation_and_region_excess():
    g = _grid()
    problem = g.problem
    z = np.zeros((problem.n_vehicles, problem.dim, problem.K - 3))
    pairs = np.array([[i, j] for i in range(4) for j in range(i + 1, 4)])
    screen = g.screen(z, pairs, 2)
    pos = g.positions(z)
    dist = np.linalg.norm(pos[pairs[:, 0]] - pos[pairs[:, 1]], axis=-1)
    np.testing.assert_allclose(screen.pair_min, dist.min(axis=1))
    assert screen.feasible == (dist.min() >= problem.eps and not screen.over)


def test_the_distances_least_is_the_screens_least_distance():
    """Grid.distances(...).least (a candidate's check before its certificate) is the screen's min_dist, exactly."""
    g = _grid()
    problem = g.problem
    rng = np.random.default_rng(4)
    pairs = np.array([[0, 1], [0, 2], [1, 3], [2, 3]])
    for _ in range(5):
        z = rng.normal(0.0, 50.0, (problem.n_vehicles, problem.dim, problem.K - 3))
        least = g.distances(z, pairs).least
        assert least == g.screen(z, pairs, 2).min_dist
        assert least == np.min(np.linalg.norm(g.positions(z)[pairs[:, 0]] - g.positions(z)[pairs[:, 1]], axis=-1))
    assert g.distances(z, pairs[:0]).least == np.inf


def test_a_screen_takes_the_distances_of_its_check_only_while_they_are_current():
    g = _grid()
    problem = g.problem
    rng = np.random.default_rng(5)
    pairs = np.array([[0, 1], [0, 2], [1, 3], [2, 3]])
    z, other = (rng.normal(0.0, 50.0, (problem.n_vehicles, problem.dim, problem.K - 3)) for _ in range(2))
    fields = ("min_dist", "pair_min", "dips", "feasible")
    plain = g.screen(z, pairs, 2)
    known = g.distances(z, pairs)
    assert known.least == plain.min_dist
    taken = g.screen(z, pairs, 2, known)
    for f in fields:
        np.testing.assert_array_equal(getattr(taken, f), getattr(plain, f))
    g.distances(other, pairs)  # the buffer is overwritten: the known distances are stale, computed again
    again = g.screen(z, pairs, 2, known)
    for f in fields:
        np.testing.assert_array_equal(getattr(again, f), getattr(plain, f))
    assert g.screen(other, pairs, 2, g.distances(z, pairs)).min_dist == g.distances(other, pairs).least  # another z


def test_csc_copy_is_independent_and_upper_triangle_of_a_diagonal_is_itself():
    A = sp.random(30, 8, density=0.3, format="csc", random_state=1)
    B = _copy_csc(A)
    B.data[:] = 0.0
    B.indices[:] = 0
    assert A.data.any() and (A.toarray() != 0).any()
    P = sp.diags(np.arange(1.0, 6.0), format="csc")
    assert upper_triangle(P) is P
    Q = sp.csc_matrix(np.array([[2.0, 1.0], [1.0, 3.0]]))
    np.testing.assert_array_equal(upper_triangle(Q).toarray(), [[2.0, 1.0], [0.0, 3.0]])


def test_csc_from_a_validated_pattern():
    A = sp.random(30, 8, density=0.3, format="csc", random_state=2)
    vals = np.arange(1.0, A.nnz + 1.0)
    B = csc_with_values(A, vals)
    np.testing.assert_array_equal(B.toarray(), sp.csc_matrix((vals, A.indices, A.indptr), shape=A.shape).toarray())
    assert B.indices is A.indices and B.data is vals and A.data is not vals  # pattern shared, values not
    with pytest.raises(ValueError, match="values for the pattern"):
        csc_with_values(A, vals[:-1])
    D = diagonal_csc(np.array([1.0, 0.0, 3.0]))  # explicit zeros kept: the pattern stays fixed
    assert D.nnz == 3 and np.array_equal(D.toarray(), np.diag([1.0, 0.0, 3.0]))
    with pytest.raises(ValueError):  # the cached pattern cannot be changed through a matrix made from it
        D.indices[0] = 1


def test_backend_lookup_remembers_found_modules_only(monkeypatch):
    import importlib.util

    from frpqp import qp

    calls = []
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name: calls.append(name) or real(name))
    monkeypatch.setattr(qp, "_FOUND", set())
    assert qp._installed("json") and qp._installed("json")  # imported already: no search at all
    assert not qp._installed("no_such_module_frpqp") and not qp._installed("no_such_module_frpqp")
    assert calls == ["no_such_module_frpqp"] * 2  # a missing one is searched again (it may be installed later)


def test_osqp_algebra_is_osqps_own_default():
    osqp = pytest.importorskip("osqp")
    from osqp.interface import default_algebra

    from frpqp.qp.osqp_ import _default_algebra

    assert _default_algebra(osqp) == default_algebra()


def test_screen_distances_and_dips_match_a_plain_computation_across_chunks(monkeypatch):
    import frpqp.plan.screening as screening

    monkeypatch.setattr(screening, "_CHUNK", 4)  # several chunks of pairs, the last one short
    g = _grid()
    problem = g.problem
    z = np.random.default_rng(3).normal(size=(problem.n_vehicles, problem.dim, problem.K - 3))
    pairs = np.array([[i, j] for i in range(4) for j in range(i + 1, 4)])  # 6 pairs: chunks of 4 and 2
    screen = g.screen(z, pairs, 2)
    pos = g.positions(z)
    dist = np.linalg.norm(pos[pairs[:, 0]] - pos[pairs[:, 1]], axis=-1)  # (P, G)
    np.testing.assert_allclose(screen.pair_min, dist.min(axis=1), rtol=1e-13)
    for p in range(len(pairs)):  # each dip is a local minimum of its row, the lowest one among them
        d = dist[p]
        is_min = np.r_[d[0] <= d[1], (d[1:-1] <= d[:-2]) & (d[1:-1] <= d[2:]), d[-1] <= d[-2]]
        at = np.flatnonzero(is_min)
        lowest = at[np.argsort(d[at], kind="stable")][:2]
        assert np.all(np.abs(screen.dips[p, : len(lowest)] - g.s[lowest]) <= 0.5 * g.h + 1e-12)
    again = g.screen(z, pairs[:3], 2)  # the reused buffers give the same answer for fewer pairs
    np.testing.assert_array_equal(again.pair_min, screen.pair_min[:3])
