"""Goal assignment: which vehicle flies to which final slot."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..problem import Configuration, Problem

__all__ = ["assign_goals"]


def assign_goals(problem: Problem) -> tuple[Problem, np.ndarray]:
    """Reassign final slots to minimise the sum of squared start-goal distances.

    Returns
    -------
    problem : Problem
        The same problem with the final configuration permuted.
    permutation : ndarray of int, shape (N,)
        Vehicle i goes to slot ``permutation[i]`` of the original final configuration.
    """
    start, goal = problem.initial.p, problem.final.p
    cost = np.sum((start[:, None, :] - goal[None, :, :]) ** 2, axis=-1)
    _, perm = linear_sum_assignment(cost)
    fin = problem.final
    final = Configuration(fin.p[perm], fin.v[perm], fin.a[perm])
    return replace(problem, final=final), perm
