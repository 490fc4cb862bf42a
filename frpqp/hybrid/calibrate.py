"""Calibration before a flight: the times a replan's deadline is budgeted by, measured before takeoff.

A flight computer calibrates before takeoff: :func:`calibrate` times the parts of a replan of a
plan's size (a brake and hold, the sampled screen and the certificate of the rest, a solve's
setup and first QP from a warm and a cold start) into :mod:`~frpqp.hybrid.budget`, so that the
flight's first replans start what fits their deadline by measured times, not by none.
:func:`~frpqp.hybrid.inflight.simulate_inflight` calls it before t = 0, outside any latency.
"""

from __future__ import annotations

import time

import numpy as np

from ..api import solve_problem
from ..errors import InfeasibleError, InputError, SolverError
from ..obstacles import Sphere
from ..problem import Configuration, Problem, _number
from ..trajectory import Trajectory
from . import budget
from .brake import accel_scale, brake
from .budget import timed_certify, timed_screen
from .rest import rest_problem

__all__ = ["calibrate"]


class _Once(Exception):
    """Raised from a timed solve's callback after its first QP."""


def calibrate(plan: Trajectory, t: float | None = None, *, a_ref: float | None = None) -> None:
    """Measure, before a flight, the times the deadlines of this plan's replans are budgeted by.

    A flight computer calibrates before takeoff: from the plan's state at ``t`` (moving) and from rest
    at its positions there, without a zone and with one far from every path, it times a brake and
    hold, the sampled screen and the certificate of the rest of the plan, and a solve's setup and
    first QP from a warm and from a cold start (stopped after it), each of this plan's size
    (:mod:`~frpqp.hybrid.budget`). Nothing else is kept: the answers are dropped.

    Parameters
    ----------
    plan : Solution or Trajectory
        The plan to be flown.
    t : float, optional
        The plan's time whose state is braked and solved from (default mid-plan).
    a_ref : float, optional
        The braking acceleration scale (default the plan's own, as :func:`frpqp.replan` takes it).
    """
    if not isinstance(plan, Trajectory):
        raise InputError(f"plan: expected a frpqp Solution or Trajectory, got {type(plan).__name__}")
    t = 0.5 * plan.T if t is None else _number(t, "t")
    if not 0.0 <= t < plan.T:
        raise InputError(f"t: expected a time of the plan before its end, in [0, {plan.T:g}), got {t:g}")
    a_ref = accel_scale(plan) if a_ref is None else a_ref
    rows = np.arange(plan.n_vehicles)
    rest = Configuration(plan.position(t))
    for zones in ((), (_far_zone(plan),)):
        for state in (None, rest):
            problem, warm, _, _ = rest_problem(plan, t, rows, state, None, None, zones)
            _, pairs = timed_screen(warm)
            timed_certify(warm, pairs)
            brake(problem, a_ref=a_ref)
            for cold in (False, True):
                _first_qp(problem, warm, cold)


def _first_qp(problem: Problem, warm: Trajectory, cold: bool) -> None:
    """A solve's setup and first QP from ``warm`` or a cold start, timed (kinds "warm", "cold"), then stopped.

    Nothing is timed when the cold start's first point answers without a QP.
    """
    t0 = time.perf_counter()

    def once(iteration: int, traj: Trajectory) -> None:
        budget.record("cold" if cold else "warm", problem, time.perf_counter() - t0)
        raise _Once

    try:
        solve_problem(problem, warm_start=None if cold else warm, callback=once)
    except (_Once, InfeasibleError, SolverError):
        pass


def _far_zone(plan: Trajectory) -> Sphere:
    """A zone of the plan's axes beyond every position it flies (for timing a problem with a zone)."""
    pos = plan.position(np.linspace(0.0, plan.T, 17)).reshape(-1, plan.dim)
    lo, hi = pos.min(axis=0), pos.max(axis=0)
    radius = 0.1 * float(np.max(hi - lo)) + plan.problem.eps
    center = hi + 2.0 * radius
    return Sphere(center, radius)
