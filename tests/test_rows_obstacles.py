"""frpqp/plan/rows/obstacles.py: each obstacle row is n̄ᵀ(p_i(t) - c) + slack >= r (1 + margin).

Checked against positions evaluated by frpqp.Trajectory: n̄ is the unit vector from the center to
the linearisation point's position (the obstacle lies off every path here, so no tie break).
"""

import numpy as np

import frpqp
from frpqp.plan.rows import MARGIN, Rows

CENTER, RADIUS = np.array([5.0, -6.0]), 2.0


def _pieces(make_pieces):
    from conftest import small_problem

    return make_pieces(small_problem(obstacles=[frpqp.Sphere(CENTER, RADIUS)]))


def test_obstacle_rows_are_the_linearised_half_spaces(make_pieces):
    pieces = _pieces(make_pieces)
    rows = Rows(pieces.var, pieces.grid, np.empty((0, 2), dtype=int))
    assert rows.add_obstacle_pairs(np.array([0, 2])) == 2  # vehicles 0 and 2 against obstacle 0 (M = 1)
    dips = pieces.rng.uniform(0.1, 0.9, size=(3, 2))
    rows.follow_obstacles(dips)
    rows.build()
    moving = np.empty((0, rows.n_moving))
    Ax, l = rows.linearise(pieces.z_lin, moving)
    slack = 0.25
    lo, hi = rows.n_sep, rows.n_sep + rows.n_obstacle_rows
    val = (rows.matrix(Ax) @ pieces.x(rows, slack))[lo:hi]
    obs = rows.obstacles
    q = np.concatenate([obs.owner, np.repeat(obs.pairs, rows.n_moving)])
    follow = (dips[:, :, None] + rows.spread).reshape(3, -1)[obs.pairs].ravel()
    times = np.concatenate([obs.s, np.clip(follow, *obs.s_range)])
    assert len(q) == rows.n_obstacle_rows == 2 * obs.samples.size + 2 * rows.n_moving
    T = pieces.problem.T
    r = np.arange(len(q))
    lin = pieces.trajectory(pieces.z_lin).position(times * T)[r, q] - CENTER
    now = pieces.trajectory(pieces.z).position(times * T)[r, q] - CENTER
    n = lin / np.linalg.norm(lin, axis=1, keepdims=True)
    expected = np.einsum("rd,rd->r", n, now)
    np.testing.assert_allclose(val - slack - l[lo:hi] + RADIUS * (1 + MARGIN), expected, rtol=1e-9, atol=1e-9)


def test_obstacle_pairs_each_have_a_slack_and_static_rows(make_pieces):
    pieces = _pieces(make_pieces)
    rows = Rows(pieces.var, pieces.grid, np.array([[0, 1]]))
    assert rows.add("obs", np.array([1]), np.array([0.5])) == 1 + 1  # the pair (with its samples), and the row
    assert rows.n_slacks == 2 and rows.add_obstacle_pairs(np.array([1])) == 0
    rows.build()
    veh, coef, lo = rows.obstacle_rows(pieces.z_lin)
    assert np.all(veh == 1) and coef.shape == (len(veh), pieces.problem.dim * pieces.var.basis.n_free)
