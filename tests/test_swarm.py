"""Swarm scale: culling never hides a pair, lazy rows, split QPs, goal assignment, the protocol generator."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import frpqp
from frpqp.instances import protocol_problem, random_transition
from frpqp.plan.certificate import certify as certify_every_pair
from frpqp.plan.certificate import pair_minima
from frpqp.plan.culling import all_pairs, near_pairs, swept_boxes
from frpqp.plan.scp import SCPOptions, run_scp
from frpqp.trajectory import Trajectory


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    n=st.integers(2, 40),
    K=st.integers(4, 8),
    radius=st.floats(0.05, 3.0),
    windows=st.integers(1, 24),
)
def test_culling_is_conservative(seed, n, K, radius, windows):
    """Every pair that comes within the radius (exact minimum) is among the near pairs."""
    rng = np.random.default_rng(seed)
    p0, pT = rng.uniform(0, 6, size=(2, n, 3))
    traj = Trajectory(frpqp.Problem(p0, pT, T=10.0, eps=1e-9, K=K), rng.normal(scale=0.1, size=(n, 3, K + 1)))
    lo, hi = swept_boxes(traj.series[0], windows)
    t = np.linspace(0, 10, 401)
    w = np.minimum((t / 10 * windows).astype(int), windows - 1)
    p = traj.position(t)
    assert np.all(p >= lo[:, w].transpose(1, 0, 2) - 1e-9) and np.all(p <= hi[:, w].transpose(1, 0, 2) + 1e-9)
    near = {tuple(x) for x in near_pairs(lo, hi, radius)}
    iu, ju = np.triu_indices(n, 1)
    dist, _, _ = pair_minima(traj.series[0], np.stack([iu, ju], 1))
    assert {(int(i), int(j)) for i, j, d in zip(iu, ju, dist, strict=True) if d < radius} <= near


def test_certificate_over_culled_pairs_equals_all_pairs():
    sol = frpqp.solve(*random_transition(80, 5.0, seed=3), T=10, eps=0.35, K=6, assign=True)
    cert = frpqp.certify(sol)  # culled pairs proven by their boxes
    full = certify_every_pair(sol, all_pairs(sol.n_vehicles))  # every one of the 3160 pairs, exactly
    assert cert.holds and full.holds
    assert cert.min_separation == pytest.approx(full.min_separation, rel=1e-12)
    assert cert.pair == full.pair


def test_only_near_pairs_get_rows():
    problem = protocol_problem(60, 5.0, seed=0)
    sol = frpqp.solve_problem(problem, assign=True)
    assert sol.certificate.holds and sol.iterations >= 1  # dense enough that QPs are needed
    assert sol.history[-1]["pairs"] < 60 * 59 // 2 / 4  # far fewer than all pairs


def test_unconstrained_optimum_that_certifies_needs_no_qp():
    """With goal assignment at rho = 1 the straight minimum-energy paths keep eps: no QP runs."""
    problem = protocol_problem(60, 1.0, seed=0)
    sol = frpqp.solve_problem(problem, assign=True)
    assert sol.iterations == 0 and sol.history == [] and sol.status == "converged"
    assert sol.certificate.holds
    # It is the unconstrained minimum-energy solution (z = 0), which no admissible trajectory undercuts.
    from frpqp.plan.variables import Variables as _SCP

    assert sol.cost == pytest.approx(_SCP(sol.problem).cost_const, rel=1e-12)


@pytest.mark.parametrize("method", ["split", "central"])
def test_protocol_instance_certified(method):
    problem = protocol_problem(20, 5.0, seed=2)
    sol = run_scp(problem, SCPOptions(method=method, backend="daqp", tol=1e-4))
    assert sol.certificate.holds and sol.certificate.min_separation >= 0.35
    t = np.linspace(0, 10, 2001)
    p = sol.position(t)
    iu, ju = np.triu_indices(20, 1)
    assert np.linalg.norm(p[:, iu] - p[:, ju], axis=-1).min() >= 0.35 - 1e-12
    assert sol.backend == ("split+daqp" if method == "split" else "daqp")


def test_assignment_permutation_reaches_the_goals():
    start, goal = random_transition(30, 5.0, seed=1)
    sol = frpqp.solve(start, goal, T=10, eps=0.35, K=6, assign=True, backend="daqp")
    perm = sol.permutation
    assert sorted(perm) == list(range(30))
    np.testing.assert_allclose(sol.position(10.0), goal[perm], atol=1e-8)
    fixed = np.sum((start - goal) ** 2)
    assert np.sum((start - goal[perm]) ** 2) <= fixed


def test_generator_is_seeded_and_spaced():
    a = random_transition(50, 5.0, seed=7)
    b = random_transition(50, 5.0, seed=7)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    side = (50 / 5.0) ** (1 / 3)
    for pts in a:
        assert pts.shape == (50, 3) and pts.min() >= 0 and pts.max() <= side
        d = np.linalg.norm(pts[:, None] - pts[None], axis=-1) + np.eye(50) * 9
        assert d.min() >= 0.35
    with pytest.raises(frpqp.InputError, match="lower the density"):
        random_transition(200, 200.0, seed=0)


def test_bad_method():
    with pytest.raises(frpqp.InputError, match="method: expected one of 'auto', 'central', 'split'"):
        run_scp(protocol_problem(4, 5.0, 0), SCPOptions(method="fast"))
