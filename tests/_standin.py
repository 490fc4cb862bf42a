"""Test solutions for io/export/plots.

``standin_solution`` is a real :class:`frpqp.Solution` made from random input
coefficients whose boundary states define the problem (so every consistency check
of the loaders holds), certified by frpqp's own certificate: any N, D and K, in
milliseconds, without a solve. ``paper_solution`` solves the paper's instance.
"""

from __future__ import annotations

from typing import Any

import numpy as np

import frpqp
from frpqp.plan.certificate import certify
from frpqp.problem import Configuration, Problem
from frpqp.solution import Solution
from frpqp.trajectory import Trajectory


def standin_solution(n: int = 4, dim: int = 2, K: int = 4, T: float = 20.0, seed: int = 0) -> Solution:
    rng = np.random.default_rng(seed)
    # Vehicles on a wide grid, moving a few metres: far apart, so eps = 1 holds at the ends.
    p0 = 20.0 * np.stack(np.unravel_index(np.arange(n), (n,) * dim), axis=1)[:, ::-1].astype(float)
    p0 += rng.normal(size=(n, dim))
    coef = rng.normal(size=(n, dim, K + 1)) * 0.1
    rest = Problem(p0, p0, T=T, eps=1.0, K=K)
    traj = Trajectory(rest, coef)
    initial = Configuration(p0, None, traj.acceleration(0.0))
    final = Configuration(traj.position(T), traj.velocity(T), traj.acceleration(T))
    problem = Problem(initial, final, T=T, eps=1.0, K=K, v_max=5.0, a_max=2.0, samples=20)
    cert = certify(Trajectory(problem, coef))
    history = [{"iteration": 1, "cost": 1.0, "violation": -0.5, "certified": True, "rows": 12}]
    return Solution(
        problem=problem,
        coef=coef,
        certificate=cert,
        iterations=1,
        history=history,
        status="converged",
        solve_time=0.001,
        backend="standin",
    )


def paper_solution(start: str = "line", goal: str = "diamond", **overrides: Any) -> Solution:
    """The paper's reconfiguration, solved by frpqp."""
    return frpqp.solve_problem(frpqp.paper.problem(start, goal, **overrides))
