"""Region rows: ``lower <= p_i(s) <= upper`` per axis at each (region, time), kept ``MARGIN`` inside the box.

Constant rows (they do not depend on the iterate); owners are region indices.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ...arrays import Array
from .base import MARGIN, Block, RowKind, VehicleRows

if TYPE_CHECKING:
    from ..screening import Grid
    from ..variables import Variables

__all__ = ["RegionRows"]


class RegionRows(RowKind):
    """The box rows of the problem's regions at their sample times.

    Parameters
    ----------
    var : Variables
        The solve's free coefficients.
    grid : Grid
        The screening grid (its spacing sets the moving rows' spread).
    """

    name = "reg"

    def __init__(self, var: Variables, grid: Grid) -> None:
        super().__init__(var, grid)
        n_reg = len(var.problem.regions)
        self.owner = np.arange(n_reg).repeat(self.samples.size)
        self.s = np.concatenate([self.samples] * n_reg) if n_reg else np.empty(0)
        self._rows: tuple[Array, Array, Array, Array] | None = None

    def block(self, slack0: int = 0) -> Block:
        """One row per (region row, axis): ``psi z`` within the box less the base position.

        Parameters
        ----------
        slack0 : int, default 0
            The QP column of this kind's first slack (unused: this kind has none).
        """
        blk, self._rows = self._constant_block(self._make_block)
        return blk

    def _make_block(self) -> tuple[Block, tuple[Array, Array, Array, Array] | None]:
        """The box rows, and what :meth:`vehicle_rows` makes them of (None without rows)."""
        if not self.owner.size:
            return Block.empty(), None
        var, grid = self.var, self.grid
        D, nz = var.problem.dim, var.basis.n_free
        veh = grid.region_vehicle[self.owner]
        lower, upper = grid.region_lower[self.owner, 0], grid.region_upper[self.owner, 0]
        shrink = MARGIN * (upper - lower)  # rows keep this much inside the box
        lower, upper = lower + shrink, upper - shrink
        X = var.basis.position_features(self.s)
        psi = X @ var.psi_feat  # (G, nz)
        base = (X[:, None, :] @ var.base_feat[veh])[:, 0, :]  # (G, D)
        G = len(veh)
        lo, hi = (lower - base).ravel(), (upper - base).ravel()
        return Block(
            rows=np.repeat(np.arange(G * D), nz),
            cols=var.col[veh].ravel(),
            vals=np.repeat(psi, D, axis=0).ravel(),  # (G, D, nz): psi for every axis
            lo=lo,
            hi=hi,
        ), (veh, psi, lo, hi)

    def vehicle_rows(self) -> VehicleRows | None:
        """The box rows per vehicle, one per axis (after :meth:`block`)."""
        if self._rows is None:
            return None
        veh, psi, lo, hi = self._rows
        D = self.var.problem.dim
        axis_coef = np.einsum("de,gk->gdek", np.eye(D), psi).reshape(len(veh) * D, D * psi.shape[1])
        return VehicleRows(np.repeat(veh, D), axis_coef, lo, hi)
