"""Minimum-time planning: the shortest T whose certified solution keeps the speed and acceleration limits.

Time scaling (:func:`~frpqp.hybrid.controller.time_scale`) gives an upper bound: a
solution planned at any T, flown tau times faster, keeps the limits exactly when
``tau = min(v_max / max ||v||, sqrt(a_max / max ||a||))``; at rest at both ends the
scaled trajectory is itself a solution of the problem at ``T / tau``. The search starts
there and bisects T down, solving the problem *with* the limits (the planner can then
reshape the paths, which scaling cannot), until the bracket is within ``rtol``. The
answer is never longer than the time-scaled one: should every solve at shorter T fail,
the time-scaled trajectory itself is returned, certified anew.

Time scaling changes boundary velocities and accelerations, so a problem that does not start
and end at rest brackets T differently: from the lower bound that the limits prove (mean speed,
and the change of velocity the acceleration limit allows), T is doubled until a solve certifies,
then bisected as above.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..api import solve
from ..errors import InfeasibleError, InputError
from ..numbers import positive_scalar
from ..options import SolverOptions
from ..plan.certificate import certify
from ..problem import Configuration
from ..solution import Solution
from .controller import time_scale

__all__ = ["solve_min_time"]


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
    v_max = None if v_max is None else positive_scalar(v_max, "v_max")
    a_max = None if a_max is None else positive_scalar(a_max, "a_max")
    rtol = positive_scalar(rtol, "rtol")
    if not rtol < 1:
        raise InputError(f"rtol: expected a relative tolerance in (0, 1), got {rtol}")
    solver = SolverOptions.take(solve_keywords).keywords()  # refused once, before any solve
    start = Configuration.coerce(initial, "initial")
    goal = Configuration.coerce(final, "final")
    _check_ends(start, goal, v_max, a_max)

    def attempt(T: float) -> Solution | None:
        try:
            return solve(start, goal, T=T, eps=eps, v_max=v_max, a_max=a_max, **solver, **solve_keywords)
        except InfeasibleError:
            return None

    lo = _lower_bound(start, goal, v_max, a_max)
    T0 = _first_guess(start, goal, v_max, a_max)
    if _at_rest(start, goal):
        free = solve(start, goal, T=T0, eps=eps, **solver, **solve_keywords)  # the limits left out
        tau = time_scale(free, v_max, a_max)
        best = attempt(T0 / tau) or _scaled(free, tau, v_max, a_max)
    else:
        best = _first_certified(attempt, T0)
    hi = best.T
    while hi - lo > rtol * hi:
        mid = max(0.5 * (lo + hi), lo + 0.25 * rtol * hi)
        sol = attempt(mid)
        if sol is None:
            lo = mid
        else:
            best, hi = sol, sol.T
    return best


_DOUBLINGS = 12  # a non-rest search tries T0, 2 T0, ..., 2^12 T0


def _first_certified(attempt: Any, T0: float) -> Solution:
    """The first certified solution of T0, 2 T0, 4 T0, ... (boundary states that time scaling would change)."""
    T = T0
    for _ in range(_DOUBLINGS + 1):
        sol = attempt(T)
        if sol is not None:
            return sol
        T *= 2.0
    raise InfeasibleError(
        f"no certified solution at any duration from {T0:.6g} s to {T / 2:.6g} s: the separation, a region "
        "or the boundary states cannot be met within the limits",
        kind="limits",
    )


def _at_rest(start: Configuration, goal: Configuration) -> bool:
    return not (np.any(start.v) or np.any(goal.v) or np.any(start.a) or np.any(goal.a))


def _check_ends(start: Configuration, goal: Configuration, v_max: float | None, a_max: float | None) -> None:
    """Boundary states beyond a limit hold at no duration: say which."""
    for limit, name, states in ((v_max, "v", (start.v, goal.v)), (a_max, "a", (start.a, goal.a))):
        if limit is None:
            continue
        for which, x in zip(("initial", "final"), states, strict=True):
            norm = np.linalg.norm(x, axis=1)
            if np.any(norm > limit):
                i = int(np.argmax(norm))
                raise InputError(
                    f"{which}: {name}[{i}] has norm {norm[i]:.6g}, beyond {name}_max = {limit:g}; "
                    "no duration keeps the limit"
                )


def _move(start: Configuration, goal: Configuration) -> float:
    """The longest straight move of one vehicle (m)."""
    return float(np.max(np.linalg.norm(goal.p - start.p, axis=1)))


def _lower_bound(start: Configuration, goal: Configuration, v_max: float | None, a_max: float | None) -> float:
    """No trajectory is faster: the mean speed d / T <= v_max; rest to rest 4 d / T^2 <= a_max; ||dv|| <= a_max T."""
    d = _move(start, goal)
    bound = 0.0
    if v_max is not None:
        bound = d / v_max
    if a_max is not None:
        if _at_rest(start, goal):
            bound = max(bound, 2.0 * math.sqrt(d / a_max))
        bound = max(bound, float(np.max(np.linalg.norm(goal.v - start.v, axis=1))) / a_max)
    return bound


def _first_guess(start: Configuration, goal: Configuration, v_max: float | None, a_max: float | None) -> float:
    """A duration to start from (any positive one would do): twice the time the limits need for the move.

    For boundary states that are not at rest, also the time to change the speeds at the ends.
    """
    d = _move(start, goal)
    speed = float(max(np.max(np.linalg.norm(start.v, axis=1)), np.max(np.linalg.norm(goal.v, axis=1))))
    guesses = [2.0 * _lower_bound(start, goal, v_max, a_max)]
    if v_max is not None:
        guesses.append(2.0 * d / v_max)
    if a_max is not None:
        guesses += [4.0 * math.sqrt(d / a_max), 2.0 * speed / a_max]
    if speed > 0 and v_max is None:
        guesses.append(2.0 * d / speed)
    T = max(guesses)
    if T <= 0:
        raise InputError("initial, final: no vehicle moves; there is no minimum time to find")
    return T


def _scaled(free: Solution, tau: float, v_max: float | None, a_max: float | None) -> Solution:
    """``free`` flown tau times faster, as a certified solution of its problem at ``T / tau`` with the limits.

    Exact for rest-to-rest problems (the scaled polynomial keeps every boundary state); for
    others the certificate says it does not hold, and that is an :class:`InfeasibleError`.
    """
    pr = free.problem
    problem = pr.replace(T=pr.T / tau, v_max=v_max, a_max=a_max)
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
