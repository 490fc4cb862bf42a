"""Speed and acceleration rows: ``||v_i(s)|| <= v_max``, ``||a_i(s)|| <= a_max`` at each (vehicle, time).

Exact second-order cones for a backend that takes them (:meth:`LimitRows.cones`), else an
inner polytope ``U y <= h limit`` (:func:`norm_directions`). The rows are constant: they do not
depend on the iterate.
"""

from __future__ import annotations

from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp

from ...arrays import Array
from ...errors import InputError
from ...qp.base import SOCBlocks
from .base import MARGIN, Block, RowKind, VehicleRows

if TYPE_CHECKING:
    from ..screening import Grid
    from ..variables import Variables

__all__ = ["LimitRows", "norm_directions"]


@lru_cache(maxsize=8)
def norm_directions(dim: int) -> tuple[Array, float]:
    """Unit directions U (n, D) and factor h: ``U a <= h r`` for all rows implies ``||a|| <= r``.

    The polytope is an inner approximation of the ball: h = cos(covering angle of U).
    """
    if dim == 1:
        return np.array([[1.0], [-1.0]]), 1.0
    if dim == 2:
        n = 16
        ang = 2 * np.pi * np.arange(n) / n
        return np.stack([np.cos(ang), np.sin(ang)], axis=1), float(np.cos(np.pi / n))
    if dim == 3:
        from scipy.spatial import SphericalVoronoi

        n = 48
        k = np.arange(n) + 0.5
        phi = np.arccos(1 - 2 * k / n)
        theta = np.pi * (1 + 5**0.5) * k
        u = np.stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)], axis=1)
        sv = SphericalVoronoi(u)
        # Covering angle: the farthest Voronoi vertex from its nearest direction.
        cosines = np.max(sv.vertices @ u.T, axis=1)
        return u, float(np.min(cosines))
    raise InputError(f"a_max / v_max: polyhedral norm bounds are implemented for D <= 3, got D = {dim}")


class LimitRows(RowKind):
    """Speed and acceleration bounds at the vehicles' sample times; owners are vehicles.

    Parameters
    ----------
    var : Variables
        The solve's free coefficients.
    grid : Grid
        The screening grid (its spacing sets the moving rows' spread).
    use_soc : bool, default False
        Exact second-order cones (for a backend that takes them) instead of polytope rows.
    """

    name = "lim"

    def __init__(self, var: Variables, grid: Grid, use_soc: bool = False) -> None:
        super().__init__(var, grid)
        pr = var.problem
        self.use_soc = use_soc  # exact cones instead of polytopes
        if pr.v_max is not None or pr.a_max is not None:
            self.owner = np.repeat(np.arange(pr.n_vehicles), self.samples.size)
            self.s = np.tile(self.samples, pr.n_vehicles)
        self._vehicle: list[VehicleRows] = []

    def _bounds(self) -> list[tuple[float, Array, Array]]:
        """(limit, phi, base) for speed and acceleration, the ones asked for."""
        var = self.var
        pr, b = var.problem, var.basis
        _, phi_v, phi_a = b.input_matrices(self.s)
        V = self.owner
        out = []
        if pr.v_max is not None:
            out.append((pr.v_max, phi_v, var.base_velocity(V, phi_v)))
        if pr.a_max is not None:
            out.append((pr.a_max, phi_a, var.base_accel(V, phi_a)))
        return out

    def block(self, slack0: int = 0) -> Block:
        """The polytope rows (none when the cones take the bounds, or without limits).

        Parameters
        ----------
        slack0 : int, default 0
            The QP column of this kind's first slack (unused: this kind has none).
        """
        blk, self._vehicle = self._constant_block(self._make_block)
        return blk

    def _make_block(self) -> tuple[Block, list[VehicleRows]]:
        """The polytope rows, and the same rows per vehicle."""
        vehicle: list[VehicleRows] = []
        if not self.owner.size or self.use_soc:
            return Block.empty(), vehicle
        var = self.var
        D, nz = var.problem.dim, var.basis.n_free
        U, h = norm_directions(D)
        Z = var.basis.nullspace
        V = self.owner
        L, nu, width = len(V), len(U), D * nz
        parts = []
        scale = []
        for limit, phi, base in self._bounds():
            scale.append(np.full(L * nu, limit))
            coef = U[None, :, :, None] * (phi @ Z)[:, None, None, :]  # (L, nu, D, nz)
            hi = (h * limit - base @ U.T).ravel()
            vehicle.append(VehicleRows(np.repeat(V, nu), coef.reshape(L * nu, width), np.full(L * nu, -np.inf), hi))
            parts.append((coef, hi))
        r0 = 0
        rows, cols, vals, lo, hi_all = [], [], [], [], []
        for coef, hi in parts:
            rows.append(np.repeat(r0 + np.arange(L * nu), width))
            cols.append(np.broadcast_to(var.col[V][:, None], (L, nu, D, nz)).ravel())
            vals.append(coef.ravel())
            lo.append(np.full(L * nu, -np.inf))
            hi_all.append(hi)
            r0 += L * nu
        return Block(*(np.concatenate(a) for a in (rows, cols, vals, lo, hi_all, scale))), vehicle

    def vehicle_rows(self) -> VehicleRows | None:
        """The polytope rows per vehicle (after :meth:`block`)."""
        if not self._vehicle:
            return None
        return VehicleRows.concat(self._vehicle, self.var.problem.dim * self.var.basis.n_free)

    def cones(self, n_var: int) -> SOCBlocks | None:
        """``(limit, y(t))`` in SOC(D+1) for every row: ``b - G z`` with b = (limit, base); None without limits.

        Parameters
        ----------
        n_var : int
            Columns of the QP (the cones' G has that many).
        """
        if not self.owner.size or not self.use_soc:
            return None
        var = self.var
        D, nz = var.problem.dim, var.basis.n_free
        V = self.owner
        L = len(V)
        rows, cols, vals, rhs, dims, scale = [], [], [], [], [], []
        r0 = 0
        for limit, phi, base in self._bounds():
            scale.append(np.full((D + 1) * L, limit))
            psi = phi @ var.basis.nullspace  # (L, nz)
            cone = r0 + (D + 1) * np.arange(L)  # first row of each cone
            rows.append((cone[:, None, None] + 1 + np.arange(D)[None, :, None]) + 0 * psi[:, None, :])
            cols.append(var.col[V])
            vals.append(-np.broadcast_to(psi[:, None, :], (L, D, nz)))
            # The cone asks limit (1 - MARGIN): the QP's rounding stays on the safe side.
            rhs.append(np.concatenate([np.full((L, 1), limit * (1.0 - MARGIN)), base], axis=1).ravel())
            dims += [D + 1] * L
            r0 += (D + 1) * L
        G = sp.csc_matrix(
            (
                np.concatenate([v.ravel() for v in vals]),
                (np.concatenate([r.ravel() for r in rows]).astype(np.int64), np.concatenate([c.ravel() for c in cols])),
            ),
            shape=(r0, n_var),
        )
        self.cone_scale = np.concatenate(scale)  # each cone row's natural size: its limit
        return SOCBlocks(G=G, b=np.concatenate(rhs), dims=tuple(dims))
