"""The problem of a replan and the rest of the plan corrected to it, with the plan's certificate where it carries over.

:func:`rest_problem` builds a replan's :class:`~frpqp.problem.Problem` (the state at t, the goal,
the time left, the vehicles that go on, the zones known now) and the rest of the plan, its
polynomials shifted exactly in time and corrected to that problem's boundary conditions by the
minimum-energy correction (:func:`corrected`): the warm start of every solve of
:func:`frpqp.replan`, and its "kept" answer when it certifies. :func:`inherited` is the plan's own
certificate for the rest of it, when the rest is the plan itself from its own state.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..arrays import Array
from ..basis import basis
from ..errors import InputError
from ..obstacles import coerce_obstacles
from ..poly import legendre_affine
from ..problem import Configuration, Problem, Region, _number
from ..solution import Certificate
from ..trajectory import Trajectory

__all__ = ["vehicle_rows", "rest_problem", "inherited", "corrected"]


def vehicle_rows(vehicles: Sequence[int] | ArrayLike | None, n: int) -> Array:
    """The plan's vehicles that go on, as int64 indices (all of them by default); InputError if malformed.

    Parameters
    ----------
    vehicles : sequence of int or None
        Distinct indices in 0..n-1, or None for all.
    n : int
        The plan's vehicles.
    """
    if vehicles is None:
        return np.arange(n)
    rows = np.asarray(vehicles)
    if rows.ndim != 1 or rows.size == 0 or rows.dtype.kind not in "iu":
        raise InputError(f"vehicles: expected a non-empty sequence of vehicle indices, got {vehicles!r}")
    if len(set(rows.tolist())) != rows.size or rows.min() < 0 or rows.max() >= n:
        raise InputError(f"vehicles: expected distinct indices in 0..{n - 1}, got {rows.tolist()}")
    return rows.astype(np.int64)


def rest_problem(
    plan: Trajectory,
    t: float,
    rows: Array,
    state: Configuration | ArrayLike | None,
    final: Configuration | ArrayLike | None,
    T: float | None,
    obstacles: Any,
) -> tuple[Problem, Trajectory, bool, bool]:
    """The replan's problem, the rest of the plan corrected to it, and two flags.

    Whether the goal and the time are the plan's; whether the state is the plan's own, with no new zone.

    Parameters
    ----------
    plan : Trajectory
        The plan being flown.
    t : float
        Its time now (s).
    rows : ndarray of int
        The plan's vehicles that go on (:func:`vehicle_rows`).
    state, final, T, obstacles
        As :func:`frpqp.replan` takes them (None: the plan's own state, goal and time left).
    """
    pr = plan.problem
    rest = pr.T - t
    ended = rest <= 1e-9 * pr.T
    if ended and T is None:
        raise InputError(f"T: the plan has ended at t = {t:g} s; give the time to the goal")
    others = rows.size != pr.n_vehicles or bool(np.any(rows != np.arange(rows.size)))  # vehicles left or reordered
    # The plan's goal for the vehicles that go on (its own configuration when they all do, in order).
    goal = Configuration(*(_take(x, rows) for x in (pr.final.p, pr.final.v, pr.final.a))) if others else pr.final
    if ended:
        own = goal
        coef = np.zeros((rows.size, pr.dim, pr.K + 1))  # holding still
    else:
        # Trajectory.tail without its problem (one is built below): the state at t, the shifted input.
        own = Configuration(*((_take(x, rows) for x in plan.state(t)) if others else plan.state(t)))
        coef = legendre_affine(plan.coef[rows] if others else plan.coef, rest / pr.T, t / pr.T)
    state_cfg = own if state is None else Configuration.coerce(state, "state")
    final_cfg = goal if final is None else Configuration.coerce(final, "final")
    for name, cfg in (("state", state_cfg), ("final", final_cfg)):
        if cfg.p.shape != (rows.size, pr.dim):
            raise InputError(
                f"{name}: expected shape ({rows.size}, {pr.dim}) (the vehicles that go on), got {cfg.p.shape}"
            )
    T_new = rest if T is None else _number(T, "T")
    if not T_new > 0:
        raise InputError(f"T: expected a positive time to the goal, got {T_new:g}")
    # Only what changes is given (and so checked again): the state and the time; the goal, the
    # vehicles (weights, regions) and the zones when they change.
    changes: dict[str, Any] = {"initial": state_cfg, "T": T_new}
    if final is not None or others:
        changes["final"] = final_cfg
    if others:
        index = {int(v): k for k, v in enumerate(rows)}
        changes["W"] = pr.W[rows]
        changes["regions"] = tuple(Region(index[r.vehicle], r.lower, r.upper) for r in pr.regions if r.vehicle in index)
    zones = coerce_obstacles(obstacles, pr.dim)
    if zones:
        changes["obstacles"] = pr.obstacles + zones
    problem = pr.replace(**changes)
    if not ended and T_new != rest:
        coef = coef * (rest / T_new) ** 2  # the same path in normalised time, over the new duration
    same = (final is None or final_cfg == goal) and (T is None or T_new == rest)
    on_plan = len(problem.obstacles) == len(pr.obstacles) and (state_cfg is own or state_cfg == own)
    return problem, Trajectory(problem, corrected(problem, coef)), same, on_plan


def inherited(plan: Trajectory, warm: Trajectory) -> Certificate | None:
    """The plan's own certificate for the rest of it, when the rest is the plan itself from its own state.

    The rest of a certified plan, from its own state, with no new zone, is the same polynomials over
    [t, T] of [0, T] (the shift is exact to rounding): every bound the plan's certificate states holds
    there too (its minimum separation and clearance are lower bounds of the rest's, its maxima upper
    bounds), for any subset of its vehicles. Only the boundary error is the rest's own.

    Parameters
    ----------
    plan : Trajectory
        The plan (a Solution: its certificate).
    warm : Trajectory
        The rest of it from its own state (:func:`rest_problem`).
    """
    cert = getattr(plan, "certificate", None)
    if not isinstance(cert, Certificate) or not cert.holds:
        return None
    pr = warm.problem
    scale = 1.0 + float(np.max(np.abs(pr.initial.p)))
    worst = 0.0
    for got, cfg in ((warm.state(0.0), pr.initial), (warm.state(pr.T), pr.final)):
        for x, want in zip(got, (cfg.p, cfg.v, cfg.a), strict=True):
            worst = max(worst, float(np.max(np.abs(x - want))))
    if worst / scale > 1e-9:
        return None
    return replace(cert, boundary_error=worst / scale)


def _take(x: Array, rows: Array) -> Array:
    return np.asarray(x)[rows]


def corrected(problem: Problem, coef: Array) -> Array:
    """``coef`` corrected to the problem's boundary conditions by the minimum-energy correction.

    Parameters
    ----------
    problem : Problem
        Its boundary conditions, K and T.
    coef : ndarray, shape (N, D, K+1)
        Input coefficients (normalised time).
    """
    b = basis(problem.K, problem.T)
    init, fin = problem.initial, problem.final
    r = b.boundary_data(init.p, init.v, init.a, fin.p, fin.v, fin.a)
    z = (coef * b.energy_diag) @ b.nullspace
    return r @ b.particular.T + z @ b.nullspace.T
