"""Point clouds of drone shows: the shapes a show flies between, any N, with a minimum spacing.

:func:`show_shape` gives a Fibonacci sphere, a vertical grid, a vertical ring (concentric circles)
and a star-shaped "logo" (a hexagonal lattice inside a five-pointed star), every two points at
least ``spacing`` apart: the ends of shape-to-shape transitions (``frpqp.solve(a, b, assign=True)``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..arrays import Array
from ..errors import InputError

__all__ = ["SHAPES", "show_shape"]


SHAPES = ("sphere", "grid", "ring", "logo")


def _hex_lattice(spacing: float, half: float) -> Array:
    """Points of a hexagonal lattice of the given spacing in the square [-half, half]^2."""
    rows = int(np.ceil(half / (spacing * np.sqrt(3.0) / 2.0)))
    cols = int(np.ceil(half / spacing)) + 1
    j, i = np.meshgrid(np.arange(-rows, rows + 1), np.arange(-cols, cols + 1), indexing="ij")
    x = (i + 0.5 * (j % 2)) * spacing
    y = j * spacing * np.sqrt(3.0) / 2.0
    return np.stack([x.ravel(), y.ravel()], axis=1)


def _in_star(p: Array, r_out: float) -> Array:
    """Inside a five-pointed star of outer radius r_out (inner radius 0.45 r_out), centred at 0."""
    ang = np.arctan2(p[:, 1], p[:, 0]) - np.pi / 2.0
    sector = np.mod(ang, 2.0 * np.pi / 5.0) - np.pi / 5.0  # angle from the nearest point's axis
    r_in = 0.45 * r_out
    # the star's edge between a point (r_out, 0) and an inner corner (r_in, pi / 5), in polar form
    a, b = np.array([r_out, 0.0]), r_in * np.array([np.cos(np.pi / 5.0), np.sin(np.pi / 5.0)])
    normal = np.array([b[1] - a[1], a[0] - b[0]])
    normal /= np.linalg.norm(normal)
    radius = np.hypot(p[:, 0], p[:, 1])
    q = np.stack([radius * np.cos(sector), radius * np.abs(np.sin(sector))], axis=1)
    return np.asarray(q @ normal <= a @ normal)


def _planar_fill(n: int, spacing: float, inside: Any) -> Array:
    """N points of a hexagonal lattice inside the shape ``inside(points, size)``, the size grown until they fit."""
    size = spacing * np.sqrt(n) * 0.5
    for _ in range(200):
        pts = _hex_lattice(spacing, 1.2 * size)
        keep = pts[inside(pts, size)]
        if len(keep) >= n:
            # the n nearest the centre (ties broken by angle): a full shape, trimmed at its rim
            order = np.lexsort((np.arctan2(keep[:, 1], keep[:, 0]), np.round(np.hypot(keep[:, 0], keep[:, 1]), 9)))
            return np.asarray(keep[order[:n]])
        size *= 1.05
    raise InputError(f"n: could not place {n} points in the shape")  # pragma: no cover - the size grows


def show_shape(name: str, n: int, *, spacing: float = 1.0, center: Any = (0.0, 0.0, 0.0)) -> Array:
    """The point cloud (n, 3) of a drone-show shape, every two points at least ``spacing`` apart.

    Parameters
    ----------
    name : {"sphere", "grid", "ring", "logo"}
        ``"sphere"``: a Fibonacci sphere (its radius grown until the spacing holds);
        ``"grid"``: a vertical square grid in the x-z plane; ``"ring"``: a vertical annulus
        (concentric circles); ``"logo"``: a five-pointed star filled with a hexagonal lattice,
        in the vertical x-z plane.
    n : int
        Number of points.
    spacing : float
        Smallest distance between two points (m).
    center : array_like, shape (3,)
        Where the shape is centred (m).

    Returns
    -------
    ndarray, shape (n, 3)
    """
    if not isinstance(n, (int, np.integer)) or isinstance(n, bool) or n < 1:
        raise InputError(f"n: expected a positive integer, got {n!r}")
    if not spacing > 0:
        raise InputError(f"spacing: expected a positive distance, got {spacing!r}")
    c = np.asarray(center, dtype=float)
    if c.shape != (3,):
        raise InputError(f"center: expected shape (3,), got {c.shape}")
    n = int(n)
    if name == "sphere":
        k = np.arange(n) + 0.5
        phi = np.arccos(1.0 - 2.0 * k / n)
        theta = np.pi * (1.0 + 5.0**0.5) * k
        unit = np.stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)], axis=1)
        if n == 1:
            return c + 0.0 * unit
        from scipy.spatial import cKDTree

        d, _ = cKDTree(unit).query(unit, k=2)
        return np.asarray(c + unit * (spacing / float(np.min(d[:, 1]))))
    if name == "grid":
        side = int(np.ceil(np.sqrt(n)))
        i = np.arange(n)
        x, z = (i % side - (side - 1) / 2.0) * spacing, (i // side - (side - 1) / 2.0) * spacing
        return np.asarray(c + np.stack([x, np.zeros(n), z], axis=1))
    if name == "ring":
        # concentric circles from radius r0 outwards, spacing apart, each holding what its length allows
        r0 = spacing * max(2.0, np.sqrt(n / np.pi) * 0.6)
        pts: list[Array] = []
        r, count = r0, 0
        while count < n:
            m = min(n - count, int(np.floor(2.0 * np.pi * r / spacing)))
            a = 2.0 * np.pi * (np.arange(m) + 0.5 * (len(pts) % 2)) / m
            pts.append(np.stack([r * np.cos(a), np.zeros(m), r * np.sin(a)], axis=1))
            count += m
            r += spacing
        return np.asarray(c + np.concatenate(pts))
    if name == "logo":
        xy = _planar_fill(n, spacing, lambda p, size: _in_star(p, size))
        return np.asarray(c + np.stack([xy[:, 0], np.zeros(n), xy[:, 1]], axis=1))
    raise InputError(f"name: expected one of {SHAPES}, got {name!r}")
