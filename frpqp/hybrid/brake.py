"""The fallback of a replan: a certified brake and hold, and the certificates' time it must reserve.

:func:`brake` brings every vehicle to rest from its state at the point where stopping costs the
least energy, within one of a few braking times, the first whose minimum-energy stop certifies.
Its end configuration is at rest: holding it keeps the separation and clearance its certificate
states at its end. A replan's solve stops in time for its fallback: :func:`brake_time` is the
last brake's own time (its stop points tried, its certificates) from a problem of that size, and
:func:`timed_certify` certifies and remembers how long a certificate of that size took
(:func:`certify_time`), for the last iterate's.
"""

from __future__ import annotations

import time

import numpy as np

from ..api import solve_problem
from ..arrays import Array
from ..basis import basis
from ..errors import InfeasibleError, InputError, SolverError
from ..plan.certificate import certify
from ..problem import Configuration, Problem
from ..solution import Certificate, Solution
from ..trajectory import Trajectory

__all__ = ["brake", "brake_time", "timed_certify", "certify_time"]

# braking times tried, in units of the reference time; the hard stops last, for dense traffic whose
# gentler stops' rest points come closer than eps
_BRAKE_FACTORS = (1.0, 0.5, 2.0, 0.25, 4.0, 0.125, 8.0, 0.0625, 0.03125)

_CERT_TIME: dict[tuple[int, int, int, bool], float] = {}  # the last certificate's time by problem size

_BRAKE_TIME: dict[tuple[int, int, int, bool, bool], float] = {}  # the last brake's time by size, and at rest or not


def _size(problem: Problem) -> tuple[int, int, int, bool]:
    return (problem.n_vehicles, problem.dim, problem.K, bool(problem.obstacles))


def timed_certify(traj: Trajectory) -> Certificate:
    """:func:`~frpqp.plan.certificate.certify`, its time remembered for problems of that size.

    Parameters
    ----------
    traj : Trajectory
        The trajectories to certify.
    """
    t0 = time.perf_counter()
    cert = certify(traj)
    _CERT_TIME[_size(traj.problem)] = time.perf_counter() - t0
    return cert


def certify_time(problem: Problem) -> float:
    """The last certificate's time (s) of a problem of this size (vehicles, axes, K, zones or not); 0 if none.

    Parameters
    ----------
    problem : Problem
        The problem.
    """
    return _CERT_TIME.get(_size(problem), 0.0)


def _brake_key(problem: Problem) -> tuple[int, int, int, bool, bool]:
    init = problem.initial
    return (*_size(problem), not (np.any(init.v) or np.any(init.a)))


def brake_time(problem: Problem) -> float | None:
    """The last :func:`brake`'s time (s) from a problem of this size, at rest or not; None before the first.

    The whole brake without its solve: every braking time tried (most of them, in dense traffic, with
    stop points closer than eps, refused as the problem is built) and the certificates.

    Parameters
    ----------
    problem : Problem
        The problem braked from.
    """
    return _BRAKE_TIME.get(_brake_key(problem))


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
            _BRAKE_TIME[_brake_key(problem)] = time.perf_counter() - t0
            return Solution(problem=pb, coef=traj.coef, certificate=cert, status="converged", backend="none")
        candidates.append(pb)
    _BRAKE_TIME[_brake_key(problem)] = time.perf_counter() - t0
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
