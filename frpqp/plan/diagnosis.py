"""Why no certified solution was found: the closest iterate's worst violation, in words."""

from __future__ import annotations

from typing import Any

from numpy.typing import NDArray

from ..errors import InfeasibleError
from ..problem import Problem
from ..trajectory import Trajectory
from .certificate import certify
from .variables import Variables

__all__ = ["diagnose"]

Array = NDArray[Any]  # float arrays, and int index arrays alike


def diagnose(problem: Problem, var: Variables, closest: tuple[float, Array] | None,
                iterations: int) -> InfeasibleError:
    """The :class:`~frpqp.errors.InfeasibleError` to raise: the closest iterate's worst violation, named."""
    if closest is None:
        return InfeasibleError(f"no QP solution in {iterations} iterations", kind="separation")
    _, z = closest
    traj = Trajectory(problem, var.coef(z))
    cert = certify(traj)
    if cert.min_separation < problem.eps:
        i, j = cert.pair
        left = problem.eps - cert.min_separation
        return InfeasibleError(
            f"no certified solution after {iterations} iterations: vehicles {i} and {j} come within "
            f"{cert.min_separation:.6g} of each other at t = {cert.time:.4g} s, {left:.3g} short of eps = "
            f"{problem.eps:g}; try a larger T, a larger K or a smaller eps",
            kind="separation", pair=(i, j), time=cert.time, violation=left, solution=traj,
        )
    for kind, what, limit_name, limit, value, vehicle, when in (
        ("speed", "speed", "v_max", problem.v_max, cert.max_speed, cert.speed_vehicle, cert.speed_time),
        ("accel", "acceleration", "a_max", problem.a_max, cert.max_accel, cert.accel_vehicle, cert.accel_time),
    ):
        if limit is not None and value > limit:
            return InfeasibleError(
                f"no certified solution: vehicle {vehicle} reaches {what} {value:.6g} > {limit_name} "
                f"{limit:g} at t = {when:.4g} s",
                kind=kind, vehicle=vehicle, time=when, violation=value - limit, solution=traj,
            )
    if cert.region_vehicle >= 0 and cert.region_violation > 0:
        return InfeasibleError(
            f"no certified solution: vehicle {cert.region_vehicle} leaves its region by "
            f"{cert.region_violation:.3g} at t = {cert.region_time:.4g} s",
            kind="region", vehicle=cert.region_vehicle, time=cert.region_time,
            violation=cert.region_violation, solution=traj,
        )
    return InfeasibleError(
        f"no certified solution within {iterations} iterations (the closest iterate: {cert.describe()})",
        kind="max_iter", solution=traj,
    )
