"""frpqp/plan/rows/__init__.py and base.py: the kinds stacked on one pattern, each row's natural size."""

import numpy as np
import pytest

import frpqp
from frpqp.plan.rows import Block, LimitRows, ObstacleRows, RegionRows, RowKind, Rows, SeparationRows

PAIRS = np.array([[0, 1], [0, 2], [1, 2]])


def _full(make_pieces):
    from conftest import small_problem

    problem = small_problem(
        v_max=3.0, regions=[frpqp.Region(1, [-5.0, -5.0], [15.0, 6.0])], obstacles=[frpqp.Sphere([5.0, -6.0], 1.0)]
    )
    pieces = make_pieces(problem)
    rows = Rows(pieces.var, pieces.grid, PAIRS)
    rows.add_obstacle_pairs(np.array([0, 1, 2]))
    rows.build()
    return pieces, rows


def test_the_kinds_stack_in_order_with_their_sizes(make_pieces):
    pieces, rows = _full(make_pieces)
    kinds = rows.kinds
    assert isinstance(kinds["sep"], SeparationRows) and isinstance(kinds["obs"], ObstacleRows)
    assert isinstance(kinds["lim"], LimitRows) and isinstance(kinds["reg"], RegionRows)
    assert all(isinstance(k, RowKind) for k in kinds.values())
    eps = pieces.problem.eps
    n_lim = rows.limits.owner.size * 16  # 2-D polytope: 16 directions
    n = rows.shape[0]
    assert rows.row_scale.shape == (n,) and len(rows.l) == len(rows.u) == n
    start_lim = rows.n_sep + rows.n_obstacle_rows + rows.n_slacks
    np.testing.assert_array_equal(rows.row_scale[start_lim : start_lim + n_lim], 3.0)  # speed rows: v_max
    np.testing.assert_array_equal(rows.row_scale[:start_lim], eps)  # lengths
    np.testing.assert_array_equal(rows.row_scale[start_lim + n_lim :], eps)  # regions
    A = rows.matrix(rows.linearise(pieces.z_lin, np.full((3, rows.n_moving), 0.5))[0])
    assert A.shape == rows.shape and A.nnz == len(rows.indices)


def test_unknown_kind_and_empty_block():
    assert Block.empty().n_rows == 0
    with pytest.raises(NotImplementedError):
        RegionRows.values(object.__new__(RegionRows), np.zeros(1))  # constant rows have no iterate values


def test_vehicle_rows_gather_limits_and_regions(make_pieces):
    pieces, rows = _full(make_pieces)
    veh, coef, lo, hi = rows.vehicle_rows
    lim, reg = rows.limits.vehicle_rows(), rows.regions.vehicle_rows()
    assert len(veh) == len(lim.vehicle) + len(reg.vehicle)
    np.testing.assert_array_equal(veh, np.concatenate([lim.vehicle, reg.vehicle]))
    assert coef.shape == (len(veh), pieces.problem.dim * pieces.var.basis.n_free)
