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
at, and culls again only once the vehicles moved so far that the pad no longer covers them:

- the screen (:meth:`screen_near`) grids only the kept pairs, a superset of the pairs within the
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

from ..arrays import Array
from ..problem import Problem
from ..solution import Certificate
from ..trajectory import Trajectory
from .certificate import certify, separation_series
from .culling import ALL_PAIRS, near_pairs_of
from .rows import DIPS
from .screening import Grid, Screen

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
    """Pairs culled at ``radius`` at a reference series, and whether they still cover ``need``."""

    def __init__(self, radius: float) -> None:
        self.radius = radius
        self.pairs: Array | None = None
        self.ref: Array | None = None
        self.culls = 0  # how many times the pairs were culled anew

    def reach(self, series: Array) -> float:
        """How far apart every pair outside :attr:`pairs` is proved to be for ``series`` (-inf: none kept)."""
        if self.ref is None or self.ref.shape != series.shape:
            return -np.inf
        d = moved(series, self.ref)
        top = np.partition(d, -2)[-2:] if d.size >= 2 else d
        return self.radius - float(top.sum())

    def pairs_for(self, series: Array, need: float) -> Array:
        """The kept pairs, culled anew first when the others are no longer proved ``need`` apart."""
        if self.pairs is None or self.reach(series) < need:
            self.pairs = near_pairs_of(series, self.radius)
            self.ref = series.copy()
            self.culls += 1
        return self.pairs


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
        self.active = n * (n - 1) // 2 > ALL_PAIRS  # small groups: every pair, no culling to save
        eps = problem.eps
        self._screen = _Culled(near + _SCREEN_PAD * eps)
        self._cert = _Culled(_CERT_RADIUS * eps)
        self.full_certificates = 0  # certificates that needed every pair after all

    def screen_near(self, series: Array, z: Array) -> tuple[Array, Screen]:
        """The pairs that may come near at iterate z (scaled series ``series``), and the grid's screen of them.

        The pairs are a superset of those the boxes cannot prove ``near`` apart.

        Parameters
        ----------
        series : ndarray, shape (N, D, n)
            Legendre series in x of the iterate's positions (in the separation norm's coordinates).
        z : ndarray, shape (N, D, nz)
            Free coefficients of the iterate.
        """
        if not self.active:
            cand = near_pairs_of(series, self.near)
        else:
            cand = self._screen.pairs_for(series, self.near)
        return cand, self.grid.screen(z, cand, DIPS)

    def certify(self, traj: Trajectory) -> Certificate:
        """The certificate of ``traj``: the one :func:`~frpqp.plan.certificate.certify` gives, for every pair.

        Parameters
        ----------
        traj : Trajectory
            The trajectories to certify (of this solve's problem).
        """
        if not self.active:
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
