"""Checks that a problem's numbers can be in metres and seconds, before any QP is solved.

:class:`frpqp.Problem` refuses what is wrong whatever the units (NaN, shapes,
T <= 0, K < 4, vehicles closer than eps at either end). What is left are numbers
that are valid but cannot be right, or that no trajectory can meet, and a few
lines of arithmetic show it. Here ``d`` is the longest straight move of one
vehicle, ``||p_i(T) - p_i(0)||``:

1. ``v_max`` given and ``d / T > v_max``: no trajectory covers d in T without
   exceeding the mean speed d / T somewhere. Infeasible (:class:`InfeasibleError`,
   ``kind="speed"``); the fix is ``T >= d / v_max``.
2. ``a_max`` given, the vehicle at rest at both ends, and ``4 d / T**2 > a_max``: the
   smallest peak acceleration of a rest-to-rest move of d in T is 4 d / T**2 (bang-bang).
   Infeasible (``kind="accel"``); the fix is ``T >= 2 sqrt(d / a_max)``.
3. No ``a_max``, and the same bound above :data:`MAX_PLAUSIBLE_ACCEL` (1000 g): units
   that cannot be right (T in milliseconds, positions in millimetres, ...). The
   solver's scaling breaks down there too, so this is an :class:`UnitsError`.

eps larger than the whole group (the largest distance between two positions) is
already refused by :class:`frpqp.Problem`: two vehicles would start closer than eps
(:class:`frpqp.SeparationError`).
"""

from __future__ import annotations

import numpy as np

from .errors import InfeasibleError, InputError, UnitsError
from .problem import Problem

__all__ = ["MAX_PLAUSIBLE_ACCEL", "UnitsError", "check_units"]

MAX_PLAUSIBLE_ACCEL = 1.0e4
"""m/s^2 (about 1000 g): no vehicle flies a rest-to-rest move that needs more."""


def check_units(problem: Problem) -> None:
    """Refuse a problem whose numbers cannot be right or that no trajectory can meet.

    Parameters
    ----------
    problem : Problem

    Raises
    ------
    InfeasibleError
        ``kind="speed"`` or ``"accel"``: the limits cannot hold for the vehicle named
        (``.vehicle``), by ``.violation`` (m/s or m/s^2), whatever the trajectory.
    UnitsError
        A move that needs more than :data:`MAX_PLAUSIBLE_ACCEL` without ``a_max``.
    """
    if not isinstance(problem, Problem):
        raise InputError(f"problem: expected a frpqp.Problem, got {type(problem).__name__}")
    T = problem.T
    move = np.linalg.norm(problem.final.p - problem.initial.p, axis=1)  # (N,)
    i = int(np.argmax(move))
    d = float(move[i])
    if d == 0.0:
        return
    if problem.v_max is not None and d / T > problem.v_max:
        raise InfeasibleError(
            f"v_max: vehicle {i} moves {d:.6g} m in T = {T:.6g} s, a mean speed of {d / T:.6g} m/s "
            f"above v_max = {problem.v_max:g}; use T >= {d / problem.v_max:.6g} s or raise v_max",
            kind="speed",
            vehicle=i,
            violation=d / T - problem.v_max,
        )
    rest = np.all(problem.initial.v == 0, axis=1) & np.all(problem.final.v == 0, axis=1)
    if not np.any(rest):
        return
    need = 4.0 * move / T**2
    need[~rest] = 0.0
    i = int(np.argmax(need))
    a_need, d = float(need[i]), float(move[i])
    if problem.a_max is not None and a_need > problem.a_max:
        raise InfeasibleError(
            f"a_max: vehicle {i} moves {d:.6g} m rest to rest in T = {T:.6g} s, which needs at least "
            f"4 d / T^2 = {a_need:.6g} m/s^2 above a_max = {problem.a_max:g}; "
            f"use T >= {2.0 * np.sqrt(d / problem.a_max):.6g} s or raise a_max",
            kind="accel",
            vehicle=i,
            violation=a_need - problem.a_max,
        )
    if problem.a_max is None and a_need > MAX_PLAUSIBLE_ACCEL:
        raise UnitsError(
            f"T: vehicle {i} moves {d:.6g} m in T = {T:.6g} s, which needs at least {a_need:.3g} m/s^2 "
            f"(over 1000 g); T is in seconds and positions in metres: check the units or use "
            f"T >= {2.0 * np.sqrt(d / MAX_PLAUSIBLE_ACCEL):.3g} s"
        )
