"""frpqp/plan/central.py: the central QP, solved in natural units, has the optimum of the QP in metres and joules."""

import numpy as np
import pytest
import scipy.sparse as sp

from frpqp.plan.central import CentralStep
from frpqp.plan.rows import Rows
from frpqp.qp import available_backends, make_backend

PAIRS = np.array([[0, 1], [0, 2], [1, 2]])


def _unscaled_optimum(pieces, rows, moving, rho):
    """The QP as the docstring writes it (z and slacks in metres, cost in joules), by Clarabel directly."""
    var, pr = pieces.var, pieces.problem
    n_s = rows.n_slacks
    P = sp.diags(np.concatenate([np.repeat(2.0 * pr.W.ravel(), var.basis.n_free), np.full(n_s, rho / pr.eps)]))
    q = np.concatenate([np.zeros(var.n_z), np.full(n_s, rho)])
    Ax, l = rows.linearise(pieces.z_lin, moving)
    qp = make_backend("clarabel", tol_gap_abs=1e-14, tol_gap_rel=1e-14, tol_feas=1e-12)
    qp.setup(sp.csc_matrix(P), q, rows.matrix(Ax), l, rows.u, rows.soc)
    res = qp.solve()
    assert res.ok
    return res.x[: var.n_z].reshape(var.shape)


@pytest.mark.parametrize("backend", [b for b in ("daqp", "clarabel", "osqp") if b in available_backends()])
@pytest.mark.parametrize("scale", [1.0, 1e-3])
def test_the_scaled_qp_has_the_optimum_of_the_qp_in_metres(make_pieces, backend, scale):
    from conftest import small_problem

    base = small_problem()
    pieces = make_pieces(
        small_problem(initial=base.initial.p * scale, final=base.final.p * scale, eps=base.eps * scale, T=20.0)
    )
    pieces.z_lin *= scale  # an iterate of the scaled problem's size
    rows = Rows(pieces.var, pieces.grid, PAIRS)
    moving = np.full((len(rows.pairs), rows.n_moving), 0.5) + np.linspace(-0.3, 0.3, rows.n_moving)
    rho = 10.0 * pieces.var.cost_const / pieces.problem.eps
    step = CentralStep(pieces.var, (backend,))
    step.reset(rows)
    z, slack = step.solve(rows, pieces.z_lin, moving, rho)
    expected = _unscaled_optimum(pieces, rows, moving, rho)
    # Tolerances relative to the problem's own size: the z-step that moves a vehicle by eps.
    tol = (1e-4 if backend == "osqp" else 1e-6) * pieces.var.z_scale
    np.testing.assert_allclose(z, expected, atol=tol)
    assert slack >= 0


def test_z_scale_moves_a_vehicle_by_eps(pieces):
    var = pieces.var
    m = pieces.problem.n_samples
    X = var.basis.position_features((np.arange(m) + 1.0) / (m + 1.0))
    assert np.abs(X @ var.psi_feat * var.z_scale).max() == pytest.approx(pieces.problem.eps)


def test_a_step_keeps_its_backend_between_values_and_sets_it_up_anew_for_a_pattern(pieces, monkeypatch):
    rows = Rows(pieces.var, pieces.grid, PAIRS)
    moving = np.full((len(rows.pairs), rows.n_moving), 0.5)
    step = CentralStep(pieces.var, ("clarabel",))
    calls = []
    real = step.chain.setup
    monkeypatch.setattr(step.chain, "setup", lambda *a: (calls.append(1), real(*a)))
    step.reset(rows)
    step.solve(rows, pieces.z_lin, moving, 1.0)
    step.solve(rows, pieces.z, moving, 1.0)  # values only
    assert len(calls) == 1
    rows.add("sep", np.array([0]), np.array([0.4]))
    rows.build()
    step.reset(rows)
    step.solve(rows, pieces.z, moving, 1.0)
    assert len(calls) == 2 and step.name == "clarabel"
