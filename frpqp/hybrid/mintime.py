"""Minimum-time planning: the shortest T whose certified solution keeps the speed and acceleration limits.

Time scaling (:func:`~frpqp.hybrid.controller.time_scale`) gives an upper bound: a
solution planned at any T, flown tau times faster, keeps the limits exactly when
``tau = min(v_max / max ||v||, sqrt(a_max / max ||a||))``; at rest at both ends the
scaled trajectory is itself a solution of the problem at ``T / tau``. The search starts
there and bisects T down, solving the problem *with* the limits (the planner can then
reshape the paths, which scaling cannot), until the bracket is within ``rtol``. The
answer is never longer than the time-scaled one: should every solve at shorter T fail,
the time-scaled trajectory itself is returned, certified anew.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..api import solve
from ..errors import InfeasibleError, InputError
from ..plan.certificate import certify
from ..problem import Configuration, positive_scalar
from ..solution import Solution
from .controller import time_scale

__all__ = ["solve_min_time"]

_NO_LIMIT = 1e300  # time_scale takes both limits; an absent one never binds


def solve_min_time(
    initial: Configuration | ArrayLike,
    final: Configuration | ArrayLike,
    eps: float,
    *,
    v_max: float | None = None,
    a_max: float | None = None,
    rtol: float = 0.01,
    **solve_keywords: Any,
) -> Solution:
    """The certified solution with the smallest duration T (within ``rtol``) that keeps the limits.

    Parameters
    ----------
    initial, final : Configuration or array_like, shape (N, D)
        As for :func:`frpqp.solve`.
    eps : float
        Minimum separation (m).
    v_max, a_max : float, optional
        Speed and acceleration limits; at least one.
    rtol : float, default 0.01
        Relative width of the final bracket: no solution is certified at ``T (1 - rtol)``
        the search tried, one is at the T returned.
    **solve_keywords
        Any other keyword of :func:`frpqp.solve` (``K``, ``W``, ``regions``, ``backend``, ...);
        not ``T``.

    Returns
    -------
    Solution
        Certified at its ``T``, with ``v_max`` and ``a_max`` in its problem; never longer than
        the duration :func:`~frpqp.hybrid.controller.time_scale` gives for the same problem.

    Raises
    ------
    InputError
        No limit given, ``T`` given, a bad ``rtol``, or nothing moves.
    InfeasibleError
        Not even the time-scaled solution certifies (the separation or a region cannot hold).
    """
    if v_max is None and a_max is None:
        raise InputError("v_max, a_max: give at least one limit; without one there is no minimum time")
    if "T" in solve_keywords:
        raise InputError("T: solve_min_time searches T; give the limits instead")
    rtol = positive_scalar(rtol, "rtol")
    if not rtol < 1:
        raise InputError(f"rtol: expected a relative tolerance in (0, 1), got {rtol}")
    start = Configuration.coerce(initial, "initial")
    goal = Configuration.coerce(final, "final")

    def attempt(T: float) -> Solution | None:
        try:
            return solve(start, goal, T=T, eps=eps, v_max=v_max, a_max=a_max, **solve_keywords)
        except InfeasibleError:
            return None

    T0 = _first_guess(start, goal, v_max, a_max)
    free = solve(start, goal, T=T0, eps=eps, **solve_keywords)  # the limits left out
    tau = time_scale(free, _NO_LIMIT if v_max is None else v_max, _NO_LIMIT if a_max is None else a_max)
    T_scaled = T0 / tau
    best = attempt(T_scaled) or _scaled(free, tau, v_max, a_max)
    hi, lo = best.T, _lower_bound(start, goal, v_max, a_max)
    while hi - lo > rtol * hi:
        mid = max(0.5 * (lo + hi), lo + 0.25 * rtol * hi)
        sol = attempt(mid)
        if sol is None:
            lo = mid
        else:
            best, hi = sol, sol.T
    return best


def _move(start: Configuration, goal: Configuration) -> float:
    """The longest straight move of one vehicle (m)."""
    return float(np.max(np.linalg.norm(goal.p - start.p, axis=1)))


def _lower_bound(start: Configuration, goal: Configuration, v_max: float | None, a_max: float | None) -> float:
    """No trajectory is faster: the mean speed d / T <= v_max, and 4 d / T^2 <= a_max rest to rest."""
    d = _move(start, goal)
    bound = 0.0
    if v_max is not None:
        bound = d / v_max
    at_rest = not (np.any(start.v) or np.any(goal.v))
    if a_max is not None and at_rest:
        bound = max(bound, 2.0 * math.sqrt(d / a_max))
    return bound


def _first_guess(start: Configuration, goal: Configuration, v_max: float | None, a_max: float | None) -> float:
    """A duration to plan the unlimited solution at (any positive one would do; scaling corrects it)."""
    T = 2.0 * _lower_bound(start, goal, v_max, a_max)
    if T <= 0:
        raise InputError("initial, final: no vehicle moves; there is no minimum time to find")
    return T


def _scaled(free: Solution, tau: float, v_max: float | None, a_max: float | None) -> Solution:
    """``free`` flown tau times faster, as a certified solution of its problem at ``T / tau`` with the limits.

    Exact for rest-to-rest problems (the scaled polynomial keeps every boundary state); for
    others the certificate says it does not hold, and that is an :class:`InfeasibleError`.
    """
    pr = free.problem
    problem = replace(pr, T=pr.T / tau, v_max=v_max, a_max=a_max)
    # a(t) = tau^2 a_free(tau t): the Legendre coefficients in s = t / T are unchanged but for tau^2.
    traj = Solution(
        problem=problem,
        coef=free.coef * tau**2,
        certificate=free.certificate,
        status="time scaled",
        backend=free.backend,
    )
    cert = certify(traj)
    if not cert.holds:
        raise InfeasibleError(
            f"no certified solution at any duration: the time-scaled solution does not hold ({cert.describe()})",
            kind="limits",
            solution=traj,
        )
    return replace(traj, certificate=cert)
