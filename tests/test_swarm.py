"""Swarm scale: lazy rows, split QPs, goal assignment, the protocol generator (culling: tests/test_culling.py)."""

from __future__ import annotations

import numpy as np
import pytest

import frpqp
from frpqp.instances import protocol_problem, random_transition
from frpqp.plan.scp import SCPOptions, run_scp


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
