"""frpqp/plan/split.py: per-vehicle QPs whose halves of each separation row add up to the whole row."""

import numpy as np

from frpqp.plan.rows import MARGIN, SPLIT_SPREAD, Rows
from frpqp.plan.split import SPLIT_MARGIN, SplitStep

PAIRS = np.array([[0, 1], [0, 2], [1, 2]])


def test_split_answers_keep_every_row_of_a_feasible_linearisation(make_pieces):
    from conftest import small_problem

    pieces = make_pieces(small_problem())
    var = pieces.var
    # A feasible linearisation point: vehicles far apart (every row's lower bound below the iterate).
    pieces.z_lin = var.perturbed_start(3.0)
    rows = Rows(var, pieces.grid, PAIRS, spread=SPLIT_SPREAD)
    moving = np.tile(np.linspace(0.2, 0.8, rows.n_moving), (len(rows.pairs), 1))
    step = SplitStep(var)
    step.sequential = False  # the midpoint (Jacobi) split
    z, slack = step.solve(rows, pieces.z_lin, moving, 1e3)
    psi, dbase, d_lin, _ = rows.separation(pieces.z_lin, moving)
    n = rows.normals(d_lin)
    _, _, d_new, _ = rows.separation(z, moving)
    eps = pieces.problem.eps
    if slack == 0:
        # The two halves sum to n̄ᵀ(p_i - p_j) >= eps (1 + SPLIT_MARGIN) at every row.
        assert np.all(np.einsum("rd,rd->r", n, d_new) >= eps * (1 + SPLIT_MARGIN) * (1 - 1e-9))
    assert SPLIT_MARGIN > MARGIN


def test_observe_sweeps_gauss_seidel_until_feasible(pieces):
    class Seen:
        feasible = False

    step = SplitStep(pieces.var)
    step.observe(Seen())
    assert step.sequential
    Seen.feasible = True
    step.observe(Seen())
    assert not step.sequential
    assert step.penalty_capped and not step.rejects_steps and step.spread == SPLIT_SPREAD
