"""A replan's solve that cannot certify, told from its iterates (frpqp.hybrid.stall)."""

import numpy as np
import pytest

import frpqp
from frpqp.hybrid.stall import CONTRACTION, STALLED, Stall
from frpqp.trajectory import Trajectory


@pytest.fixture(scope="module")
def plan():
    return frpqp.solve_problem(frpqp.paper.problem("line", "diamond"))


def _iterates(problem, plan, q, count):
    # iterates converging geometrically (ratio q) to the plan's own coefficients
    direction = np.random.default_rng(0).standard_normal(plan.coef.shape)
    return [Trajectory(problem, plan.coef + 0.1 * q**k * direction) for k in range(count)]


def _first_stall(stall, iterates):
    for k in range(1, len(iterates)):
        why = stall(iterates[k - 1], iterates[k])
        if why:
            return k, why
    return None, ""


def test_a_solve_converging_short_of_eps_is_a_stall_seen_early(plan):
    sep = plan.certificate.min_separation
    short = plan.problem.replace(eps=sep + 1e-3)  # the limit breaks eps by 1e-3
    stall = Stall(short)
    k, why = _first_stall(stall, _iterates(short, plan, 0.4, 40))
    assert k is not None and k < 20 and why.startswith("converging")
    assert 1 <= stall.certified <= 2
    # its limit certifies (eps below its separation): never a stall while it moves
    stall = Stall(plan.problem)
    assert _first_stall(stall, _iterates(plan.problem, plan, 0.4, 16)) == (None, "")
    # moves shrinking too slowly to bound what they add up to: no early stall
    stall = Stall(short)
    assert _first_stall(stall, _iterates(short, plan, 0.5 * (1 + CONTRACTION), 40)) == (None, "")
    assert stall.certified == 0


def test_an_iterate_that_stops_moving_is_a_stall(plan):
    stall = Stall(plan.problem)
    same = [Trajectory(plan.problem, plan.coef) for _ in range(STALLED + 1)]
    assert _first_stall(stall, same) == (STALLED, f"{STALLED} QPs without a move")
