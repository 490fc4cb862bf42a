"""frpqp/plan/refine.py: the loop's rows follow an iterate's dips and grow where it breaks a bound."""

import numpy as np

from frpqp.plan.certificate import check_all
from frpqp.plan.refine import follow_dips, refine, settle
from frpqp.plan.rows import DIPS, Rows

PAIRS = np.array([[0, 1], [0, 2], [1, 2]])


def _rows(pieces, pairs):
    rows = Rows(pieces.var, pieces.grid, pairs)
    rows.build()
    return rows


def test_follow_dips_moves_the_rows_of_the_pairs_given_and_keeps_the_others(pieces):
    rows = _rows(pieces, PAIRS[:2])  # pair (1, 2) has no rows
    previous = np.full((2, rows.n_moving), 0.5)
    dips = np.array([[0.2, 0.7], [0.4, 0.9]])[:, :DIPS]
    out = follow_dips(rows, PAIRS[[1, 2]], dips, previous)
    assert out.shape == (2, rows.n_moving)
    np.testing.assert_array_equal(out[0], previous[0])  # (0, 1): not given, kept
    want = (dips[0][:, None] + np.asarray(rows.spread)).ravel()
    np.testing.assert_array_equal(out[1], want)  # (0, 2): at each dip and the spread around it
    np.testing.assert_array_equal(previous, 0.5)  # the previous times are not written to


def test_settle_adds_a_row_at_each_dip_of_each_constrained_pair_below_eps(pieces):
    z = np.zeros(pieces.var.shape)  # the straight paths meet near the middle
    screen = pieces.grid.screen(z, PAIRS, DIPS)
    eps = pieces.problem.eps
    assert np.all(screen.pair_min < eps)
    rows = _rows(pieces, PAIRS[[2, 0]])  # (0, 2) has no rows
    added = settle(rows, PAIRS, screen, eps)
    owner = rows.index_of(PAIRS)
    want = {(owner[k], t) for k in (0, 2) for t in screen.dips[k]}  # at the dips (a repeated dip once)
    assert added == len(want) == rows.sep.owner.size
    assert set(zip(rows.sep.owner, rows.sep.s, strict=True)) == want
    assert settle(_rows(pieces, PAIRS), PAIRS, screen, 0.5 * screen.min_dist) == 0  # none below a smaller eps


def test_refine_constrains_a_violating_pair_and_adds_rows_at_its_worst_time_and_dips(pieces):
    z = np.zeros(pieces.var.shape)
    traj = pieces.trajectory(z)
    checks, cert = check_all(traj, n_local=DIPS)
    assert not cert.holds
    sep = checks.separation
    bad = sep.index[sep.value < pieces.problem.eps]
    rows = _rows(pieces, np.zeros((0, 2), dtype=int))
    added = refine(rows, pieces.problem, checks, traj)
    np.testing.assert_array_equal(rows.pairs, bad)  # the violating pairs are constrained
    assert added == len(bad) + rows.sep.owner.size  # the new pairs, then their static rows
    worst = sep.time[sep.value < pieces.problem.eps] / pieces.problem.T
    for k in range(len(bad)):  # a row at the pair's worst time, and more at its dips
        times = rows.sep.s[rows.sep.owner == k]
        assert times.size >= 1 and np.any(times == worst[k])
        assert np.all((times >= 0.0) & (times <= 1.0))


def test_refine_adds_nothing_where_every_bound_holds(pieces, make_pieces):
    from conftest import small_problem

    far = make_pieces(small_problem(eps=0.05))  # the same paths, an eps below their least distance (0.065)
    traj = far.trajectory(np.zeros(far.var.shape))
    checks, cert = check_all(traj, n_local=DIPS)
    assert cert.holds
    rows = _rows(far, PAIRS)
    assert refine(rows, far.problem, checks, traj) == 0 and rows.sep.owner.size == 0
