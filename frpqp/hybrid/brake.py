"""The fallback of a replan: a certified brake and hold, and the certificates' time it must reserve.

:func:`brake` brings every vehicle to rest from its state at the point where stopping costs the
least energy, within one of a few braking times, the first whose minimum-energy stop certifies.
Its end configuration is at rest: holding it keeps the separation and clearance its certificate
states at its end. A replan's solve stops in time for its fallback: every brake's time (its stop
points tried, its certificates) is measured by :mod:`~frpqp.hybrid.budget` (kind ``"brake"``).
:func:`accel_scale` is the braking acceleration of a plan's own size.
"""

from __future__ import annotations

import time

import numpy as np

from ..api import solve_problem
from ..arrays import Array
from ..basis import basis
from ..errors import InfeasibleError, InputError, SolverError
from ..problem import Configuration, Problem
from ..solution import Solution
from ..trajectory import Trajectory
from . import budget
from .budget import timed_certify

__all__ = ["brake", "accel_scale"]

# braking times tried, in units of the reference time; the hard stops last, for dense traffic whose
# gentler stops' rest points come closer than eps
_BRAKE_FACTORS = (1.0, 0.5, 2.0, 0.25, 4.0, 0.125, 8.0, 0.0625, 0.03125)


def brake(problem: Problem, a_ref: float | None = None, solve: bool = False) -> Solution | None:
    """A certified brake and hold from ``problem.initial``, or None when none certifies.

    Every vehicle comes to rest at the point where stopping costs the least energy, within a
    braking time of ``1, 0.5, 2, 0.25, 4, 0.125, 8, 1/16, 1/32`` times ``max(0.5 s, 2 v / a_ref)`` (v the largest speed,
    ``a_ref`` the problem's ``a_max`` or the given scale); the first whose minimum-energy stop
    certifies (separation, obstacles, regions, limits) is it. With ``solve``, a solve of the
    shortest admissible stop follows when none of them does.

    Parameters
    ----------
    problem : Problem
        Its initial configuration is the state braked from; its bounds are kept.
    a_ref : float, optional
        The acceleration scale of the braking times (default the problem's ``a_max``).
    solve : bool, default False
        Solve for the shortest admissible stop when no tried braking time certifies.
    """
    t0 = time.perf_counter()
    init = problem.initial
    a_ref = problem.a_max or a_ref or 1.0
    speed = float(np.max(np.linalg.norm(init.v, axis=-1)))
    t_ref = max(0.5, 2.0 * speed / a_ref)  # twice the time a constant a_ref takes to stop
    candidates: list[Problem] = []
    for f in _BRAKE_FACTORS:
        T_b = f * t_ref
        try:
            pb = problem.replace(final=Configuration(_stop_point(init, problem.K, T_b)), T=T_b)
        except InputError:  # stop points too close, in a zone or out of a region
            continue
        b = basis(pb.K, pb.T)
        r = b.boundary_data(init.p, init.v, init.a, pb.final.p, pb.final.v, pb.final.a)
        traj = Trajectory(pb, r @ b.particular.T)
        cert = timed_certify(traj)
        if cert.holds:
            budget.record("brake", problem, time.perf_counter() - t0)
            return Solution(problem=pb, coef=traj.coef, certificate=cert, status="converged", backend="none")
        candidates.append(pb)
    budget.record("brake", problem, time.perf_counter() - t0)
    if solve and candidates:
        try:
            return solve_problem(candidates[0])
        except (InfeasibleError, SolverError):
            return None
    return None


def _stop_point(init: Configuration, K: int, T_b: float) -> Array:
    """Where each vehicle comes to rest after T_b when the end position is free: the energy's minimum."""
    b = basis(K, T_b)
    gram = b.particular.T @ (b.energy_diag[:, None] * b.particular)  # (4, 4): energy of boundary data r
    zero = np.zeros_like(init.p)
    r = b.boundary_data(init.p, init.v, init.a, init.p, zero, zero)
    r3 = -(r[..., :3] @ gram[3, :3]) / gram[3, 3]
    return init.p + init.v * T_b + r3 * T_b**2


def accel_scale(plan: Trajectory) -> float:
    """A braking acceleration of the plan's own size: its largest acceleration, certified or sampled.

    Parameters
    ----------
    plan : Trajectory
        The plan being flown (a Solution: its certificate's largest acceleration).
    """
    cert = getattr(plan, "certificate", None)
    if cert is not None and np.isfinite(cert.max_accel) and cert.max_accel > 0:
        return float(cert.max_accel)
    acc = plan.acceleration(np.linspace(0.0, plan.T, 33))
    return max(float(np.max(np.linalg.norm(acc, axis=-1))), 1e-6)
