"""A replan's time budget: the measured times of its parts, by problem size, and the estimates it starts them by.

A replan with a deadline starts a part only when it is expected to end in time, the fallback's
own time left after it (:func:`frpqp.replan`). Every such part is measured here under one key,
the problem's size (vehicles, axes, K, zones or not, from rest or not), and by kind:

- ``"brake"``: a whole brake and hold (:func:`~frpqp.hybrid.brake.brake`: every braking time tried,
  their certificates);
- ``"certify"``: a certificate (:func:`timed_certify`);
- ``"screen"``: the sampled screen of the rest of a plan (:func:`timed_screen`);
- ``"warm"``, ``"cold"``: a solve's setup and first QP from a warm / cold start.

:func:`estimate` is the last measured time of that kind and size. A size never measured is
estimated from the measured ones: the largest of the same vehicles, axes and K (the other flags),
else the nearest number of vehicles measured, scaled (:func:`_scale`); None only when nothing of
that kind was ever measured. Every estimate is taken :data:`OVER` times longer by the accounting.
:func:`timed_certify` and :func:`timed_screen` are the replan's two checks, timed.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..arrays import Array
from ..plan.certificate import FIRST_RADIUS, certify
from ..problem import Problem
from ..solution import Certificate
from ..trajectory import Trajectory
from .sampled import sampled_screen

__all__ = ["OVER", "KINDS", "size", "record", "measured", "estimate", "timed_certify", "timed_screen"]

OVER = 1.25
"""The deadline's accounting takes every measured time (a QP, a brake, a certificate) this much longer.

The next QP of a solve is expected to take as long as the longest of the last few, the brake as
long as the last one of its size; one QP to the next varies by up to about a fifth (measured at
N = 100, one QP after another)."""

KINDS = ("brake", "certify", "screen", "warm", "cold")

Size = tuple[int, int, int, bool, bool]  # vehicles, axes, K, zones or not, from rest or not

_TIMES: dict[tuple[str, Size], float] = {}  # the last measured time (s) by kind and size


def size(problem: Problem) -> Size:
    """The budget's key of a problem: (vehicles, axes, K, zones or not, from rest or not).

    Parameters
    ----------
    problem : Problem
        The problem (its initial configuration: from rest when its v and a are 0).
    """
    init = problem.initial
    rest = not (np.any(init.v) or np.any(init.a))
    return (problem.n_vehicles, problem.dim, problem.K, bool(problem.obstacles), rest)


def record(kind: str, problem: Problem, seconds: float) -> None:
    """Remember that a part of this kind took ``seconds`` for this problem's size.

    Parameters
    ----------
    kind : str
        One of :data:`KINDS`.
    problem : Problem
        The problem it ran for.
    seconds : float
        Its wall time.
    """
    _TIMES[(kind, size(problem))] = float(seconds)


def measured(kind: str, problem: Problem) -> float | None:
    """The last measured time (s) of this kind for this problem's size; None if never.

    Parameters
    ----------
    kind : str
        One of :data:`KINDS`.
    problem : Problem
        The problem.
    """
    return _TIMES.get((kind, size(problem)))


def estimate(kind: str, problem: Problem) -> float | None:
    """The expected time (s) of a part of this kind for this problem: measured, else from the sizes measured.

    The size's own measurement; else the largest measured of the same vehicles, axes and K (zones or
    not, from rest or not); else the nearest number of vehicles measured (the largest of its times),
    scaled by :func:`_scale`. None when nothing of this kind has been measured.

    Parameters
    ----------
    kind : str
        One of :data:`KINDS`.
    problem : Problem
        The problem.
    """
    key = size(problem)
    own = measured(kind, problem)
    if own is not None:
        return own
    near = [(s, t) for (k, s), t in _TIMES.items() if k == kind]
    if not near:
        return None
    alike = [t for s, t in near if s[:3] == key[:3]]
    if alike:
        return max(alike)
    n = key[0]
    closest = min(abs(math.log(n / s[0])) for s, _ in near)
    return max(t * _scale(s, key) for s, t in near if abs(math.log(n / s[0])) == closest)


def _scale(measured_size: Size, size: Size) -> float:
    """How much longer a part of ``size`` takes than one of ``measured_size``: an upper estimate.

    The parts cost between linear and quadratic in the vehicles (their rows, their pairs) and linear
    in the axes and coefficients: the vehicles' ratio r gives max(r, r**2) (the larger of the two
    growths either way), times the ratio of D (K + 1).
    """
    r = size[0] / measured_size[0]
    return max(r, r * r) * (size[1] * (size[2] + 1)) / (measured_size[1] * (measured_size[2] + 1))


def timed_certify(traj: Trajectory, pairs: Array | None = None) -> Certificate:
    """:func:`~frpqp.plan.certificate.certify`, its time measured (kind ``"certify"``).

    Parameters
    ----------
    traj : Trajectory
        The trajectories to certify.
    pairs : ndarray of int, shape (P, 2), optional
        The pairs the certificate would cull first (the sampled screen's,
        :func:`~frpqp.hybrid.sampled.sampled_screen`): certified over them, the certificate's own
        culling is not computed again; where the least separation lies beyond that culling's radius,
        the certificate over every pair (its culling widened).
    """
    t0 = time.perf_counter()
    cert = certify(traj) if pairs is None else certify(traj, pairs)
    n = traj.problem.n_vehicles
    if pairs is not None and cert.min_separation > traj.problem.eps * FIRST_RADIUS and len(pairs) < n * (n - 1) // 2:
        cert = certify(traj)  # (the pairs left out are proved only that radius apart)
    record("certify", traj.problem, time.perf_counter() - t0)
    return cert


def timed_screen(traj: Trajectory) -> tuple[tuple[str, bool] | None, Array | None]:
    """:func:`~frpqp.hybrid.sampled.sampled_screen`, its time measured (kind ``"screen"``).

    Parameters
    ----------
    traj : Trajectory
        The rest of a plan, screened against its problem's eps and obstacles.

    Returns
    -------
    breach : (str, bool) or None
        A bound broken at a sample (why, deep), or None.
    pairs : ndarray of int, shape (P, 2), or None
        The pairs the screen culled, for :func:`timed_certify`.
    """
    t0 = time.perf_counter()
    got = sampled_screen(traj)
    record("screen", traj.problem, time.perf_counter() - t0)
    return got
