"""frpqp/plan/rows/limits.py: speed and acceleration bounds as polytopes (U y <= h limit) or exact cones.

Checked against velocities and accelerations evaluated by frpqp.Trajectory.
"""

import numpy as np

from frpqp.plan.rows import MARGIN, Rows, norm_directions

V_MAX, A_MAX = 2.0, 0.5


def _pieces(make_pieces):
    from conftest import small_problem

    return make_pieces(small_problem(v_max=V_MAX, a_max=A_MAX))


def _times(rows):
    return rows.limits.owner, rows.limits.s * rows.var.problem.T


def test_limit_polytopes_bound_the_norm(make_pieces):
    pieces = _pieces(make_pieces)
    rows = Rows(pieces.var, pieces.grid, np.empty((0, 2), dtype=int))
    Ax, _ = rows.linearise(pieces.z_lin, np.empty((0, rows.n_moving)))
    y = rows.matrix(Ax) @ pieces.x(rows)
    U, h = norm_directions(2)
    veh, t = _times(rows)
    L, nu = len(veh), len(U)
    start = rows.shape[0] - 2 * L * nu  # the limit rows close the stack (no regions here)
    traj = pieces.trajectory(pieces.z)
    r = np.arange(L)
    for k, (limit, value) in enumerate(((V_MAX, traj.velocity(t)[r, veh]), (A_MAX, traj.acceleration(t)[r, veh]))):
        part = slice(start + k * L * nu, start + (k + 1) * L * nu)
        # A x <= u is U y <= h limit: A x - u + h limit = U y, y evaluated by the trajectory.
        np.testing.assert_allclose(y[part] - rows.u[part] + h * limit, (value @ U.T).ravel(), rtol=1e-9, atol=1e-9)
    assert h < 1 and np.all(np.linalg.norm(U, axis=1) - 1 < 1e-12)


def test_limit_cones_hold_the_values(make_pieces):
    pieces = _pieces(make_pieces)
    rows = Rows(pieces.var, pieces.grid, np.empty((0, 2), dtype=int), use_soc=True)
    assert rows.soc is not None
    soc = rows.soc
    w = soc.b - soc.G @ pieces.x(rows)  # (limit, y) per cone
    veh, t = _times(rows)
    traj = pieces.trajectory(pieces.z)
    r = np.arange(len(veh))
    cones = w.reshape(-1, 3)
    np.testing.assert_allclose(cones[: len(veh), 0], V_MAX * (1 - MARGIN))  # the margin, as separation rows
    np.testing.assert_allclose(cones[: len(veh), 1:], traj.velocity(t)[r, veh], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(cones[len(veh) :, 0], A_MAX * (1 - MARGIN))
    np.testing.assert_allclose(cones[len(veh) :, 1:], traj.acceleration(t)[r, veh], rtol=1e-9, atol=1e-9)
    assert rows.limits.vehicle_rows() is None  # cones are for the central QP only


def test_limit_vehicle_rows_match_the_stacked_ones(make_pieces):
    pieces = _pieces(make_pieces)
    rows = Rows(pieces.var, pieces.grid, np.empty((0, 2), dtype=int))
    veh, coef, lo, hi = rows.vehicle_rows
    z = pieces.z.reshape(pieces.problem.n_vehicles, -1)
    per_vehicle = np.einsum("rk,rk->r", coef, z[veh])
    Ax, _ = rows.linearise(pieces.z_lin, np.empty((0, rows.n_moving)))
    stacked = (rows.matrix(Ax) @ pieces.x(rows))[rows.shape[0] - len(veh) :]
    np.testing.assert_allclose(per_vehicle, stacked, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(hi, rows.u[rows.shape[0] - len(veh) :])
    assert np.all(lo == -np.inf)
