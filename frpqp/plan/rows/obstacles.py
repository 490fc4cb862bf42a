"""Obstacle rows: ``n̄ᵀ (p_i(s) - c_k) + slack_q >= r_k`` per (vehicle i, obstacle k) pair q = i M + k.

n̄ is the unit vector from the center to the iterate in the obstacle's axes. Like pairs, obstacle
pairs have moving rows at their dips, static rows (the uniform samples from the start, and where
a certificate found a violation) and one slack each.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ...arrays import Array
from ..geometry import geometry, obstacle_normals
from ..screening import Screen
from .base import MARGIN, Block, RowKind, VehicleRows

if TYPE_CHECKING:
    from ..screening import Grid
    from ..variables import Variables

__all__ = ["ObstacleRows"]

_OBSTACLE_NEAR = 1.0  # obstacle pairs closer than this many max(radius, eps) to the surface get rows


class ObstacleRows(RowKind):
    """The rows of the constrained obstacle pairs; slack of pair ``pairs[k]`` at column ``slack0 + k``.

    Parameters
    ----------
    var : Variables
        The solve's free coefficients.
    grid : Grid
        The screening grid (its spacing sets the moving rows' spread).
    n_moving : int
        Moving rows per obstacle pair.
    spread : ndarray
        Offsets (normalised time) of the moving rows around each dip.
    """

    name = "obs"
    varying = True

    def __init__(self, var: Variables, grid: Grid, n_moving: int, spread: Array) -> None:
        super().__init__(var, grid)
        pr = var.problem
        n = pr.n_vehicles
        geo = geometry(pr)
        self.n_moving, self.spread = n_moving, spread
        self.n_obstacles = M = geo.n_obstacles
        self._mask, self._center = geo.mask, geo.center
        self._radius = geo.pair_radius  # (N * M,): the radius of each obstacle pair q = i M + k
        self.pairs = np.empty(0, dtype=np.int64)  # constrained obstacle pairs, in the order they came
        self._slot = np.full(n * M, -1, dtype=np.int64)  # their position in pairs
        self._moving = np.full((n * M, n_moving), 0.5)  # moving-row times of every obstacle pair
        self._chord = pr.final.p - pr.initial.p  # (N, D): each vehicle's chord
        self._built: tuple[int, Array] = (0, self.pairs)
        self.n_rows = 0

    def add_pairs(self, screen: Screen | Array) -> int:
        """Constrain the obstacle pairs that come near at a screened iterate, or those given (q = i M + k).

        A new obstacle pair gets its slack, moving rows and static rows at the uniform samples (as
        regions do): relinearised every iteration, they keep an iterate that swung around the
        obstacle from swinging back through it.

        Parameters
        ----------
        screen : Screen or ndarray of int
            A screened iterate (its obstacle pairs that come near), or the obstacle pairs q = i M + k.
        """
        if not self.n_obstacles:
            return 0
        if isinstance(screen, Screen):
            eps = self.var.problem.eps
            q = np.flatnonzero(screen.obstacle_clear < _OBSTACLE_NEAR * np.maximum(self._radius, eps))
        else:
            q = np.unique(np.asarray(screen, dtype=np.int64))
        q = q[self._slot[q] < 0]
        if q.size:
            self._slot[q] = len(self.pairs) + np.arange(q.size)
            self.pairs = np.concatenate([self.pairs, q])
            self.owner = np.concatenate([self.owner, np.repeat(q, self.samples.size)])
            self.s = np.concatenate([self.s, np.tile(self.samples, q.size)])
        return int(q.size)

    def add(self, index: Array, s: Array) -> int:
        """Static rows, their pairs constrained first (a static obstacle row needs its slack).

        Parameters
        ----------
        index : ndarray of int, shape (R,)
            The owner of each row (a pair's row in :attr:`pairs`, a vehicle, an obstacle pair q = i M + k).
        s : ndarray, shape (R,)
            Normalised times in [0, 1].
        """
        grown = self.add_pairs(index)
        return super().add(index, s) + grown

    def follow(self, dips: Array) -> None:
        """Moving rows to the dips (N * M, DIPS) (normalised times) of every obstacle pair.

        Parameters
        ----------
        dips : ndarray, shape (N M, DIPS)
            Normalised times of each obstacle pair's lowest dips.
        """
        if self.n_obstacles:
            self._moving = (np.asarray(dips)[:, :, None] + self.spread).reshape(-1, self.n_moving)

    def block(self, slack0: int) -> Block:
        """Static rows, then the moving ones; each row's entries: the vehicle's columns, the pair's slack.

        Parameters
        ----------
        slack0 : int
            The QP column of this kind's first slack.
        """
        if not self.n_obstacles or not (self.owner.size or self.pairs.size):
            self.n_rows = 0
            return Block.empty()
        var = self.var
        M, nz = self.n_obstacles, var.basis.n_free
        q = np.concatenate([self.owner, np.repeat(self.pairs, self.n_moving)])
        self._q, self._veh, self._k = q, q // M, q % M
        self._built = (self.owner.size, self.pairs.copy())  # what the pattern holds
        if self.owner.size:
            X = var.basis.position_features(self.s)
            self._static = (X @ var.psi_feat, (X[:, None, :] @ var.base_feat[self._veh[: self.owner.size]])[:, 0, :])
        n_obs = self.n_rows = len(q)
        width = var.problem.dim * nz
        rr = np.arange(n_obs)
        self._ones = np.ones(n_obs)
        return Block(
            rows=np.concatenate([np.repeat(rr, width), rr]),
            cols=np.concatenate([var.col[self._veh].reshape(n_obs, width).ravel(), slack0 + self._slot[q]]),
            vals=np.zeros(n_obs * width + n_obs),
            lo=np.zeros(n_obs),
            hi=np.full(n_obs, np.inf),
        )

    def rows_at(self, z: Array) -> VehicleRows:
        """The rows linearised at iterate z (N, D, nz), per vehicle (soft: they take the vehicle's slack).

        Row: ``n̄ᵀ (p_i(s) - c_k) >= r_k (1 + MARGIN)``, n̄ the unit vector from the center to the
        iterate's position in the obstacle's axes (across the chord while inside: see
        :func:`~frpqp.plan.geometry.obstacle_normals`).

        Parameters
        ----------
        z : ndarray, shape (N, D, nz)
            Free coefficients of the iterate.
        """
        var = self.var
        n_static, moving = self._built
        veh, k = self._veh, self._k
        s_dyn = np.clip(self._moving[moving].ravel(), *self.s_range)
        X = var.basis.position_features(s_dyn)
        psi, base = X @ var.psi_feat, (X[:, None, :] @ var.base_feat[veh[n_static:]])[:, 0, :]
        if n_static:
            psi, base = np.concatenate([self._static[0], psi]), np.concatenate([self._static[1], base])
        mask = self._mask[k]
        rel = base - self._center[k]  # the boundary-condition part of p_i(s) - c_k
        d = (rel + np.einsum("rk,rdk->rd", psi, z[veh])) * mask
        n = obstacle_normals(d, self._radius[self._q], self._chord[veh], var.right[veh], mask, 1e-12 * var.length_scale)
        coef = (n[:, :, None] * psi[:, None, :]).reshape(len(n), -1)
        lo = self._radius[self._q] * (1.0 + MARGIN) - (n * rel).sum(axis=1)
        return VehicleRows(veh, coef, lo, np.full(len(lo), np.inf), soft=True)

    def values(self, z: Array, moving: Array | None = None) -> tuple[Array, Array]:
        """Entries (the vehicle's columns, the slack) and lower bounds at iterate z.

        Parameters
        ----------
        z : ndarray, shape (N, D, nz)
            Free coefficients of the iterate.
        moving : ndarray, optional
            The moving rows' normalised times (default the last ones followed).
        """
        r = self.rows_at(z)
        return np.concatenate([r.coef.ravel(), self._ones]), r.lo
