"""Sampled screens of trajectories: a bound broken at a sample is broken, before any exact certificate.

Used by :func:`frpqp.replan` to answer "the rest of the plan does not certify" without the exact
certificate when samples already show a breach (most replans from a measured state), and to find
the vehicles a local replan re-solves.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.polynomial import legendre as L
from scipy.spatial import cKDTree

from ..arrays import Array
from ..plan.certificate import FIRST_RADIUS, separation_series
from ..plan.culling import near_pairs_of
from ..trajectory import Trajectory

__all__ = ["SAMPLES", "sampled_breach", "sampled_screen", "closest"]


SAMPLES = 64  # times at which the rest of a plan is screened before it is certified

_DENSE = 64  # up to this many vehicles every pair is screened at every sample (beyond: culled first)


def sampled_breach(traj: Trajectory) -> tuple[str, bool] | None:
    """A separation or zone bound the trajectory breaks at one of :data:`SAMPLES` times, or None.

    (why, deep): ``deep`` when a vehicle runs more than half a zone's radius into it there. A breach
    at a sample is a breach: the trajectory cannot certify. None says nothing: certify it. The
    samples are the times k T / SAMPLES, k = 1 .. SAMPLES (one Vandermonde matrix per degree).

    Parameters
    ----------
    traj : Trajectory
        The trajectories to screen (the rest of a plan), against its problem's eps and obstacles.
    """
    return sampled_screen(traj)[0]


def sampled_screen(traj: Trajectory) -> tuple[tuple[str, bool] | None, Array | None]:
    """:func:`sampled_breach`, and the pairs its screen culled (for the certificate), or None.

    A group of more than 64 vehicles is screened on the pairs that :func:`~frpqp.plan.certificate.certify`
    certifies first: those that may come within eps times
    :data:`~frpqp.plan.certificate.FIRST_RADIUS` (a pair left out stays that far apart at all
    times, so a pair closer than eps at a sample is among them). ``certify(traj, pairs)`` over them is
    the certificate of ``traj`` whenever its least separation is within that radius. The pairs are
    None where the screen did not cull (a smaller group, or a zone's breach found first).

    Parameters
    ----------
    traj : Trajectory
        The trajectories to screen (the rest of a plan), against its problem's eps and obstacles.

    Returns
    -------
    breach : (str, bool) or None
        As :func:`sampled_breach` returns it.
    pairs : ndarray of int, shape (P, 2), or None
        The culled pairs.
    """
    pr = traj.problem
    series = traj.series[0]
    pos = np.einsum("mk,ndk->mnd", _vander(series.shape[-1]), series)  # (M, N, D)
    worst: tuple[float, str] | None = None
    deep = False
    pairs = None
    for k, ob in enumerate(pr.obstacles):
        gap = ob.distance(pos) - ob.radius  # (M, N)
        m, i = (int(x) for x in np.unravel_index(int(np.argmin(gap)), gap.shape))
        if gap[m, i] < 0:
            deep = deep or bool(gap[m, i] < -0.5 * ob.radius)
            worst = worst or (float(gap[m, i]), f"vehicle {i} would enter zone {k} at +{_time(pr.T, m):.3g} s")
    if pr.n_vehicles > 1 and worst is None:  # (a zone's breach is the answer already)
        q = pos if pr.ellipsoid is None else pos / np.asarray(pr.ellipsoid)
        if pr.n_vehicles <= _DENSE:
            d, i, j, m = closest(q)
        else:
            pairs = near_pairs_of(separation_series(traj), pr.eps * FIRST_RADIUS)
            d, i, j, m = _closest_among(q, pairs)
        if d < pr.eps:
            worst = (d, f"vehicles {i} and {j} would come {d:.3g} apart at +{_time(pr.T, m):.3g} s")
    return (None if worst is None else (worst[1], deep)), pairs


def _time(T: float, m: int) -> float:
    """The time of sample m (s)."""
    return T * (m + 1) / SAMPLES


@lru_cache(maxsize=16)
def _vander(n: int) -> Array:
    """(SAMPLES, n): the Legendre polynomials P_0 .. P_{n-1} at the samples' x = 2 k / SAMPLES - 1 (read-only).

    Sample-major in memory (legvander's own layout, a transposed view): the positions evaluated
    with it come out sample-fastest, the layout the pair distances of :func:`closest` run fast on
    (a row-major matrix made them several times slower).
    """
    x = 2.0 * np.arange(1, SAMPLES + 1) / SAMPLES - 1.0
    v = np.ascontiguousarray(L.legvander(x, n - 1).T)
    v.setflags(write=False)
    return v.T


@lru_cache(maxsize=16)
def _upper(n: int) -> tuple[Array, Array]:
    """The pairs i < j of n vehicles (``np.triu_indices(n, 1)``, read-only)."""
    iu = np.triu_indices(n, 1)
    for a in iu:
        a.setflags(write=False)
    return iu


def _closest_among(q: Array, pairs: Array) -> tuple[float, int, int, int]:
    """:func:`closest` among the given pairs (culled: those that may come near); inf without.

    Ties go to the earliest sample, then the lowest pair.
    """
    if not len(pairs):
        return (np.inf, -1, -1, -1)
    pairs = pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]
    diff = q[:, pairs[:, 0]] - q[:, pairs[:, 1]]  # (M, P, D)
    dist = np.sqrt(np.einsum("mpd,mpd->mp", diff, diff))
    m, k = (int(x) for x in np.unravel_index(int(np.argmin(dist)), dist.shape))
    return float(dist[m, k]), int(pairs[k, 0]), int(pairs[k, 1]), m


def closest(q: Array) -> tuple[float, int, int, int]:
    """The closest pair over samples q (M, N, D): (distance, i, j, sample).

    Parameters
    ----------
    q : ndarray, shape (M, N, D)
        Positions of N vehicles at M sample times.
    """
    m_count, n, _ = q.shape
    if n <= _DENSE:
        d2 = np.sum((q[:, :, None, :] - q[:, None, :, :]) ** 2, axis=-1)
        iu = _upper(n)
        flat = d2[:, iu[0], iu[1]]
        m, k = (int(x) for x in np.unravel_index(int(np.argmin(flat)), flat.shape))
        return float(np.sqrt(flat[m, k])), int(iu[0][k]), int(iu[1][k]), m
    best: tuple[float, int, int, int] = (np.inf, -1, -1, -1)
    for m in range(m_count):
        dist, idx = cKDTree(q[m]).query(q[m], k=2)
        i = int(np.argmin(dist[:, 1]))
        if dist[i, 1] < best[0]:
            j = int(idx[i, 1])
            best = (float(dist[i, 1]), min(i, j), max(i, j), m)
    return best
