"""Cheap per-iteration screening of an iterate on a dense time grid.

Exact certification needs polynomial roots; between SCP iterations a dense grid
is enough to tell whether an iterate is worth certifying and where each pair's
dips are (the moving rows of the next QP go there). Nothing here certifies: the
exact check of :mod:`frpqp.plan.certificate` has the last word.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..arrays import Array
from ..basis import Basis
from ..problem import Problem
from .geometry import geometry

__all__ = ["Grid", "Screen", "PairDistances"]

_CHUNK = 2048  # pairs per chunk of the grid distances (bounds the reused buffers: 2 x chunk x D x G floats)
_OBSTACLE_TIE = 0.25  # a path this many radii from an obstacle's center (or closer) asks for the tie-breaking start
_NO_CLEARANCE = np.empty(0)  # a screen's obstacle records without obstacles (shared, read-only)
_NO_DIPS = np.empty((0, 0))
_NO_CLEARANCE.setflags(write=False)
_NO_DIPS.setflags(write=False)


@dataclass(frozen=True)
class Screen:
    """What the grid sees of an iterate.

    Attributes
    ----------
    min_dist : float
        Smallest pair distance on the grid (in the separation norm: scaled with an ellipsoid).
    pair_min : ndarray, shape (P,)
        Each pair's smallest distance on the grid.
    dips : ndarray, shape (P, n_dips)
        Normalised times of each pair's lowest local minima (parabola-refined).
    feasible : bool
        Separation, regions and limits hold at every grid point.
    over : list of (kind, owners, times)
        Broken regions ("reg": region indices), limits ("lim": vehicles) and obstacles ("obs":
        obstacle pairs q = i M + k) with the normalised grid times of their worst excess.
    obstacle_clear : ndarray, shape (N * M,)
        Each (vehicle i, obstacle k) pair's smallest distance - radius on the grid (q = i M + k).
    obstacle_dips : ndarray, shape (N * M, n_dips)
        Normalised times of each obstacle pair's lowest local minima.
    obstacle_excess : float
        Largest ``radius - distance`` over obstacle pairs and grid points (-inf without obstacles).
    obstacle_bend : ndarray, shape (N,) or None
        Where a vehicle's path comes within a quarter radius of an obstacle's center, that radius (0
        elsewhere): the scale of the tie-breaking first point's bend. None when no path does.
    """

    min_dist: float
    pair_min: Array
    dips: Array
    feasible: bool
    over: list[tuple[str, Array, Array]]
    obstacle_clear: Array = field(default_factory=lambda: _NO_CLEARANCE)
    obstacle_dips: Array = field(default_factory=lambda: _NO_DIPS)
    obstacle_excess: float = float("-inf")
    obstacle_bend: Array | None = None


@dataclass(frozen=True, eq=False)
class PairDistances:
    """The grid distances of some pairs at one iterate (:meth:`Grid.distances`), for its screen to take.

    Attributes
    ----------
    least : float
        The smallest of them (inf without pairs).
    z : ndarray, shape (N, D, nz)
        The iterate.
    pairs : ndarray of int, shape (P, 2)
        The pairs.
    pos : ndarray, shape (N, D, G)
        The positions on the grid.
    padded : ndarray, shape (P, G + 2)
        The distances, edge-padded: a view of the grid's buffer, valid while its ``generation`` is the grid's.
    generation : int
        The grid buffer's generation they were computed in.
    """

    least: float
    z: Array = field(repr=False)
    pairs: Array = field(repr=False)
    pos: Array = field(repr=False)
    padded: Array = field(repr=False)
    generation: int = field(repr=False)


class Grid:
    """Dense uniform grid of normalised times with the iterate-independent parts precomputed.

    Parameters
    ----------
    problem : Problem
    basis : Basis
    c_part : ndarray, shape (N, D, K+1)
        Particular (boundary-condition) part of the input coefficients.
    n_grid : int
        Grid points on [0, 1], end points included.
    """

    def __init__(self, problem: Problem, basis: Basis, c_part: Array, n_grid: int) -> None:
        self.problem = problem
        s, self.psi, psi_v, psi_a = basis.grid(n_grid)
        self.h = s[1] - s[0]
        self.s = s
        phi_p, phi_v, phi_a = basis.input_matrices(s)
        init = problem.initial
        # Kept as (N, D, G), time last: one matmul gives the positions, reductions run along rows.
        self._base = init.p[:, :, None] + init.v[:, :, None] * (problem.T * s) + c_part @ phi_p.T
        self._psi_t = np.ascontiguousarray(self.psi.T)  # (nz, G)
        self.limits = []
        for limit, phi, psi, v0 in ((problem.v_max, phi_v, psi_v, init.v), (problem.a_max, phi_a, psi_a, None)):
            if limit is not None:
                lim_base = np.einsum("gk,ndk->ndg", phi, c_part)
                if v0 is not None:
                    lim_base = lim_base + v0[:, :, None]
                self.limits.append((limit, np.ascontiguousarray(psi.T), lim_base))
        regions = problem.regions
        self.region_vehicle = np.array([r.vehicle for r in regions], dtype=np.int64)
        self.region_lower = np.array([r.lower for r in regions]).reshape(len(regions), 1, problem.dim)
        self.region_upper = np.array([r.upper for r in regions]).reshape(len(regions), 1, problem.dim)
        self._lower_t = self.region_lower.swapaxes(1, 2)  # (R, D, 1): against positions (R, D, G)
        self._upper_t = self.region_upper.swapaxes(1, 2)
        geo = geometry(problem)
        self._inv = None if geo.inv_scale is None else geo.inv_scale[:, None]  # (D, 1): the separation norm
        self.n_obstacles = geo.n_obstacles
        self._omask, self._ocenter = geo.mask[:, :, None], geo.center[:, :, None]  # (M, D, 1)
        self._oradius = geo.pair_radius  # (N * M,)
        self._padded, self._pair_work = np.empty((0, n_grid + 2)), np.empty((2, 0, problem.dim, n_grid))  # _distances
        self._generation = 0  # of the buffer's contents (see PairDistances)

    def positions(self, z: Array) -> Array:
        """Positions (N, G, D) on the grid for free coefficients z (N, D, nz).

        Parameters
        ----------
        z : ndarray, shape (N, D, nz)
            Free coefficients of the iterate.
        """
        return self._positions(z).swapaxes(1, 2)

    def _positions(self, z: Array) -> Array:
        """Positions (N, D, G) on the grid for free coefficients z (N, D, nz)."""
        return self._base + z @ self._psi_t

    def screen(self, z: Array, pairs: Array, n_dips: int, known: PairDistances | None = None) -> Screen:
        """Screen free coefficients z (N, D, nz) for ``pairs`` (P, 2); the lowest ``n_dips`` dips per pair.

        Pairs not given must be known apart by other means (culling); regions and limits
        are screened for every vehicle.

        Parameters
        ----------
        z : ndarray, shape (N, D, nz)
            Free coefficients of the iterate.
        pairs : ndarray of int, shape (P, 2)
            Pairs (i, j), i < j.
        n_dips : int
            Dips kept per pair.
        known : PairDistances, optional
            This grid's :meth:`distances` of these z and pairs, taken instead of computed again
            (while no other distances were computed since).
        """
        pr = self.problem
        if known is not None and known.generation == self._generation and known.z is z and known.pairs is pairs:
            pos, padded = known.pos, known.padded
        else:
            pos = self._positions(z)  # (N, D, G)
            padded = self._distances(pos, pairs)  # (P, G + 2)
        pair_min = np.minimum.reduce(padded[:, 1:-1], axis=1)
        min_dist = float(np.minimum.reduce(pair_min, initial=np.inf))
        # Worst grid times of every region and limit that is broken: where refinement rows go.
        over: list[tuple[str, Array, Array]] = []
        if self.region_vehicle.size:
            p = pos[self.region_vehicle]  # (R, D, G)
            excess = np.maximum.reduce(np.maximum(self._lower_t - p, p - self._upper_t), axis=1)  # (R, G)
            if np.maximum.reduce(excess, axis=None) > 0:
                worst = excess.argmax(axis=1)
                bad = (excess[np.arange(len(worst)), worst] > 0).nonzero()[0]
                over.append(("reg", bad, self.s[worst[bad]]))
        for limit, psi_t, base in self.limits:
            y = base + z @ psi_t  # (N, D, G)
            norm = np.sqrt(np.einsum("ndg,ndg->ng", y, y))  # (N, G)
            bad = (norm.max(axis=1) > limit).nonzero()[0]
            if bad.size:
                over.append(("lim", bad, self.s[norm[bad].argmax(axis=1)]))
        extra = self._obstacles(pos, n_dips, over) if self.n_obstacles else {}
        feasible = min_dist >= pr.eps and not over
        return Screen(
            min_dist=min_dist, pair_min=pair_min, dips=self._dips(padded, n_dips), feasible=feasible, over=over, **extra
        )

    def distances(self, z: Array, pairs: Array) -> PairDistances:
        """The grid distances of ``pairs`` at z and their least (inf without pairs), what :meth:`screen` computes first.

        Parameters
        ----------
        z : ndarray, shape (N, D, nz)
            Free coefficients of the iterate.
        pairs : ndarray of int, shape (P, 2)
            Pairs (i, j), i < j.
        """
        pos = self._positions(z)
        padded = self._distances(pos, pairs)
        least = float(np.minimum.reduce(padded[:, 1:-1], axis=None, initial=np.inf))
        return PairDistances(least, z, pairs, pos, padded, self._generation)

    def _distances(self, pos: Array, pairs: Array) -> Array:
        """Pair distances on the grid (the separation norm), edge-padded: (P, G + 2), a view of a reused buffer.

        Computed in chunks of pairs in buffers kept from one screen to the next: a screen's
        temporaries are large (P x D x G floats), and allocated anew at every call they were
        mapped and faulted in anew, which cost more than the arithmetic on them.
        """
        self._generation += 1  # the buffer is overwritten: earlier PairDistances are stale
        n_pairs, (_, dim, G) = len(pairs), pos.shape
        if len(self._padded) < n_pairs:
            self._padded = np.empty((n_pairs, G + 2))
        chunk = min(n_pairs, _CHUNK)
        if len(self._pair_work[0]) < chunk:
            self._pair_work = np.empty((2, chunk, dim, G))
        padded = self._padded[:n_pairs]
        for start in range(0, n_pairs, _CHUNK):
            i, j = pairs[start : start + _CHUNK, 0], pairs[start : start + _CHUNK, 1]
            a, b = self._pair_work[0, : len(i)], self._pair_work[1, : len(i)]
            pos.take(i, axis=0, out=a, mode="clip")  # (valid indices: "clip" writes out unbuffered)
            pos.take(j, axis=0, out=b, mode="clip")
            np.subtract(a, b, out=a)
            if self._inv is not None:
                a *= self._inv
            np.einsum("pdg,pdg->pg", a, a, out=padded[start : start + len(i), 1:-1])
        np.sqrt(padded[:, 1:-1], out=padded[:, 1:-1])
        padded[:, 0], padded[:, -1] = padded[:, 1], padded[:, -2]
        return padded

    def _obstacles(self, pos: Array, n_dips: int, over: list[tuple[str, Array, Array]]) -> dict[str, Any]:
        """Obstacle pairs on the grid: clearances, dips, the broken ones (into ``over``) and the tie-break bends."""
        rel = (pos[:, None] - self._ocenter) * self._omask  # (N, M, D, G)
        dist = np.sqrt(np.einsum("nmdg,nmdg->nmg", rel, rel)).reshape(-1, pos.shape[2])  # (N * M, G)
        near = dist.min(axis=1)
        clear = near - self._oradius
        bad = (clear < 0).nonzero()[0]
        if bad.size:
            over.append(("obs", bad, self.s[dist[bad].argmin(axis=1)]))
        tie = near < _OBSTACLE_TIE * self._oradius
        bend = None
        if tie.any():
            bend = np.where(tie, self._oradius, 0.0).reshape(pos.shape[0], -1).max(axis=1)
        return dict(
            obstacle_clear=clear,
            obstacle_dips=self._dips(np.pad(dist, ((0, 0), (1, 1)), mode="edge"), n_dips),
            obstacle_excess=float(-clear.min()),
            obstacle_bend=bend,
        )

    def _dips(self, padded: Array, n_dips: int) -> Array:
        """Lowest local minima of each row of edge-padded distances (P, G + 2), refined by a parabola.

        End points count when they are below their neighbour, so every row has one (its least
        value); rows with fewer than ``n_dips`` repeat their lowest. Only the minima are sorted,
        not every grid point; ties go to the earlier time.
        """
        n_pairs = padded.shape[0]
        if n_pairs == 0:
            return np.empty((0, n_dips))
        mid = padded[:, 1:-1]
        r, c = ((mid <= padded[:, :-2]) & (mid <= padded[:, 2:])).nonzero()
        order = np.lexsort((mid[r, c], r))
        r, c = r[order], c[order]
        bounds = r.searchsorted(np.arange(n_pairs + 1))  # row q's minima: bounds[q] .. bounds[q + 1] - 1 (one at least)
        first = bounds[:-1, None]
        k = first + np.arange(n_dips)
        g = c[np.where(k < bounds[1:, None], k, first)]  # fewer dips: repeat the lowest
        # Parabola through the dip and its neighbours: d0 <= dl, dr, so |dl - dr| <= curv and the
        # vertex lies within half a step (to rounding); a flat triple gives 0. An end point's offset
        # points out of [0, 1], where the final clip puts it back on the end.
        flat = padded.ravel()  # the dip's left neighbour, itself and its right one, by flat index
        left = (padded.shape[1] * np.arange(n_pairs))[:, None] + g
        dl, d0, dr = flat[left], flat[left + 1], flat[left + 2]
        offset = (dl - dr) / np.maximum(2.0 * (dl + dr - 2.0 * d0), 1e-300)
        return np.minimum(np.maximum((g + offset) * self.h, 0.0), 1.0)
