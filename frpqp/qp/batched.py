"""Many small dense QPs: a vehicle's QP per problem, each solved exactly by DAQP.

Each problem b of the batch is ``minimise 1/2 x^T H_b x + f_b^T x  subject to  A_b x >= c_b``.
:func:`solve_each` takes them padded to one shape (a padded row is all zeros with ``c = -1``);
:func:`solve_rows` takes every problem's rows as one slice of a stacked row array, so a batch
whose problems have very different row counts (a vehicle in a dense spot of a swarm against
one alone) is neither padded nor copied. One compiled dual active-set solve runs per problem
(tens to a few hundred microseconds for ten variables and a few hundred rows), exact where a
batched interior point's last digits cost conditioning (tried: its normal equations lose the
small problems' accuracy near degenerate rows).
"""

from __future__ import annotations

import numpy as np

from ..arrays import Array
from .daqp_ import NO_BOUND

__all__ = ["solve_each", "solve_rows"]


def solve_each(H: Array, f: Array, A: Array, c: Array) -> tuple[Array, Array]:
    """Solve the batch; x (B, n) and a success mask (B,) (NaN rows where DAQP failed).

    Parameters
    ----------
    H : ndarray, shape (B, n, n)
        Positive definite Hessians.
    f : ndarray, shape (B, n)
    A : ndarray, shape (B, m, n)
    c : ndarray, shape (B, m)
        Rows ``A x >= c``.
    """
    nb, m, n = A.shape
    return solve_rows(H, f, A.reshape(nb * m, n), c.reshape(nb * m), np.arange(nb + 1) * m)


def solve_rows(H: Array, f: Array, A: Array, c: Array, start: Array) -> tuple[Array, Array]:
    """Solve the batch given as stacked rows; x (B, n) and a success mask (B,) (NaN rows where DAQP failed).

    Parameters
    ----------
    H : ndarray, shape (B, n, n)
        Positive definite Hessians.
    f : ndarray, shape (B, n)
    A : ndarray, shape (M, n)
    c : ndarray, shape (M,)
        Rows ``A x >= c``; problem b's are ``start[b]:start[b + 1]``.
    start : ndarray of int, shape (B + 1,)
        Non-decreasing, ``start[0] = 0`` and ``start[B] = M``.
    """
    import daqp

    nb, n = f.shape
    x = np.full((nb, n), np.nan)
    ok = np.zeros(nb, dtype=bool)
    A = np.ascontiguousarray(A, dtype=float)
    c = np.maximum(c, -NO_BOUND)
    upper = np.full(int(np.max(np.diff(start), initial=0)), NO_BOUND)
    bounds = [int(s) for s in start]
    for k in range(nb):  # compiled solves on contiguous slices; the rows are built vectorised by the caller
        lo, hi = bounds[k], bounds[k + 1]
        xk, _, flag, _ = daqp.solve(H[k], f[k], A[lo:hi], upper[: hi - lo], c[lo:hi])
        if flag in (1, 2):
            x[k], ok[k] = xk, True
    return x, ok
