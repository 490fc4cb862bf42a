"""frpqp/plan/consensus.py: its fixed point is the central QP's optimum, and its sweep keeps every row."""

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from frpqp.plan import consensus, scp
from frpqp.plan.central import CentralStep
from frpqp.plan.consensus import ConsensusStep, slack_prox
from frpqp.plan.rows import DIPS, MARGIN, Rows
from frpqp.plan.scp import SCPOptions, run_scp
from frpqp.plan.screening import Grid
from frpqp.plan.variables import Variables
from frpqp.qp.batched import solve_each, solve_rows
from frpqp.swarm import protocol_problem


def _first_qp(n=14, seed=3):
    """The first linearised QP of a protocol instance: the rows the SCP loop would start with."""
    problem = protocol_problem(n, 5.0, seed)
    var = Variables(problem)
    grid = Grid(problem, var.basis, var.c_part, 4 * (problem.n_samples + 1) + 1)
    z = np.zeros(var.shape)
    iu, ju = np.triu_indices(n, 1)
    pairs = np.stack([iu, ju], axis=1).astype(np.int64)
    screen = grid.screen(z, pairs, DIPS)
    near = pairs[screen.pair_min < 1.5 * problem.eps]
    rows = Rows(var, grid, near)
    idx = rows.index_of(pairs)
    ok = idx >= 0
    moving = np.full((len(rows.pairs), rows.n_moving), 0.5)
    moving[idx[ok]] = (screen.dips[ok][:, :, None] + rows.spread).reshape(-1, rows.n_moving)
    rho = 10.0 * var.cost_const / problem.eps * max(1.0, problem.n_samples / 4)
    return problem, var, rows, z, moving, rho


def _row_short(rows, z, moving, z_lin):
    """How far every separation row falls short at z (positive: broken), the slacks left out."""
    Ax, l = rows.linearise(z_lin, moving)
    x = np.concatenate([z.ravel(), np.zeros(rows.n_slacks)])
    return (l - rows.matrix(Ax) @ x)[: rows.n_sep]


def test_fixed_point_is_the_central_optimum():
    problem, var, rows, z_lin, moving, rho = _first_qp()
    z_c, s_c = CentralStep(var, "daqp").solve(rows, z_lin, moving, rho)
    assert s_c < 1e-9  # a consistent linearisation: the comparison is about the rows, not the penalty
    assert _row_short(rows, z_c, moving, z_lin).max() < 1e-9
    assert (_row_short(rows, z_c, moving, z_lin) > -1e-9).sum() >= 3  # rows are active: not the trivial optimum
    step = ConsensusStep(var, max_iter=20000, tol=1e-11, margin=MARGIN)
    z, slack = step.solve(rows, z_lin, moving, rho)
    j_c, j = var.cost(z_c), var.cost(z)
    assert abs(j - j_c) <= 1e-6 * j_c
    assert np.abs(z - z_c).max() <= 1e-5 * max(np.abs(z_c).max(), 1.0)
    assert slack == 0.0 and _row_short(rows, z, moving, z_lin).max() <= 0.5 * MARGIN * problem.eps
    # The ADMM point itself was already there: the sweep did not have to move it.
    assert np.abs(step.admm_point - z_c).max() <= 1e-5 * max(np.abs(z_c).max(), 1.0)
    assert step.admm_rows[-1][-1] < rows.n_sep  # with rows left out of the ADMM (far from their bound)


def test_rows_the_admm_point_breaks_join(monkeypatch):
    """No row in the first ADMM run: the rows its point breaks join, and the fixed point is still central."""
    import frpqp.plan.consensus as consensus

    monkeypatch.setattr(consensus, "_NEAR", -np.inf)
    problem, var, rows, z_lin, moving, rho = _first_qp()
    z_c, _ = CentralStep(var, "daqp").solve(rows, z_lin, moving, rho)
    step = ConsensusStep(var, max_iter=20000, tol=1e-11, margin=MARGIN)
    z, slack = step.solve(rows, z_lin, moving, rho)
    runs = step.admm_rows[-1]
    assert runs[0] == 0 and len(runs) >= 2 and runs[-1] < rows.n_sep, runs
    assert abs(var.cost(z) - var.cost(z_c)) <= 1e-6 * var.cost(z_c)
    assert np.abs(step.admm_point - z_c).max() <= 1e-5 * max(np.abs(z_c).max(), 1.0)
    assert slack == 0.0 and _row_short(rows, z, moving, z_lin).max() <= 0.5 * MARGIN * problem.eps


def test_unconverged_admm_still_keeps_every_row():
    problem, var, rows, z_lin, moving, rho = _first_qp()
    step = ConsensusStep(var, max_iter=3, tol=1e-12, margin=MARGIN)
    z, slack = step.solve(rows, z_lin, moving, rho)
    assert step.iterations == [3]
    # The ADMM point breaks rows (the test could fail), within the reach of the sweep ...
    short = _row_short(rows, step.admm_point, moving, z_lin).max()
    assert 1e-3 * problem.eps < short <= consensus._SWEEP_FROM * problem.eps
    # ... the sweep restores every one of them.
    assert slack == 0.0
    assert _row_short(rows, z, moving, z_lin).max() <= 0.5 * MARGIN * problem.eps
    z_c, _ = CentralStep(var, "daqp").solve(rows, z_lin, moving, rho)
    assert var.cost(z) >= var.cost(z_c) * (1.0 - 1e-9)  # feasible for the central QP: not below its optimum


