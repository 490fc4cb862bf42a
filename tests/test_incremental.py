"""frpqp/plan/incremental.py: screens and certificates as culling every pair anew gives, with fewer cullings."""

import dataclasses

import numpy as np

from frpqp.plan.certificate import certify, separation_series
from frpqp.plan.culling import all_pairs, near_pairs_of
from frpqp.plan.incremental import Incremental, moved
from frpqp.plan.rows import DIPS
from frpqp.plan.screening import Grid
from frpqp.plan.variables import Variables
from frpqp.swarm import protocol_problem
from frpqp.trajectory import Trajectory


def _setting(n=150, seed=0):
    problem = protocol_problem(n, 5.0, seed)
    var = Variables(problem)
    grid = Grid(problem, var.basis, var.c_part, 4 * (problem.n_samples + 1) + 1)
    return problem, var, grid


def test_movement_bound_holds_at_every_time():
    problem, var, _ = _setting(40)
    rng = np.random.default_rng(0)
    z0 = rng.normal(0, 0.01, var.shape)
    z1 = z0 + rng.normal(0, 0.001, var.shape)
    t0, t1 = Trajectory(problem, var.coef(z0)), Trajectory(problem, var.coef(z1))
    bound = moved(separation_series(t1), separation_series(t0))
    t = np.linspace(0, problem.T, 4001)
    actual = np.linalg.norm(t1.position(t) - t0.position(t), axis=-1).max(axis=0)
    assert np.all(actual <= bound) and np.all(bound <= 20 * actual)  # holds, and is not vacuous


def test_certificates_equal_the_full_ones_along_a_sequence():
    problem, var, grid = _setting()
    inc = Incremental(problem, grid, 1.5 * problem.eps)
    assert inc.active  # 150 vehicles: beyond checking every pair
    rng = np.random.default_rng(1)
    z = var.perturbed_start(0.25)
    holds = []
    for k in range(8):
        z = z + rng.normal(0.0, 1e-3 if k < 6 else 2e-1, var.shape)  # small steps, then large ones
        traj = Trajectory(problem, var.coef(z))
        got, full = inc.certify(traj), certify(traj)
        assert dataclasses.asdict(got) == dataclasses.asdict(full)
        holds.append(full.holds)
    assert inc._cert.culls < 8  # the small steps reused the culled pairs
    assert inc._cert.culls >= 2  # the large ones culled again


def test_certificate_of_a_feasible_plan_equals_the_full_one():
    import frpqp

    problem = protocol_problem(100, 2.0, 3)
    sol = frpqp.solve_problem(problem, assign=True)
    assert sol.certificate.holds
    var, grid = Variables(problem), None
    grid = Grid(sol.problem, var.basis, var.c_part, 133)
    inc = Incremental(sol.problem, grid, 1.5 * problem.eps)
    for scale in (1.0, 1.0 + 1e-6, 1.0 - 1e-6):
        traj = Trajectory(sol.problem, sol.coef * scale)
        assert dataclasses.asdict(inc.certify(traj)) == dataclasses.asdict(certify(traj))


def test_a_small_group_screens_every_pair_without_its_positions():
    """Groups small enough to check every pair: every_pair is all of them, whatever series is passed (none needed)."""
    problem, var, grid = _setting(12)
    inc = Incremental(problem, grid, 1.5 * problem.eps)
    assert not inc.active and inc.every_pair is not None
    assert np.array_equal(inc.every_pair, all_pairs(problem.n_vehicles))
    assert inc.pairs_near(np.empty((0, 0, 0))) is inc.every_pair
    z = np.zeros(var.shape)
    cand = inc.pairs_near(separation_series(Trajectory(problem, var.coef(z))))
    screen = grid.screen(z, cand, DIPS)
    assert cand is inc.every_pair and screen.min_dist == grid.screen(z, all_pairs(problem.n_vehicles), 2).min_dist
    big, _, big_grid = _setting()  # 150 vehicles, 11,175 pairs: culled (the tests below)
    assert Incremental(big, big_grid, 1.5 * big.eps).every_pair is None


def test_screen_pairs_cover_the_near_pairs():
    problem, var, grid = _setting()
    near = 1.5 * problem.eps
    inc = Incremental(problem, grid, near)
    rng = np.random.default_rng(2)
    z = np.zeros(var.shape)
    for _ in range(6):
        z = z + rng.normal(0.0, 2e-4, var.shape)
        series = separation_series(Trajectory(problem, var.coef(z)))
        cand = inc.pairs_near(series)
        screen = grid.screen(z, cand, DIPS)
        fresh = near_pairs_of(series, near)
        key = cand[:, 0] * problem.n_vehicles + cand[:, 1]
        assert np.isin(fresh[:, 0] * problem.n_vehicles + fresh[:, 1], key).all()
        full = grid.screen(z, fresh, 2)
        assert screen.min_dist == full.min_dist and screen.feasible == full.feasible
    assert inc._screen.culls < 6


def test_vehicles_that_moved_far_are_culled_again_alone():
    """A few vehicles move far, the rest a little: only those are culled again, and nothing near is lost."""
    problem, var, grid = _setting()
    near = 1.5 * problem.eps
    inc = Incremental(problem, grid, near)
    rng = np.random.default_rng(3)
    z = var.perturbed_start(0.25)
    n = problem.n_vehicles
    for _ in range(8):
        step = rng.normal(0.0, 1e-5, var.shape)
        step[rng.choice(n, 4, replace=False)] += rng.normal(0.0, 0.05, (4,) + var.shape[1:])  # four move far
        z = z + step
        traj = Trajectory(problem, var.coef(z))
        series = separation_series(traj)
        cand = inc.pairs_near(series)
        for pairs, radius in ((cand, near), (inc._cert.pairs_for(series, 1.05 * problem.eps), 1.05 * problem.eps)):
            fresh = near_pairs_of(series, radius)  # what culling every pair anew keeps
            key = pairs[:, 0] * n + pairs[:, 1]
            assert np.isin(fresh[:, 0] * n + fresh[:, 1], key).all()
        assert dataclasses.asdict(inc.certify(traj)) == dataclasses.asdict(certify(traj))
    assert inc._screen.partial >= 3 and inc._screen.partial == inc._screen.culls - 1  # the first cull is whole
    # Every pair left out is proved apart: the bound the kept pairs rely on holds at dense times.
    t = np.linspace(0, problem.T, 801)
    p = traj.position(t)
    left = np.ones((n, n), dtype=bool)
    left[inc._screen.pairs[:, 0], inc._screen.pairs[:, 1]] = False
    iu, ju = np.triu_indices(n, 1)
    out = left[iu, ju]
    gap = np.linalg.norm(p[:, iu[out]] - p[:, ju[out]], axis=-1).min()
    assert gap >= inc._screen.reach(series) - 1e-12
