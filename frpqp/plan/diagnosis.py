"""Why no certified solution was found: the closest iterate's worst violation, in words."""

from __future__ import annotations

import numpy as np

from ..arrays import Array
from ..errors import InfeasibleError, InfeasibleKind
from ..problem import Problem
from ..solution import Certificate
from ..trajectory import Trajectory
from .certificate import certify
from .variables import Variables

__all__ = ["diagnose"]


_TOUCH = 1e-2  # a vehicle within this many eps of its region's bound is held there


def diagnose(problem: Problem, var: Variables, closest: tuple[float, Array] | None, iterations: int) -> InfeasibleError:
    """The :class:`~frpqp.errors.InfeasibleError` to raise: the closest iterate's worst violation, named.

    Parameters
    ----------
    problem : Problem
        The problem solved.
    var : Variables
        Its free coefficients.
    closest : (float, ndarray) or None
        The closest iterate's (measure, z), or None when no QP gave a solution.
    iterations : int
        QPs run.
    """
    if closest is None:
        return InfeasibleError(f"no QP solution in {iterations} iterations", kind="separation")
    _, z = closest
    traj = Trajectory(problem, var.coef(z))
    cert = certify(traj)
    sep_short = (problem.eps - cert.min_separation) / problem.eps
    obs_short = -np.inf
    if cert.obstacle_index >= 0 and cert.obstacle_clearance < 0:
        obs_short = -cert.obstacle_clearance / problem.obstacles[cert.obstacle_index].radius
    if cert.min_separation < problem.eps and sep_short >= obs_short:
        i, j = cert.pair
        left = problem.eps - cert.min_separation
        norm = "" if problem.ellipsoid is None else f" in the ellipsoid norm (axis scales {list(problem.ellipsoid)})"
        return InfeasibleError(
            f"no certified solution after {iterations} iterations: vehicles {i} and {j} come within "
            f"{cert.min_separation:.6g} of each other{norm} at t = {cert.time:.4g} s, {left:.3g} short of eps = "
            f"{problem.eps:g}; {_separation_hint(problem, cert)}",
            kind="separation",
            pair=(i, j),
            time=cert.time,
            violation=left,
            solution=traj,
        )
    if obs_short > -np.inf:
        k, v = cert.obstacle_index, cert.obstacle_vehicle
        o = problem.obstacles[k]
        left = -cert.obstacle_clearance
        return InfeasibleError(
            f"no certified solution after {iterations} iterations: vehicle {v} comes within {o.radius - left:.6g} m "
            f"of obstacle {k} ({o.describe()}) at t = {cert.obstacle_time:.4g} s, {left:.3g} m inside it; "
            f"{_region_hint(cert, problem)}try moving the obstacle (or a smaller radius), a larger T or a larger K",
            kind="obstacle",
            vehicle=v,
            obstacle=k,
            time=cert.obstacle_time,
            violation=left,
            solution=traj,
        )
    limits: tuple[tuple[InfeasibleKind, str, str, float | None, float, int, float], ...] = (
        ("speed", "speed", "v_max", problem.v_max, cert.max_speed, cert.speed_vehicle, cert.speed_time),
        ("accel", "acceleration", "a_max", problem.a_max, cert.max_accel, cert.accel_vehicle, cert.accel_time),
    )
    for kind, what, limit_name, limit, value, vehicle, when in limits:
        if limit is not None and value > limit:
            return InfeasibleError(
                f"no certified solution: vehicle {vehicle} reaches {what} {value:.6g} > {limit_name} "
                f"{limit:g} at t = {when:.4g} s",
                kind=kind,
                vehicle=vehicle,
                time=when,
                violation=value - limit,
                solution=traj,
            )
    if cert.region_vehicle >= 0 and cert.region_violation > 0:
        return InfeasibleError(
            f"no certified solution: vehicle {cert.region_vehicle} leaves its region by "
            f"{cert.region_violation:.3g} at t = {cert.region_time:.4g} s",
            kind="region",
            vehicle=cert.region_vehicle,
            time=cert.region_time,
            violation=cert.region_violation,
            solution=traj,
        )
    return InfeasibleError(
        f"no certified solution within {iterations} iterations (the closest iterate: {cert.describe()})",
        kind="max_iter",
        solution=traj,
    )


def _separation_hint(problem: Problem, cert: Certificate) -> str:
    """What to relax for a pair that stays short: the region that holds a vehicle back, when one does."""
    hint = "try a larger T, a larger K or a smaller eps"
    region = _region_hint(cert, problem)
    if region:
        return region + hint
    if problem.obstacles and cert.obstacle_clearance < _TOUCH * problem.eps:
        return (
            f"vehicle {cert.obstacle_vehicle} is held at obstacle {cert.obstacle_index}'s surface: move that "
            f"obstacle, or {hint}"
        )
    return hint


def _region_hint(cert: Certificate, problem: Problem) -> str:
    """The hint that the closest iterate rides a region's bound (relax that region), or "" when it does not."""
    if cert.region_vehicle >= 0 and cert.region_violation > -_TOUCH * problem.eps:
        # The closest iterate rides a region's bound (its rows keep MARGIN inside): the box blocks the way.
        return (
            f"vehicle {cert.region_vehicle} rides its region's bound (at t = {cert.region_time:.4g} s): "
            "relax that region, or "
        )
    return ""
