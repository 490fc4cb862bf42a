"""Cheap per-iteration screening of an iterate on a dense time grid.

Exact certification needs polynomial roots; between SCP iterations a dense grid
is enough to tell whether an iterate is worth certifying and where each pair's
dips are (the moving rows of the next QP go there). Nothing here certifies: the
exact check of :mod:`frpqp.certificate` has the last word.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .basis import Basis
from .problem import Problem

__all__ = ["Grid", "Screen"]

Array = NDArray[Any]  # float arrays, and int index arrays alike


@dataclass(frozen=True)
class Screen:
    """What the grid sees of an iterate.

    Attributes
    ----------
    min_dist : float
        Smallest pair distance on the grid.
    pair_min : ndarray, shape (P,)
        Each pair's smallest distance on the grid.
    dips : ndarray, shape (P, n_dips)
        Normalised times of each pair's lowest local minima (parabola-refined).
    feasible : bool
        Separation, regions and limits hold at every grid point.
    over : list of (kind, owners, times)
        Broken regions ("reg": region indices) and limits ("lim": vehicles) with the
        normalised grid times of their worst excess.
    """

    min_dist: float
    pair_min: Array
    dips: Array
    feasible: bool
    over: list[tuple[str, Array, Array]]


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
        s = np.linspace(0.0, 1.0, n_grid)
        self.h = s[1] - s[0]
        self.s = s
        phi_p, phi_v, phi_a = basis.input_matrices(s)
        Z = basis.nullspace
        init = problem.initial
        self.psi = phi_p @ Z
        self.base = (init.p[:, None, :] + init.v[:, None, :] * (problem.T * s)[None, :, None]
                     + np.einsum("gk,ndk->ngd", phi_p, c_part))
        self.limits = []
        for limit, phi, v0 in ((problem.v_max, phi_v, init.v), (problem.a_max, phi_a, None)):
            if limit is not None:
                base = np.einsum("gk,ndk->ngd", phi, c_part)
                if v0 is not None:
                    base = base + v0[:, None, :]
                self.limits.append((limit, phi @ Z, base))

    def positions(self, z: Array) -> Array:
        """Positions (N, G, D) on the grid for free coefficients z (N, D, nz)."""
        return self.base + np.einsum("gk,ndk->ngd", self.psi, z)

    def screen(self, z: Array, pairs: Array, n_dips: int) -> Screen:
        """Screen free coefficients z (N, D, nz) for ``pairs`` (P, 2); the lowest ``n_dips`` dips per pair.

        Pairs not given must be known apart by other means (culling); regions and limits
        are screened for every vehicle.
        """
        pr = self.problem
        pos = self.positions(z)
        i, j = pairs[:, 0], pairs[:, 1]
        dist = np.linalg.norm(pos[i] - pos[j], axis=-1)  # (P, G)
        feasible = True
        pair_min = dist.min(axis=1) if dist.size else np.full(len(pairs), np.inf)
        min_dist = float(pair_min.min()) if pair_min.size else np.inf
        if min_dist < pr.eps:
            feasible = False
        # Worst grid times of every region and limit that is broken: where refinement rows go.
        over: list[tuple[str, Array, Array]] = []
        for k, r in enumerate(pr.regions):
            excess = np.max(np.maximum(r.lower - pos[r.vehicle], pos[r.vehicle] - r.upper), axis=-1)  # (G,)
            g = int(np.argmax(excess))
            if excess[g] > 0:
                over.append(("reg", np.array([k]), self.s[[g]]))
        for limit, psi, base in self.limits:
            norm = np.linalg.norm(base + np.einsum("gk,ndk->ngd", psi, z), axis=-1)  # (N, G)
            bad = np.flatnonzero(norm.max(axis=1) > limit)
            if bad.size:
                over.append(("lim", bad, self.s[np.argmax(norm[bad], axis=1)]))
        feasible = feasible and not over
        return Screen(min_dist=min_dist, pair_min=pair_min, dips=self._dips(dist, n_dips), feasible=feasible,
                      over=over)

    def _dips(self, dist: Array, n_dips: int) -> Array:
        """Lowest interior local minima of each row of dist (P, G), refined by a parabola."""
        n_pairs, G = dist.shape
        if n_pairs == 0:
            return np.empty((0, n_dips))
        mid = dist[:, 1:-1]
        masked = np.where((mid <= dist[:, :-2]) & (mid <= dist[:, 2:]), mid, np.inf)
        if G - 2 > 4 * n_dips:  # the n_dips smallest, in order, without a full sort of long rows
            part = np.argpartition(masked, n_dips - 1, axis=1)[:, :n_dips]
            order = np.take_along_axis(part, np.argsort(np.take_along_axis(masked, part, axis=1), axis=1), axis=1)
        else:
            order = np.argsort(masked, axis=1)[:, :n_dips]
        rows = np.arange(n_pairs)[:, None]
        g = order + 1
        found = np.isfinite(masked[rows, order])
        if not found.all():  # fewer dips repeat the lowest; none, the grid minimum
            fallback = np.where(found[:, :1], g[:, :1], np.argmin(dist, axis=1)[:, None])
            g = np.where(found, g, fallback)
        flat = dist.ravel()
        at = rows * G + g
        dl, d0, dr = flat[np.maximum(at - 1, rows * G)], flat[at], flat[np.minimum(at + 1, rows * G + G - 1)]
        curv = dl - 2.0 * d0 + dr
        offset = np.divide(0.5 * (dl - dr), curv, out=np.zeros_like(curv), where=curv > 0)
        return self.s[g] + np.clip(offset, -0.5, 0.5) * self.h