def test_an_admm_point_far_from_its_rows_is_the_iterate(monkeypatch):
    """Beyond the sweep's reach the ADMM point itself is returned, its shortfall the slack."""
    monkeypatch.setattr(consensus, "_SWEEP_FROM", 1e-4)
    problem, var, rows, z_lin, moving, rho = _first_qp()
    step = ConsensusStep(var, max_iter=3, tol=1e-12, margin=MARGIN)
    z, slack = step.solve(rows, z_lin, moving, rho)
    short = _row_short(rows, step.admm_point, moving, z_lin).max()
    assert short > 1e-3 * problem.eps  # farther than the (patched) reach
    assert np.array_equal(z, step.admm_point)
    assert slack == pytest.approx(short - MARGIN * problem.eps, rel=1e-9)
    assert not step.sweeping and not step.polishing


def test_polishing_after_the_admm_points_settle(monkeypatch):
    """ADMM points as iterates until their cost settles; then one sweep, and split sweeps without ADMM after."""
    problem, var, rows, z_lin, moving, rho = _first_qp()
    step = ConsensusStep(var, max_iter=3, tol=1e-12, margin=MARGIN)
    monkeypatch.setattr(consensus, "_SWEEP_FROM", 1e-4)
    z1, _ = step.solve(rows, z_lin, moving, rho)  # far: the ADMM point, and no sweeps from now on
    monkeypatch.setattr(consensus, "_SWEEP_FROM", 0.1)
    monkeypatch.setattr(consensus, "_POLISH", 1e-12)  # the cost never settles so tightly in 3 iterations
    z2, slack2 = step.solve(rows, z_lin, moving, rho)
    assert np.array_equal(z2, step.admm_point) and slack2 > 0 and not step.polishing  # within reach, not swept
    monkeypatch.setattr(consensus, "_POLISH", 1.0)
    z3, _ = step.solve(rows, z_lin, moving, rho)  # settled: the next ADMM point is the one to polish from
    assert np.array_equal(z3, step.admm_point) and not step.polishing
    z3, slack3 = step.solve(rows, z_lin, moving, rho)
    assert step.iterations[-1] == 3 * consensus._FINAL  # given more iterations
    assert step.polishing and slack3 == 0.0 and not np.array_equal(z3, step.admm_point)  # swept
    assert _row_short(rows, z3, moving, z_lin).max() <= MARGIN * problem.eps
    its = len(step.iterations)
    z4, slack4 = step.solve(rows, z3, moving, rho)  # polishing: a split sweep at the point, no ADMM
    assert len(step.iterations) == its and slack4 == 0.0
    assert _row_short(rows, z4, moving, z3).max() <= MARGIN * problem.eps
    assert var.cost(z4) <= var.cost(z3) * (1.0 + 1e-9)  # a point that keeps its rows is kept (or improved)


@pytest.mark.parametrize("share", [None, 100.0])
def test_polishing_by_a_share_of_max_iter(monkeypatch, share):
    """ADMM points whose cost never settles still polish by a share of ``max_iter``, and the attempt certifies.

    Without the guard (a share beyond max_iter) the consensus attempt ends with nothing certified and
    the policy fails over to the central step.
    """
    steps = []
    init = ConsensusStep.__init__

    def unswept(self, *args, **kwargs):  # as after an ADMM point beyond reach: ADMM points are the iterates
        init(self, *args, **kwargs)
        self.sweeping = False
        steps.append(self)

    monkeypatch.setattr(ConsensusStep, "__init__", unswept)
    monkeypatch.setattr(consensus, "_POLISH", -1.0)  # the cost never settles
    if share is not None:
        monkeypatch.setattr(scp, "_POLISH_SHARE", share)
    problem = protocol_problem(14, 5.0, seed=3)
    sol = run_scp(problem, SCPOptions(method="consensus", max_iter=15))
    assert sol.certificate.holds
    if share is None:
        assert steps[0].polish_by == round(scp._POLISH_SHARE * 15) < 15
        assert sol.backend == "consensus" and steps[0].polishing
        assert len(steps[0].iterations) == steps[0].polish_by + 1  # the guard's QP, then the final ADMM point
        assert steps[0].iterations[-1] > steps[0].max_iter  # the final ADMM point: beyond one QP's budget
        p = sol.position(np.linspace(0, problem.T, 2001))
        iu, ju = np.triu_indices(14, 1)
        assert np.linalg.norm(p[:, iu] - p[:, ju], axis=-1).min() >= problem.eps - 1e-12
    else:
        assert steps[0].polish_by > 15
        assert sol.backend != "consensus" and not steps[0].polishing


