"""DAQP backend (dual active set, dense): for the small QPs of formation-size problems.

DAQP solves a QP of a few dozen variables and a few hundred rows in tens of
microseconds, where an operator-splitting method needs thousands of iterations on
the same degenerate separation rows. It works on dense matrices, so it suits
problems up to a few hundred variables; the swarm scale is OSQP's. Warm start:
the previous active set is passed back as DAQP's ``sense`` flags, each row at the bound its
multiplier's sign names (the separation rows are active at their lower bounds).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..arrays import Array
from .base import QPBackend, QPResult, refuse_unknown_settings

__all__ = ["DAQPBackend"]

NO_BOUND = 1e30
"""DAQP's "no bound": bounds at or beyond it are infinite (every caller of DAQP passes it)."""
_ACTIVE = 1  # DAQP sense flags: start with this row in the working set, at its upper bound ...
_LOWER = 2  # ... or, with _ACTIVE, at its lower bound


def _entries(M: Any) -> tuple[Array, bool]:
    """Row-major flat index (row * n + column) of each stored entry of a CSC matrix (m, n), and whether one repeats.

    Rows strictly increasing within every column say no repeat in O(nnz); unsorted ones count the distinct entries.
    """
    m, n = M.shape
    rows = M.indices.astype(np.int64)
    cols = np.arange(n, dtype=np.int64).repeat(M.indptr[1:] - M.indptr[:-1])
    key = cols * m + rows  # column-major position of each stored entry
    dup = key.size >= 2 and not bool((key[1:] > key[:-1]).all()) and bool(np.unique(key).size < key.size)
    return rows * n + cols, dup


class DAQPBackend(QPBackend):
    """DAQP on dense copies of P and A, updated in place from the CSC values.

    Parameters
    ----------
    **settings
        None are taken (``daqp.solve`` has none): any one is a TypeError.
    """

    name = "daqp"
    persistent = True
    max_dense = 4_000_000  # entries of A beyond which dense storage is refused

    def __init__(self, **settings: object) -> None:
        super().__init__()
        import daqp

        self._daqp = daqp
        refuse_unknown_settings("daqp", settings, set())

    def _setup(self) -> None:
        m, n = self.A.shape
        if m * n > self.max_dense:  # not a FrpqpError: the SCP's backend chain falls back to the next one
            raise MemoryError(f"the daqp backend is dense and this QP has {m} x {n} constraints; use 'osqp'")
        # Dense copies filled through flat indices of the stored entries (duplicates summed, as
        # toarray does), so that an update is one scatter of the new values.
        (self._aflat, self._adup), (self._pflat, self._pdup) = _entries(self.A), _entries(self.P)
        self._A = self._dense(m, n, self._aflat, self._adup, self.A.data)
        self._H = self._dense(n, n, self._pflat, self._pdup, self.P.data)
        self._sense = np.zeros(m, dtype=np.int32)
        self._bounds()

    @staticmethod
    def _dense(m: int, n: int, flat: Array, dup: bool, data: Array) -> Array:
        out = np.zeros(m * n)
        if dup:
            np.add.at(out, flat, data)  # repeated entries add up
        else:
            out[flat] = data
        return out.reshape(m, n)

    @classmethod
    def _refill(cls, dense: Array, flat: Array, dup: bool, data: Array) -> Array:
        """``dense`` with the pattern's entries replaced by ``data`` (in place when no entry repeats)."""
        if dup:
            m, n = dense.shape
            return cls._dense(m, n, flat, dup, data)
        dense.reshape(-1)[flat] = data
        return dense

    def _bounds(self, lower: bool = True, upper: bool = True) -> None:
        # (-)NO_BOUND for an infinite side; a finite one beyond it DAQP takes as infinite too
        if lower:
            self._lo = np.maximum(self.l, -NO_BOUND)
        if upper:
            self._up = np.minimum(self.u, NO_BOUND)

    def _update(self, *, q: Array | None, Ax: Array | None, l: Array | None, u: Array | None, Px: Array | None) -> None:
        if Ax is not None:
            self._A = self._refill(self._A, self._aflat, self._adup, self.A.data)
        if Px is not None:
            self._H = self._refill(self._H, self._pflat, self._pdup, self.P.data)
        if l is not None or u is not None:
            self._bounds(l is not None, u is not None)

    def solve(self, x0: Array | None = None) -> QPResult:
        """Solve, starting from the previous active set.

        Parameters
        ----------
        x0 : ndarray, shape (n,), optional
            Not used as a point: given, the previous solve's active set is the start; None, a cold start.
        """
        sense = self._sense if x0 is not None else np.zeros(self._sense.size, dtype=np.int32)
        x, _, flag, info = self._daqp.solve(self._H, self.q, self._A, self._up, self._lo, sense)
        ok = flag in (1, 2)  # optimal, or optimal with a soft-constraint violation
        lam = info.get("lam")
        if ok and lam is not None and len(lam) == self._sense.size:
            lam = np.asarray(lam)  # > 0 at the upper bound, < 0 at the lower one
            self._sense = (lam != 0).astype(np.int32) * _ACTIVE + (lam < 0).astype(np.int32) * _LOWER
        return QPResult(x=np.asarray(x) if ok else None, ok=ok, status=f"exitflag {flag}", infeasible=flag == -1)
