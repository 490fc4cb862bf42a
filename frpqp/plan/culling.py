"""Pair culling: which pairs can come within a radius, decided conservatively.

Over each of W time windows, a vehicle's position polynomial lies in the convex hull
of its Bernstein control points on that window, so inside their axis-aligned box.
Two vehicles whose boxes are at least ``radius`` apart in every window are at least
``radius`` apart for all t: that pair needs no separation row, and the certificate
may rely on the boxes for it. The boxes are matched window by window with a
k-d tree (scipy.spatial.cKDTree), so the work grows with the number of near pairs,
not with N^2.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy.spatial import cKDTree

from ..arrays import Array
from ..poly import bernstein_on_parts, legendre_x_to_monomial

__all__ = ["swept_boxes", "near_pairs", "near_pairs_of", "all_pairs", "ALL_PAIRS"]


ALL_PAIRS = 4096  # up to this many pairs every pair is checked; beyond, swept-box culling decides


@lru_cache(maxsize=32)
def _bernstein_matrices(n: int, windows: int) -> Array:
    """(W, n, n): Legendre coefficients in x on [-1, 1] to Bernstein coefficients on each window."""
    return bernstein_on_parts(n, windows) @ legendre_x_to_monomial(n)


def swept_boxes(pos_series: Array, windows: int = 16) -> tuple[Array, Array]:
    """Boxes that contain each vehicle's path over each time window.

    Parameters
    ----------
    pos_series : ndarray, shape (N, D, n)
        Legendre series in x = 2 t / T - 1 of the positions.
    windows : int
        Equal time windows over [0, T].

    Returns
    -------
    lower, upper : ndarray, shape (N, W, D)
    """
    n_veh, dim, n = pos_series.shape
    B = _bernstein_matrices(n, windows)
    # one matrix product (N D, n) x (n, W n): the control points of every path on every window
    ctrl = (pos_series.reshape(n_veh * dim, n) @ B.reshape(windows * n, n).T).reshape(n_veh, dim, windows, n)
    return np.swapaxes(ctrl.min(axis=-1), 1, 2), np.swapaxes(ctrl.max(axis=-1), 1, 2)


def near_pairs(lower: Array, upper: Array, radius: float) -> Array:
    """Pairs (i < j) whose boxes come closer than ``radius`` in some window.

    Every pair left out is at least ``radius`` apart at all times.

    Parameters
    ----------
    lower, upper : ndarray, shape (N, W, D)
        Boxes from :func:`swept_boxes`.
    radius : float

    Returns
    -------
    ndarray of int, shape (P, 2), sorted
    """
    n, w_count, _ = lower.shape
    if n < 2:
        return np.empty((0, 2), dtype=np.int64)
    center = 0.5 * (lower + upper)
    half = 0.5 * (upper - lower)
    keys: list[Array] = []
    for w in range(w_count):  # a loop over windows; each window is one vectorised tree query
        c, hw = center[:, w], half[:, w]
        reach = radius + 2.0 * float(np.max(np.linalg.norm(hw, axis=1)))
        cand = cKDTree(c).query_pairs(reach, output_type="ndarray")
        if cand.size == 0:
            continue
        i, j = cand[:, 0], cand[:, 1]
        gap = np.maximum(np.abs(c[i] - c[j]) - hw[i] - hw[j], 0.0)
        close = np.einsum("pd,pd->p", gap, gap) < radius**2
        a, b = np.minimum(i, j)[close], np.maximum(i, j)[close]
        keys.append(a.astype(np.int64) * n + b)
    if not keys:
        return np.empty((0, 2), dtype=np.int64)
    key = np.unique(np.concatenate(keys))
    return np.stack([key // n, key % n], axis=1)


@lru_cache(maxsize=64)
def all_pairs(n: int) -> Array:
    """Every pair (i, j), i < j, of n vehicles: int64 (n (n-1) / 2, 2), cached, read-only."""
    iu, ju = np.triu_indices(n, k=1)
    out = np.stack([iu, ju], axis=1).astype(np.int64)
    out.setflags(write=False)
    return out


def near_pairs_of(pos_series: Array, radius: float) -> Array:
    """Pairs that may come within ``radius``: all pairs of a small group, else those :func:`near_pairs` keeps.

    Parameters
    ----------
    pos_series : ndarray, shape (N, D, n)
        Legendre series in x of the positions.
    radius : float
    """
    n = pos_series.shape[0]
    if n * (n - 1) // 2 <= ALL_PAIRS:
        return all_pairs(n)
    lower, upper = swept_boxes(pos_series)
    return near_pairs(lower, upper, radius)
