"""The margin of a replan that corrects a plan to a measured state: eps and the zones grown a little.

A certified plan keeps eps with no margin where pairs pass closest (its rows are active there), so
the rest of it, corrected to a state a few millimetres off, breaks eps and every replan from a
measured state must solve. :func:`frpqp.replan` therefore solves such corrections for eps and the
zones grown by :data:`MARGIN` eps (:func:`tightened`), and states the answer's certificate for the
problem itself (:func:`loosened`: it holds a fortiori), so that the deviations of the next ticks
keep the plan certifying ("kept").
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..problem import Problem
from ..solution import Solution

__all__ = ["MARGIN", "tightened", "loosened"]


MARGIN = 0.02
"""A replan's solve keeps this share of eps more than eps, where the ends leave room (see :func:`tightened`)."""


def tightened(problem: Problem) -> Problem:
    """The problem a replan solves: eps and the zones grown by a margin, so that small deviations keep certifying.

    The margin is :data:`MARGIN` eps, at most half the room the initial and final configurations
    leave (their closest pair's distance beyond eps, their closest zone's clearance); none when
    they leave none (the problem itself is returned).

    Parameters
    ----------
    problem : Problem
        The replan's problem.
    """
    if MARGIN <= 0:
        return problem
    room = MARGIN * problem.eps
    for name, cfg in (("initial", problem.initial), ("final", problem.final)):
        if problem.n_vehicles > 1:
            room = min(room, 0.5 * (problem.closest_pair(name)[0] - problem.eps))
        for ob in problem.obstacles:
            room = min(room, 0.5 * float(np.min(ob.distance(cfg.p) - ob.radius)))
    if not room > 1e-9 * problem.eps:
        return problem
    obstacles = tuple(replace(ob, radius=ob.radius + room) for ob in problem.obstacles)
    return problem.replace(eps=problem.eps + room, obstacles=obstacles)


def loosened(sol: Solution, problem: Problem) -> Solution:
    """A solution of the tightened problem as one of ``problem``: its certificate holds a fortiori.

    The minimum separation is the trajectory's own; the clearance to zones grown by the margin is
    the clearance to the zones themselves less the margin (the same minimum, every radius grown alike).

    Parameters
    ----------
    sol : Solution
        A certified solution of ``tightened(problem)``.
    problem : Problem
        The problem itself.
    """
    if sol.problem is problem:
        return sol
    cert = sol.certificate
    grown = sol.problem.eps - problem.eps
    clearance = cert.obstacle_clearance + grown if problem.obstacles else cert.obstacle_clearance
    return replace(sol, problem=problem, certificate=replace(cert, eps=problem.eps, obstacle_clearance=clearance))
