"""Sample rows of the QP, one class per kind behind one interface, assembled on one fixed sparse pattern.

The kinds (:class:`~frpqp.plan.rows.base.RowKind`): separation (:mod:`.separation`), obstacles
(:mod:`.obstacles`), speed and acceleration limits (:mod:`.limits`), regions (:mod:`.regions`).
Each has its static rows (owner, time), its pattern in A, its values at an iterate (the
linearised kinds) and its per-vehicle rows (for per-vehicle QPs). :class:`Rows` stacks them:
separation rows, obstacle rows, the slacks' bounds, limit polytopes, regions; speed and
acceleration bounds are exact second-order cones instead (:attr:`Rows.soc`) for a backend that
takes them. Moving rows change values only, never the pattern, between iterations.

Every step reads the assembled arrays (:attr:`Rows.shape`, :attr:`Rows.indices`,
:attr:`Rows.indptr`, :attr:`Rows.l`, :attr:`Rows.u`, :meth:`Rows.linearise`, and each row's
natural size :attr:`Rows.row_scale`, :attr:`Rows.soc_scale`) or the kinds
themselves (:attr:`Rows.sep`, :attr:`Rows.obstacles`, :attr:`Rows.limits`, :attr:`Rows.regions`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp

from ...arrays import Array
from ...qp.base import SOCBlocks, csc_pattern, csc_with_values
from ..screening import Grid, Screen
from .base import DIPS, MARGIN, SPLIT_SPREAD, SPREAD, Block, RowKind, VehicleRows
from .limits import LimitRows, norm_directions
from .obstacles import ObstacleRows
from .regions import RegionRows
from .separation import SeparationRows

if TYPE_CHECKING:
    from ..variables import Variables

_INT32_MAX = 2**31 - 1  # the largest index int32 holds

__all__ = [
    "Rows",
    "RowKind",
    "Block",
    "VehicleRows",
    "SeparationRows",
    "ObstacleRows",
    "LimitRows",
    "RegionRows",
    "norm_directions",
    "MARGIN",
    "DIPS",
    "SPREAD",
    "SPLIT_SPREAD",
]


class Rows:
    """Every row of the QP: the four kinds, and the fixed sparse pattern they give together.

    Parameters
    ----------
    var : Variables
    grid : Grid
    pairs : ndarray (P, 2)
        The first constrained pairs.
    spread : tuple of float
        Moving rows per dip, in grid steps around it.
    use_soc : bool
        Speed and acceleration bounds as exact cones (:attr:`soc`) instead of polytopes.
    screen : Screen, optional
        The first point's screen: its near obstacle pairs get rows.
    """

    def __init__(
        self,
        var: Variables,
        grid: Grid,
        pairs: Array,
        spread: tuple[float, ...] = SPREAD,
        use_soc: bool = False,
        screen: Screen | None = None,
    ) -> None:
        self.var = var
        self.grid = grid
        self.sep = SeparationRows(var, grid, spread)
        self.obstacles = ObstacleRows(var, grid, self.sep.n_moving, self.sep.spread)
        self.limits = LimitRows(var, grid, use_soc)
        self.regions = RegionRows(var, grid)
        self.kinds: dict[str, RowKind] = {k.name: k for k in (self.sep, self.obstacles, self.limits, self.regions)}
        self.use_soc = use_soc
        self.soc: SOCBlocks | None = None
        self.samples, self.s_range = self.sep.samples, self.sep.s_range
        self.n_moving, self.spread, self.metric = self.sep.n_moving, self.sep.spread, self.sep.metric
        if self.obstacles.n_obstacles and screen is not None:
            self.add_obstacle_pairs(screen)
            self.follow_obstacles(screen.obstacle_dips)
        self.add_pairs(pairs)
        self.build()

    # ---- what the loop grows ---------------------------------------------------------------
    @property
    def pairs(self) -> Array:
        """Constrained pairs (P, 2), i < j, in the order they came."""
        return self.sep.pairs

    def index_of(self, pairs: Array) -> Array:
        """Position in :attr:`pairs` of each given pair (i < j), -1 where it is not constrained.

        Parameters
        ----------
        pairs : ndarray of int, shape (P, 2)
            Pairs (i, j), i < j.
        """
        return self.sep.index_of(pairs)

    def add_pairs(self, pairs: Array) -> int:
        """Constrain new pairs (ignoring known ones); they start with moving rows only.

        Static rows come later, where a settled iterate still breaks the pair's bound.

        Parameters
        ----------
        pairs : ndarray of int, shape (P, 2)
            Pairs (i, j), i < j.
        """
        return self.sep.add_pairs(pairs)

    def add_obstacle_pairs(self, screen: Screen | Array) -> int:
        """Constrain the obstacle pairs (q = i M + k) that come near at a screened iterate, or those given.

        Parameters
        ----------
        screen : Screen or ndarray of int
            A screened iterate (its obstacle pairs that come near), or the obstacle pairs q = i M + k.
        """
        return self.obstacles.add_pairs(screen)

    def follow_obstacles(self, dips: Array) -> None:
        """Moving obstacle rows to the dips (N * M, DIPS) (normalised times) of every obstacle pair.

        Parameters
        ----------
        dips : ndarray, shape (N M, DIPS)
            Normalised times of each obstacle pair's lowest dips.
        """
        self.obstacles.follow(dips)

    def add(self, kind: str, index: Array, s: Array) -> int:
        """Add static rows of ``kind`` ("sep", "obs", "lim", "reg"); how many were added.

        Parameters
        ----------
        kind : str
            ``"sep"``, ``"obs"``, ``"lim"`` or ``"reg"``.
        index : ndarray of int, shape (R,)
            The owner of each row (a pair's row in :attr:`pairs`, a vehicle, an obstacle pair q = i M + k).
        s : ndarray, shape (R,)
            Normalised times in [0, 1].
        """
        return self.kinds[kind].add(index, s)

    @property
    def n_slacks(self) -> int:
        """Slack variables: one per constrained pair, then one per constrained obstacle pair."""
        return len(self.sep.pairs) + len(self.obstacles.pairs)

    # ---- the pattern -------------------------------------------------------------------------
    def build(self) -> None:
        """Stack the kinds' blocks (and the slacks' bounds) into the CSC pattern of A."""
        var = self.var
        n_z, n_slack = var.n_z, self.n_slacks
        n_var = n_z + n_slack
        sep = self.sep.block(n_z)
        obs = self.obstacles.block(n_z + len(self.sep.pairs))
        lim, reg = self.limits.block(), self.regions.block()
        self.soc = self.limits.cones(n_var)
        # Rows: separation, obstacles, the slacks' bounds (slack >= 0), limits, regions.
        r_slack = sep.n_rows + obs.n_rows
        r_lim = r_slack + n_slack
        r_reg = r_lim + lim.n_rows
        r0 = r_reg + reg.n_rows
        slack = np.arange(n_slack)
        r = np.concatenate([sep.rows, obs.rows + sep.n_rows, slack + r_slack, lim.rows + r_lim, reg.rows + r_reg])
        c = np.concatenate([sep.cols, obs.cols, slack + n_z, lim.cols, reg.cols])
        self.const_vals = np.concatenate([np.ones(n_slack), lim.vals, reg.vals])
        self.perm = np.lexsort((r, c))
        # int32 indices and pointers while they fit (scipy's own choice: a CSC made from them is not converted)
        index = np.dtype(np.int32 if max(len(r), r0) < _INT32_MAX else np.int64)
        self.indptr: Array = np.zeros(n_var + 1, dtype=index)
        np.bincount(c, minlength=n_var).cumsum(out=self.indptr[1:])
        self.indices: Array = r[self.perm].astype(index)
        self.cols: Array = c[self.perm]  # each stored entry's column (CSC order)
        self.shape = (r0, n_var)
        self._pattern: sp.csc_matrix | None = None  # A's pattern, made once, for matrix()
        self.l = np.concatenate([sep.lo, obs.lo, np.zeros(n_slack), lim.lo, reg.lo])
        self.u = np.concatenate([sep.hi, obs.hi, np.full(n_slack, np.inf), lim.hi, reg.hi])
        self.row_scale = np.full(r0, var.problem.eps)  # lengths, but where a kind gives its rows' sizes
        for blk, at in ((sep, 0), (obs, sep.n_rows), (lim, r_lim), (reg, r_reg)):
            if blk.scale is not None:
                self.row_scale[at : at + blk.n_rows] = blk.scale
        self.soc_scale = self.limits.cone_scale if self.soc is not None else np.empty(0)
        self.n_sep = sep.n_rows
        self.n_obstacle_rows = obs.n_rows
        self.sep_I, self.sep_J = self.sep.I, self.sep.J
        self._vehicle_rows: VehicleRows | None = None

    def linearise(self, z: Array, moving_s: Array) -> tuple[Array, Array]:
        """A values (CSC order) and lower bounds at iterate z, moving rows at times ``moving_s``.

        Parameters
        ----------
        z : ndarray, shape (N, D, nz)
        moving_s : ndarray, shape (P, n_moving)
            Normalised times of the moving rows.
        """
        vals, lo = self.sep.values(z, moving_s)
        l = self.l.copy()
        l[: self.n_sep] = lo
        if not self.n_obstacle_rows:
            return np.concatenate([vals, self.const_vals])[self.perm], l
        ovals, olo = self.obstacles.values(z)
        l[self.n_sep : self.n_sep + self.n_obstacle_rows] = olo
        return np.concatenate([vals, ovals, self.const_vals])[self.perm], l

    def matrix(self, Ax: Array) -> sp.csc_matrix:
        """A as CSC with the fixed pattern (explicit zeros kept).

        Parameters
        ----------
        Ax : ndarray, shape (nnz,)
            A's values in the fixed pattern's entry order.
        """
        if self._pattern is None:  # canonical by construction (build sorts the entries by column, then row)
            self._pattern = csc_pattern(self.indices, self.indptr, self.shape)
        return csc_with_values(self._pattern, Ax)

    # ---- what per-vehicle steps read -------------------------------------------------------
    @property
    def vehicle_rows(self) -> tuple[Array, Array, Array, Array]:
        """Constant rows (limits, regions) per vehicle, for split QPs: vehicle, coefficients (r, D nz), lo, hi."""
        if self._vehicle_rows is None:
            parts = [p for p in (self.limits.vehicle_rows(), self.regions.vehicle_rows()) if p is not None]
            self._vehicle_rows = VehicleRows.concat(parts, self.var.problem.dim * self.var.basis.n_free)
        v = self._vehicle_rows
        return v.vehicle, v.coef, v.lo, v.hi

    def obstacle_rows(self, z: Array) -> tuple[Array, Array, Array]:
        """Obstacle rows linearised at iterate z: vehicle (Q,), coefficients (Q, D nz), lower bounds (Q,).

        Parameters
        ----------
        z : ndarray, shape (N, D, nz)
            Free coefficients of the iterate.
        """
        r = self.obstacles.rows_at(z)
        return r.vehicle, r.coef, r.lo

    def separation(self, z: Array, moving_s: Array) -> tuple[Array, Array, Array, Array]:
        """Geometry of every separation row at iterate z: psi (R, nz), base difference (R, D), d (R, D), times.

        Parameters
        ----------
        z : ndarray, shape (N, D, nz)
            Free coefficients of the iterate.
        moving_s : ndarray
            The moving rows' normalised times.
        """
        return self.sep.separation(z, moving_s)

    def normals(self, d: Array) -> Array:
        """Normals of the separation rows for separation vectors d (R, D) (see :meth:`SeparationRows.normals`).

        Parameters
        ----------
        d : ndarray, shape (R, D)
            Separation vectors p_i - p_j of the iterate.
        """
        return self.sep.normals(d)

    def pair_sum_base(self, s: Array) -> Array:
        """Boundary-condition part of p_i(s) + p_j(s) at every separation row: (R, D).

        Parameters
        ----------
        s : ndarray, shape (R,)
            Normalised times of the rows.
        """
        return self.sep.pair_sum_base(s)
