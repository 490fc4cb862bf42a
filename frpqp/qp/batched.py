"""Many small dense QPs of one shape: a vehicle's QP per problem, each solved exactly by DAQP.

Each problem b of the batch is ``minimise 1/2 x^T H_b x + f_b^T x  subject to  A_b x >= c_b``,
with the same number of variables and (padded) rows for all: a padded row is all zeros with
``c = -1``. The caller builds the batch vectorised; here one compiled dual active-set solve runs
per problem (tens of microseconds for a vehicle's QP of ten variables and a few hundred rows),
exact where a batched interior point's last digits cost conditioning (tried: its normal
equations lose the small problems' accuracy near degenerate rows).
"""

from __future__ import annotations

import numpy as np

from ..arrays import Array
from .daqp_ import NO_BOUND

__all__ = ["solve_each"]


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
    import daqp

    nb, m, n = A.shape
    x = np.full((nb, n), np.nan)
    ok = np.zeros(nb, dtype=bool)
    upper = np.full(m, NO_BOUND)
    for k in range(nb):  # compiled solves; the batch is built vectorised by the caller
        xk, _, flag, _ = daqp.solve(H[k], f[k], A[k], upper, np.maximum(c[k], -NO_BOUND))
        if flag in (1, 2):
            x[k], ok[k] = xk, True
    return x, ok