def test_duals_carry_over_by_row_identity():
    problem, var, rows, z_lin, moving, rho = _first_qp()
    step = ConsensusStep(var, max_iter=5000, tol=1e-7, margin=MARGIN)
    step.solve(rows, z_lin, moving, rho)
    cold = step.iterations[-1]
    step.solve(rows, z_lin, moving, rho)  # the same QP again, warm: far fewer iterations
    assert step.iterations[-1] < cold / 2, step.iterations


def test_slack_prox_is_the_minimiser():
    rng = np.random.default_rng(4)
    n_owners = 30
    owner = rng.integers(0, n_owners, 200)
    e = rng.normal(0.0, 1.0, 200)
    price, quad, beta = 0.7, 0.3, 2.0
    s = slack_prox(e, owner, n_owners, price, quad, beta)
    assert (s > 0).sum() >= 5 and (s == 0).sum() >= 1  # both cases occur
    for k in range(n_owners):
        ek = e[owner == k]

        def phi(t, ek=ek):
            return price * t + 0.5 * quad * t * t + 0.25 * beta * np.sum(np.maximum(ek - t, 0.0) ** 2)

        best = minimize_scalar(phi, bounds=(0.0, 10.0), method="bounded", options={"xatol": 1e-12})
        assert phi(s[k]) <= phi(best.x) + 1e-10
        assert s[k] == pytest.approx(max(best.x, 0.0), abs=1e-5)


def test_batched_qps_match_another_solver():
    import clarabel  # another solver, through its own interface
    import scipy.sparse as sp

    rng = np.random.default_rng(1)
    nb, m, n = 12, 25, 6
    L = rng.normal(size=(nb, n, n))
    H = L @ np.swapaxes(L, 1, 2) + np.eye(n)
    f = rng.normal(size=(nb, n))
    A = rng.normal(size=(nb, m, n))
    c = np.einsum("bmn,bn->bm", A, rng.normal(size=(nb, n))) - rng.uniform(0.0, 1.0, (nb, m))
    A[:, -3:], c[:, -3:] = 0.0, -1.0  # padded rows
    x, ok = solve_each(H, f, A, c)
    assert ok.all()
    for k in range(nb):
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = 1e-11
        sol = clarabel.DefaultSolver(
            sp.csc_matrix(np.triu(H[k])), f[k], sp.csc_matrix(-A[k]), -c[k], [clarabel.NonnegativeConeT(m)], settings
        )
        ref = np.array(sol.solve().x)
        assert np.abs(x[k] - ref).max() <= 1e-6 * (1.0 + np.abs(ref).max())


def test_stacked_rows_match_another_solver():
    """solve_rows on problems of very different row counts (none at all too) against Clarabel."""
    import clarabel  # another solver, through its own interface
    import scipy.sparse as sp

    rng = np.random.default_rng(2)
    nb, n = 9, 5
    counts = np.array([0, 1, 3, 40, 7, 2, 60, 5, 11])
    start = np.concatenate([[0], np.cumsum(counts)])
    L = rng.normal(size=(nb, n, n))
    H = L @ np.swapaxes(L, 1, 2) + np.eye(n)
    f = rng.normal(size=(nb, n))
    A = rng.normal(size=(start[-1], n))
    inside = np.repeat(rng.normal(size=(nb, n)), counts, axis=0)  # a point each problem's rows keep
    c = np.einsum("mn,mn->m", A, inside) - rng.uniform(0.0, 1.0, start[-1])
    x, ok = solve_rows(H, f, A, c, start)
    assert ok.all()
    for k in range(nb):
        Ak, ck = A[start[k] : start[k + 1]], c[start[k] : start[k + 1]]
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = 1e-11
        cones = [clarabel.NonnegativeConeT(len(ck))] if len(ck) else []
        sol = clarabel.DefaultSolver(
            sp.csc_matrix(np.triu(H[k])), f[k], sp.csc_matrix(-Ak.reshape(-1, n)), -ck, cones, settings
        )
        ref = np.array(sol.solve().x)
        assert np.abs(x[k] - ref).max() <= 1e-6 * (1.0 + np.abs(ref).max())
        assert (Ak @ x[k] >= ck - 1e-8).all()
    padded = np.zeros((nb, counts.max(), n))
    cp = np.full((nb, counts.max()), -1.0)
    for k in range(nb):  # the same batch padded: solve_each agrees
        padded[k, : counts[k]], cp[k, : counts[k]] = A[start[k] : start[k + 1]], c[start[k] : start[k + 1]]
    xe, oke = solve_each(H, f, padded, cp)
    assert oke.all() and np.abs(xe - x).max() <= 1e-8 * (1.0 + np.abs(x).max())


def test_consensus_solve_is_certified_and_near_central():
    problem = protocol_problem(20, 5.0, seed=2)
    sol = run_scp(problem, SCPOptions(method="consensus"))
    assert sol.certificate.holds and sol.backend == "consensus"
    t = np.linspace(0, 10, 2001)
    p = sol.position(t)
    iu, ju = np.triu_indices(20, 1)
    assert np.linalg.norm(p[:, iu] - p[:, ju], axis=-1).min() >= 0.35 - 1e-12
    central = run_scp(problem, SCPOptions(method="central", backend="daqp"))
    assert sol.cost <= central.cost * 1.02
