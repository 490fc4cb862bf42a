"""Screens and certificates of successive iterates that redo the culling only where vehicles moved far.

Between SCP iterations of a large group most of the work of a screen or a certificate is finding
which pairs can come near at all: swept boxes of every path and a k-d tree per time window
(:mod:`frpqp.plan.culling`), and, for the certificate, a second round once the minimum found lies
beyond the culling radius. Successive iterates move little. Legendre polynomials are bounded by
one on [-1, 1], so the coefficient differences of a vehicle's position series bound, for all t,
how far it moved since a reference iterate::

    ||p_i(t) - p_i^ref(t)||  <=  delta_i = sqrt(sum_d (sum_k |c_idk - c^ref_idk|)^2)

A pair culled at radius r at the reference is then at least ``r - delta_i - delta_j`` apart now.
:class:`Incremental` keeps the pairs culled at a padded radius and the reference they were culled
at, and culls again only once the vehicles moved so far that the pad no longer covers them (only
the vehicles that moved far, see :class:`_Culled`):

- the screen grids only the kept pairs (:meth:`pairs_near`), a superset of the pairs within the
  loop's near radius;
- the certificate (:meth:`certify`) is :func:`~frpqp.plan.certificate.certify` of the kept pairs,
  whose contract (the others proved apart) the movement bound gives: when the minimum it finds is
  no larger than what every other pair is proved to keep, it is the minimum over all pairs and the
  certificate is the one ``certify(traj)`` gives (tests compare the two); otherwise the full
  certificate is computed.

Groups small enough to check every pair (:data:`~frpqp.plan.culling.ALL_PAIRS`) skip all this.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from ..arrays import Array
from ..problem import Problem
from ..solution import Certificate
from ..trajectory import Trajectory
from .certificate import certify, separation_series
from .culling import ALL_PAIRS, all_pairs, near_pairs_of, swept_boxes
from .screening import Grid

__all__ = ["Incremental", "moved"]


_SCREEN_PAD = 0.1  # the screen's pairs are culled this many eps beyond the loop's near radius
_CERT_RADIUS = 1.5  # the certificate's pairs are culled at this many eps
_CERT_KEEP = 1.05  # ... and kept while every other pair is proved this many eps apart
_ROUND = 1e-9  # relative pad on the movement bounds (their own rounding)


def moved(series: Array, ref: Array) -> Array:
    """For all t, how far each vehicle moved between two Legendre position series (N, D, n): (N,) bounds.

    Parameters
    ----------
    series, ref : ndarray, shape (N, D, n)
        The two Legendre position series.
    """
    per_axis = np.abs(series - ref).sum(axis=2)  # |P_k| <= 1 on [-1, 1]
    return np.sqrt(np.einsum("nd,nd->n", per_axis, per_axis)) * (1.0 + _ROUND)


class _Culled:
    """Pairs culled at ``radius``, each vehicle's reference series, and whether they still cover ``need``.

    Every pair left out is at least ``radius - delta_i - delta_j`` apart, delta the vehicles'
    movement bounds since their own references. When that no longer proves ``need``, only the
    vehicles that moved more than half the pad ``radius - need`` are culled again, against every
    vehicle at ``radius`` plus half the pad (the partners' own movement since their references),
    and take their current series as reference; the others keep theirs. The whole group is
    culled again once more than half of it moved.
    """

    def __init__(self, radius: float) -> None:
        self.radius = radius
        self.pairs: Array | None = None
        self.ref: Array | None = None
        self.culls = 0  # how many times the pairs were culled anew (in part or whole)
        self.partial = 0  # ... of which in part

    def reach(self, series: Array) -> float:
        """How far apart every pair outside :attr:`pairs` is proved to be for ``series`` (-inf: none kept)."""
        if self.ref is None or self.ref.shape != series.shape:
            return -np.inf
        d = moved(series, self.ref)
        top = np.partition(d, -2)[-2:] if d.size >= 2 else d
        return self.radius - float(top.sum())

    def pairs_for(self, series: Array, need: float) -> Array:
        """The kept pairs, culled anew first (in part) when the others are no longer proved ``need`` apart."""
        if self.pairs is not None and self.reach(series) >= need:
            return self.pairs
        self.culls += 1
        n = series.shape[0]
        half = 0.5 * (self.radius - need)
        if self.pairs is not None and self.ref is not None and self.ref.shape == series.shape and half > 0:
            d = moved(series, self.ref)
            far = d > half
            if 0 < far.sum() <= n // 2:
                self.partial += 1
                some = np.flatnonzero(far)
                fresh = _near_pairs_with(series, some, self.radius + half)
                keep = self.pairs[~(far[self.pairs[:, 0]] | far[self.pairs[:, 1]])]
                key = np.unique(np.concatenate([keep[:, 0] * n + keep[:, 1], fresh[:, 0] * n + fresh[:, 1]]))
                self.pairs = np.stack([key // n, key % n], axis=1)
                self.ref[some] = series[some]
                return self.pairs
        self.pairs = near_pairs_of(series, self.radius)
        self.ref = series.copy()
        return self.pairs


def _near_pairs_with(series: Array, some: Array, radius: float) -> Array:
    """Pairs (i < j, sorted) with i or j in ``some`` whose swept boxes come closer than ``radius`` in a window."""
    n = series.shape[0]
    lower, upper = swept_boxes(series)
    center, halfw = 0.5 * (lower + upper), 0.5 * (upper - lower)
    keys: list[Array] = []
    for w in range(center.shape[1]):  # one vectorised tree query per window, as culling.near_pairs
        c, hw = center[:, w], halfw[:, w]
        reach = radius + 2.0 * float(np.max(np.linalg.norm(hw, axis=1)))
        found = cKDTree(c[some]).sparse_distance_matrix(cKDTree(c), reach, output_type="ndarray")
        i, j = some[found["i"]], found["j"].astype(np.int64)
        gap = np.maximum(np.abs(c[i] - c[j]) - hw[i] - hw[j], 0.0)
        close = (np.einsum("pd,pd->p", gap, gap) < radius**2) & (i != j)
        keys.append(np.minimum(i, j)[close] * n + np.maximum(i, j)[close])
    key = np.unique(np.concatenate(keys)) if keys else np.empty(0, dtype=np.int64)
    return np.stack([key // n, key % n], axis=1)


class Incremental:
    """The loop's screens and certificates of successive iterates, culling again only where needed.

    Parameters
    ----------
    problem : Problem
    grid : Grid
        The loop's screening grid.
    near : float
        Pairs closer than this at an iterate get rows (the loop's near radius).
    """

    def __init__(self, problem: Problem, grid: Grid, near: float) -> None:
        self.problem = problem
        self.grid = grid
        self.near = near
        n = problem.n_vehicles
        # a small group's pairs, every pair (no culling to save, no positions needed); None: culled
        self.every_pair: Array | None = None if n * (n - 1) // 2 > ALL_PAIRS else all_pairs(n)
        eps = problem.eps
        self._screen = _Culled(near + _SCREEN_PAD * eps)
        self._cert = _Culled(_CERT_RADIUS * eps)
        self.full_certificates = 0  # certificates that needed every pair after all

    @property
    def active(self) -> bool:
        """Whether pairs are culled (a group too large to screen and certify every pair)."""
        return self.every_pair is None

    def pairs_near(self, series: Array) -> Array:
        """The pairs the loop screens at an iterate (culled again first where vehicles moved far).

        Parameters
        ----------
        series : ndarray, shape (N, D, n)
            Legendre series in x of the iterate's positions (in the separation norm's coordinates).
        """
        if self.every_pair is not None:
            return self.every_pair
        return self._screen.pairs_for(series, self.near)

    def certify(self, traj: Trajectory) -> Certificate:
        """The certificate of ``traj``: the one :func:`~frpqp.plan.certificate.certify` gives, for every pair.

        Parameters
        ----------
        traj : Trajectory
            The trajectories to certify (of this solve's problem).
        """
        if self.every_pair is not None:
            return certify(traj)
        series = separation_series(traj)
        eps = self.problem.eps
        pairs = self._cert.pairs_for(series, _CERT_KEEP * eps)
        reach = self._cert.reach(series)
        cert = certify(traj, pairs)
        if cert.min_separation <= reach * (1.0 - _ROUND):
            return cert  # every pair left out is at least reach apart: the minimum is this one
        self.full_certificates += 1
        return certify(traj)
