"""frpqp/plan/rows/regions.py: a region's rows keep the vehicle in its box (shrunk by the margin), axis by axis.

Checked against positions evaluated by frpqp.Trajectory.
"""

import numpy as np

import frpqp
from frpqp.plan.rows import MARGIN, Rows

LOWER, UPPER = np.array([-2.0, -3.0]), np.array([12.0, 4.0])


def test_region_rows_are_the_box(make_pieces):
    from conftest import small_problem

    pieces = make_pieces(small_problem(regions=[frpqp.Region(0, LOWER, UPPER)]))
    rows = Rows(pieces.var, pieces.grid, np.empty((0, 2), dtype=int))
    rows.add("reg", np.array([0]), np.array([0.37]))
    rows.build()
    Ax, l = rows.linearise(pieces.z_lin, np.empty((0, rows.n_moving)))
    reg = rows.regions
    G, D = reg.owner.size, 2
    part = slice(rows.shape[0] - G * D, rows.shape[0])
    y = (rows.matrix(Ax) @ pieces.x(rows))[part]
    p = pieces.trajectory(pieces.z).position(reg.s * pieces.problem.T)[:, 0]  # vehicle 0 at each row's time
    shrink = MARGIN * (UPPER - LOWER)
    # l <= A x <= u is lower + shrink <= p <= upper - shrink: A x - l = p - (lower + shrink).
    np.testing.assert_allclose(y - l[part], (p - (LOWER + shrink)).ravel(), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(rows.u[part] - y, ((UPPER - shrink) - p).ravel(), rtol=1e-9, atol=1e-9)
    veh, coef, lo, hi = rows.vehicle_rows
    assert np.all(veh == 0) and len(veh) == G * D
    np.testing.assert_allclose(coef @ pieces.z[0].ravel() - lo, y - l[part], rtol=1e-12, atol=1e-12)
