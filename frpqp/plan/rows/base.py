"""What every kind of row offers: static rows, a pattern in A, values at an iterate, per-vehicle rows.

One class per kind (:mod:`~frpqp.plan.rows.separation`, :mod:`~frpqp.plan.rows.obstacles`,
:mod:`~frpqp.plan.rows.limits`, :mod:`~frpqp.plan.rows.regions`) behind :class:`RowKind`;
:class:`~frpqp.plan.rows.Rows` assembles them on one sparse pattern.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING, Any

import numpy as np

from ...arrays import Array

if TYPE_CHECKING:
    from ..screening import Grid
    from ..variables import Variables

__all__ = ["Block", "VehicleRows", "RowKind", "MARGIN", "DIPS", "SPREAD", "SPLIT_SPREAD", "sample_times"]


MARGIN = 1e-5  # rows ask eps (1 + margin): the QP's rounding stays on the safe side
DIPS = 2  # dips per pair followed by moving rows (3 rows each)
SPREAD = (-0.25, 0.0, 0.25)  # moving rows per dip, in grid steps around it (central QP)
SPLIT_SPREAD = (-0.5, 0.0, 0.5)  # wider for split QPs: their iterates move more between linearisations


@lru_cache(maxsize=64)
def sample_times(n_samples: int) -> Array:
    """The uniform sample times (normalised), off the fixed end points (read-only: shared by every kind).

    Parameters
    ----------
    n_samples : int
        Number of uniform samples.
    """
    out = (np.arange(n_samples) + 1.0) / (n_samples + 1.0)
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class Block:
    """One kind's rows in A: stored entries (local row, column, value) and the rows' bounds.

    Values of a kind whose rows follow the iterate (:attr:`RowKind.varying`) are placeholders
    here; :meth:`RowKind.values` gives them, in the same entry order. ``scale`` is each row's
    natural size (None: a length, eps), by which a step may divide the row to solve a QP of
    unit-sized numbers.

    Parameters
    ----------
    rows, cols : ndarray of int, shape (E,)
        Each stored entry's local row and QP column.
    vals : ndarray, shape (E,)
        Each entry's value (placeholders for a varying kind).
    lo, hi : ndarray, shape (R,)
        The rows' bounds.
    scale : ndarray, shape (R,), optional
        Each row's natural size (None: eps).
    """

    rows: Array
    cols: Array
    vals: Array
    lo: Array
    hi: Array
    scale: Array | None = None

    @property
    def n_rows(self) -> int:
        """How many rows the block has."""
        return len(self.lo)

    @staticmethod
    def empty() -> Block:
        """A block without rows."""
        i, f = np.empty(0, dtype=np.int64), np.empty(0)
        return Block(i, i, f, f, f)


@dataclass(frozen=True)
class VehicleRows:
    """Rows that involve one vehicle each, for per-vehicle QPs: ``lo <= coef @ z_vehicle.ravel() <= hi``.

    Attributes
    ----------
    vehicle : ndarray of int, shape (r,)
    coef : ndarray, shape (r, D nz)
    lo, hi : ndarray, shape (r,)
    soft : bool
        The rows take the vehicle's slack (separation-like), else they are hard (limits, regions).
    """

    vehicle: Array
    coef: Array
    lo: Array
    hi: Array
    soft: bool = False

    @staticmethod
    def concat(parts: list[VehicleRows], width: int) -> VehicleRows:
        """One set of hard rows from several (``width``: D nz, for none at all)."""
        if not parts:
            return VehicleRows(np.empty(0, dtype=np.int64), np.empty((0, width)), np.empty(0), np.empty(0))
        return VehicleRows(
            np.concatenate([p.vehicle for p in parts]),
            np.concatenate([p.coef for p in parts]),
            np.concatenate([p.lo for p in parts]),
            np.concatenate([p.hi for p in parts]),
        )


class RowKind(ABC):
    """One kind of row: its static rows (owner, normalised time), its pattern, its values, its per-vehicle rows.

    Parameters
    ----------
    var : Variables
        The solve's free coefficients.
    grid : Grid
        The screening grid (its spacing sets the moving rows' spread).

    Attributes
    ----------
    name : str
        ``"sep"``, ``"obs"``, ``"lim"`` or ``"reg"``: what :meth:`Rows.add <frpqp.plan.rows.Rows.add>` takes.
    varying : bool
        The rows' values follow the iterate (linearised rows), else they are constant.
    owner, s : ndarray
        Static rows: the owner of each (a pair, a vehicle, a region, an obstacle pair) and its time.
    """

    name: str = ""
    varying: bool = False

    def __init__(self, var: Variables, grid: Grid) -> None:
        self.var, self.grid = var, grid
        self.samples = sample_times(var.problem.n_samples)
        self.s_range = (float(self.samples[0]), float(self.samples[-1]))  # rows stay off the fixed end points
        self.owner = np.empty(0, dtype=np.int64)
        self.s = np.empty(0)
        self._made: tuple[Array, Array, Block, Any] | None = None  # the last constant block, and what it was of

    def _constant_block(self, make: Callable[[], tuple[Block, Any]]) -> tuple[Block, Any]:
        """``make()``'s block and what it derived, made again only when rows were added (``owner`` replaced).

        For kinds whose rows do not follow the iterate (``varying`` False): their values depend on
        the static rows alone.
        """
        made = self._made
        if made is None or made[0] is not self.owner or made[1] is not self.s:
            made = self._made = (self.owner, self.s, *make())
        return made[2], made[3]

    def add(self, index: Array, s: Array) -> int:
        """Add static rows (skipping times within 1e-9 of a row of the same owner); how many were added.

        Parameters
        ----------
        index : ndarray of int, shape (R,)
            The owner of each row (a pair's row in :attr:`pairs`, a vehicle, an obstacle pair q = i M + k).
        s : ndarray, shape (R,)
            Normalised times in [0, 1].
        """
        owner, times = self.owner, self.s
        new_o = np.array(index, dtype=owner.dtype, ndmin=1)
        new_s = np.array(s, dtype=float, ndmin=1).clip(*self.s_range)
        # One sorted key per row, owner * 4 + time (times lie in [0, 1]): a new row is a repeat
        # when an existing or earlier new key lies within 1e-9 of its own.
        old = owner * 4.0 + times
        old.sort()
        key = new_o * 4.0 + new_s
        pos = old.searchsorted(key)
        near_old = np.zeros(key.size, dtype=bool)
        if old.size:
            for nb in (np.minimum(pos, old.size - 1), np.maximum(pos - 1, 0)):
                near_old |= np.abs(old[nb] - key) <= 1e-9
        order = key.argsort(kind="stable")
        near_new = np.zeros(key.size, dtype=bool)
        ranked = key[order]
        near_new[order[1:]] = ranked[1:] - ranked[:-1] <= 1e-9
        keep = ~(near_old | near_new)
        if keep.any():
            self.owner = np.concatenate([owner, new_o[keep]])
            self.s = np.concatenate([times, new_s[keep]])
        return int(keep.sum())

    @abstractmethod
    def block(self, slack0: int) -> Block:
        """The rows' pattern (local rows from 0), their constant values and bounds.

        ``slack0`` is the column of this kind's first slack (kinds with slacks only).

        Parameters
        ----------
        slack0 : int
            The QP column of this kind's first slack.
        """

    def values(self, z: Array, moving: Array | None = None) -> tuple[Array, Array]:
        """Values (entry order of :meth:`block`) and lower bounds at iterate z (varying kinds only).

        Parameters
        ----------
        z : ndarray, shape (N, D, nz)
            Free coefficients of the iterate.
        moving : ndarray, optional
            The moving rows' normalised times (default the last ones followed).
        """
        raise NotImplementedError(f"{self.name} rows are constant")

    def vehicle_rows(self) -> VehicleRows | None:
        """The constant rows per vehicle, for per-vehicle QPs (None: this kind has none)."""
        return None
