"""Separation rows: the half-spaces ``n̄ᵀ S (p_i(s) - p_j(s)) + slack_ij >= eps`` of the constrained pairs.

Rows are *static* (refinements where a certificate or the grid found a violation) or *moving*:
``n_moving`` rows per constrained pair whose times follow the iterate's lowest dips, so their
values change between iterations and the sparsity pattern does not. With an ellipsoid
(S = diag(1 / ellipsoid), n̄ the unit normal of ``S d̄``) the row's effective normal is ``S n̄``
(:meth:`SeparationRows.normals`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ...arrays import Array
from ..geometry import geometry
from .base import DIPS, MARGIN, SPREAD, Block, RowKind

if TYPE_CHECKING:
    from ..screening import Grid
    from ..variables import Variables

__all__ = ["SeparationRows"]

_TABLE_MAX = 512  # up to this many vehicles, constrained pairs are found in an (N, N) table


class SeparationRows(RowKind):
    """The separation rows of the constrained pairs, each pair with its slack (column ``slack0 + pair``).

    Parameters
    ----------
    var : Variables
        The solve's free coefficients.
    grid : Grid
        The screening grid (its spacing sets the moving rows' spread).
    spread : tuple of float, default (-0.25, 0.0, 0.25)
        Offsets of the moving rows around each dip, in grid spacings.
    """

    name = "sep"
    varying = True

    def __init__(self, var: Variables, grid: Grid, spread: tuple[float, ...] = SPREAD) -> None:
        super().__init__(var, grid)
        self.n_moving = DIPS * len(spread)
        self.spread = grid.h * np.asarray(spread)  # moving-row offsets around each dip, per dip
        self.pairs = np.empty((0, 2), dtype=np.int64)  # constrained pairs, in the order they came
        self._keys = np.empty(0, dtype=np.int64)  # sorted keys i * N + j of self.pairs
        self._order = np.empty(0, dtype=np.int64)
        self._table: Array | None = None  # (N, N) index of each constrained pair, small N only
        self.inv_scale = geometry(var.problem).inv_scale  # (D,) or None: the separation norm
        self.metric = np.ones(var.problem.dim) if self.inv_scale is None else self.inv_scale  # S's diagonal

    def index_of(self, pairs: Array) -> Array:
        """Position in :attr:`pairs` of each given pair (i < j), -1 where it is not constrained.

        Parameters
        ----------
        pairs : ndarray of int, shape (P, 2)
            Pairs (i, j), i < j.
        """
        if not self._keys.size:
            return np.full(len(pairs), -1, dtype=np.int64)
        if self._table is not None:
            return self._table[pairs[:, 0], pairs[:, 1]]
        keys = pairs[:, 0] * self.var.problem.n_vehicles + pairs[:, 1]
        pos = np.minimum(self._keys.searchsorted(keys), self._keys.size - 1)
        return np.where(self._keys[pos] == keys, self._order[pos], -1)

    def add_pairs(self, pairs: Array) -> int:
        """Constrain new pairs (ignoring known ones); they start with moving rows only.

        Parameters
        ----------
        pairs : ndarray of int, shape (P, 2)
            Pairs (i, j), i < j.
        """
        pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
        if len(self.pairs):
            pairs = pairs[self.index_of(pairs) < 0]
        if not len(pairs):
            return 0
        start = len(self.pairs)
        self.pairs = np.concatenate([self.pairs, pairs])
        n = self.var.problem.n_vehicles
        keys = self.pairs[:, 0] * n + self.pairs[:, 1]
        self._order = keys.argsort()
        self._keys = keys[self._order]
        if n <= _TABLE_MAX:  # small groups: a dense (N, N) lookup table instead of a search
            if self._table is None:
                self._table = np.full((n, n), -1, dtype=np.int64)
            self._table[pairs[:, 0], pairs[:, 1]] = np.arange(start, start + len(pairs))
        return len(pairs)

    def _geometry(self, s: Array, dfeat: Array) -> tuple[Array, Array]:
        """Psi (R, nz) and base separation (R, D) of rows at times s, ``dfeat`` their pairs' base features."""
        X = self.var.basis.position_features(s)
        return X @ self.var.psi_feat, (X[:, None, :] @ dfeat)[:, 0, :]

    def block(self, slack0: int) -> Block:
        """Static rows, then the moving ones; each row's entries: p_i's columns, p_j's, the pair's slack.

        Parameters
        ----------
        slack0 : int
            The QP column of this kind's first slack.
        """
        var = self.var
        D, nz = var.problem.dim, var.basis.n_free
        P = len(self.pairs)
        i, j = self.pairs[:, 0], self.pairs[:, 1]
        self._pair_dfeat = var.base_feat[i] - var.base_feat[j]  # (P, K+3, D): base of p_i - p_j
        self._pair_sfeat = var.base_feat[i] + var.base_feat[j]
        self.dyn_pair = np.arange(P).repeat(self.n_moving)
        self._dyn_dfeat = self._pair_dfeat[self.dyn_pair]
        if self.owner.size:
            self.static_psi, self.static_dbase = self._geometry(self.s, self._pair_dfeat[self.owner])
        else:
            self.static_psi, self.static_dbase = np.empty((0, nz)), np.empty((0, D))
        self.row_pair = owner = np.concatenate([self.owner, self.dyn_pair])
        self.I, self.J = self.pairs[owner, 0], self.pairs[owner, 1]
        R = len(owner)
        rr = np.arange(R)
        each = rr.repeat(D * nz)
        col = var.col
        self._ones = np.ones(R)
        return Block(
            rows=np.concatenate([each, each, rr]),
            cols=np.concatenate([col[self.I].ravel(), col[self.J].ravel(), slack0 + owner]),
            vals=np.zeros(2 * R * D * nz + R),
            lo=np.zeros(R),
            hi=np.full(R, np.inf),
        )

    def separation(self, z: Array, moving_s: Array) -> tuple[Array, Array, Array, Array]:
        """Geometry of every row at iterate z: psi (R, nz), base difference (R, D), d (R, D), times.

        ``base`` is the boundary-condition part of p_i(s) - p_j(s); ``d`` the iterate's p_i - p_j.

        Parameters
        ----------
        z : ndarray, shape (N, D, nz)
            Free coefficients of the iterate.
        moving_s : ndarray
            The moving rows' normalised times.
        """
        s_dyn = np.minimum(np.maximum(moving_s.ravel(), self.s_range[0]), self.s_range[1])
        psi, dbase = self._geometry(s_dyn, self._dyn_dfeat)
        times = s_dyn
        if self.s.size:  # static rows first
            psi = np.concatenate([self.static_psi, psi])
            dbase = np.concatenate([self.static_dbase, dbase])
            times = np.concatenate([self.s, s_dyn])
        d = dbase + ((z[self.I] - z[self.J]) @ psi[:, :, None])[..., 0]
        return psi, dbase, d, times

    def normals(self, d: Array) -> Array:
        """Normals for separation vectors d (R, D), with the deterministic tie break at d = 0.

        Unit normals of d for the sphere; with an ellipsoid, ``S n̄`` with n̄ the unit normal of ``S d``
        (S = diag(1 / ellipsoid)), so that ``(S n̄)ᵀ (p_i - p_j) >= eps`` lies inside ``||S (p_i - p_j)|| >= eps``.

        Parameters
        ----------
        d : ndarray, shape (R, D)
            Separation vectors p_i - p_j of the iterate.
        """
        var = self.var
        inv = self.inv_scale
        if inv is not None:
            d = d * inv
        norm = np.sqrt((d * d).sum(axis=1))
        tiny = norm <= 1e-12 * var.length_scale
        if not tiny.any():
            n = d / norm[:, None]
        else:
            n = np.divide(d, norm[:, None], out=np.zeros_like(d), where=~tiny[:, None])
            n[tiny] = var.tie_direction(self.I[tiny], self.J[tiny])
        return n if inv is None else n * inv

    def pair_sum_base(self, s: Array) -> Array:
        """Boundary-condition part of p_i(s) + p_j(s) at every row: (R, D).

        Parameters
        ----------
        s : ndarray, shape (R,)
            Normalised times of the rows.
        """
        return np.einsum("rj,rjd->rd", self.var.basis.position_features(s), self._pair_sfeat[self.row_pair])

    def values(self, z: Array, moving: Array | None = None) -> tuple[Array, Array]:
        """Entries (p_i's, p_j's, slacks) and lower bounds ``eps (1 + MARGIN) - n̄ᵀ base`` at iterate z.

        Parameters
        ----------
        z : ndarray, shape (N, D, nz)
            Free coefficients of the iterate.
        moving : ndarray, optional
            The moving rows' normalised times (default the last ones followed).
        """
        assert moving is not None
        eps_qp = self.var.problem.eps * (1.0 + MARGIN)
        psi, dbase, d, _ = self.separation(z, moving)
        n = self.normals(d)
        coef = (n[:, :, None] * psi[:, None, :]).ravel()  # (R, D, nz)
        return np.concatenate([coef, -coef, self._ones]), eps_qp - (n * dbase).sum(axis=1)
