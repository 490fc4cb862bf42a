"""The geometry of a problem's separation norm and keep-out obstacles, as arrays the planner shares.

Separation is measured in the norm ``||(p_i - p_j) / ellipsoid||`` (elementwise; the
sphere without an ellipsoid): scaling the positions' coefficients axis by axis by
``1 / ellipsoid`` turns it into the Euclidean norm of a polynomial again, so the
certificate, the culling boxes and the grid screen work on scaled positions unchanged.

An obstacle ``k`` keeps every vehicle ``radius_k`` from its center in its axes: with the
0/1 mask of those axes, ``||mask_k * (p_i(t) - c_k)||`` is again the norm of a vector
polynomial. Obstacle pairs are (vehicle, obstacle) pairs numbered ``q = i * M + k``.
Nothing here is computed for a problem without an ellipsoid or obstacles.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..arrays import Array
from ..obstacles import obstacle_arrays
from ..problem import Problem

__all__ = ["Geometry", "geometry", "scaled_series", "obstacle_differences", "obstacle_normals"]


@dataclass(frozen=True)
class Geometry:
    """What the planner needs of a problem's separation norm and obstacles (computed once per problem).

    Attributes
    ----------
    inv_scale : ndarray, shape (D,), or None
        ``1 / ellipsoid``; None for the sphere.
    mask, center : ndarray, shape (M, D)
        Axes that count per obstacle (0/1) and the centers (0 outside the axes).
    radius : ndarray, shape (M,)
    """

    inv_scale: Array | None
    mask: Array
    center: Array
    radius: Array

    @property
    def n_obstacles(self) -> int:
        """Number of obstacles M."""
        return int(self.radius.size)


_GEOMETRY: weakref.WeakKeyDictionary[Problem, Geometry] = weakref.WeakKeyDictionary()


@lru_cache(maxsize=8)
def _plain(dim: int) -> Geometry:
    """The geometry of every problem of dimension ``dim`` without an ellipsoid or obstacles."""
    mask, center, radius = obstacle_arrays((), dim)
    return Geometry(inv_scale=None, mask=mask, center=center, radius=radius)


def geometry(problem: Problem) -> Geometry:
    """The :class:`Geometry` of ``problem`` (cached per problem; one shared instance for the sphere, no obstacles).

    Parameters
    ----------
    problem : Problem
        The problem.
    """
    if problem.ellipsoid is None and not problem.obstacles:
        return _plain(problem.dim)
    got = _GEOMETRY.get(problem)
    if got is None:
        inv = None
        if problem.ellipsoid is not None:
            inv = 1.0 / np.asarray(problem.ellipsoid, dtype=float)
            inv.setflags(write=False)
        mask, center, radius = obstacle_arrays(problem.obstacles, problem.dim)
        got = _GEOMETRY[problem] = Geometry(inv_scale=inv, mask=mask, center=center, radius=radius)
    return got


def scaled_series(problem: Problem, pos: Array) -> Array:
    """Position coefficients (N, D, n) (any basis, linear per axis) in the separation norm's coordinates.

    Parameters
    ----------
    problem : Problem
        Its ellipsoid scales the positions (none: unchanged).
    pos : ndarray, shape (N, D, n)
        Position coefficients.
    """
    if problem.ellipsoid is None:
        return pos
    inv = geometry(problem).inv_scale
    assert inv is not None
    return pos * inv[:, None]


def obstacle_differences(problem: Problem, mono: Array, vehicles: Array | None = None) -> Array:
    """``mask_k * (p_i - c_k)`` as monomial coefficients in x (Q, D, n), q = i * M + k.

    Parameters
    ----------
    problem : Problem
    mono : ndarray, shape (N, D, n)
        Monomial coefficients in x of the positions.
    vehicles : ndarray of int, optional
        Only these vehicles (default all), still numbered i * M + k in their order.
    """
    g = geometry(problem)
    p = mono if vehicles is None else mono[vehicles]
    diff = p[:, None, :, :] * g.mask[None, :, :, None]  # (N, M, D, n)
    diff[..., 0] -= g.center
    return diff.reshape(-1, p.shape[1], p.shape[2])


def obstacle_normals(d: Array, radius: Array, chord: Array, right: Array, mask: Array, tiny: float) -> Array:
    """Unit normals (R, D) of obstacle rows from the iterate's offsets ``d = mask (p - c)`` (R, D).

    Radial (``d / ||d||``) for an iterate outside the obstacle: the iterate keeps its own row, so
    a feasible iterate stays feasible. Inside, the offset across the vehicle's ``chord`` (R, D): a
    radial normal ahead of or behind the center would ask the vehicle to wait, then jump; any unit
    normal keeps the row inside the obstacle's complement. Where the offset vanishes (a path through
    the center), the vehicle's ``right`` (R, D) in the obstacle's axes, else its first axis.

    Parameters
    ----------
    d : ndarray, shape (R, D)
        The iterate's offsets ``mask (p - c)`` from each row's obstacle center.
    radius : ndarray, shape (R,)
        The rows' obstacle radii.
    chord : ndarray, shape (R, D)
        Each row's vehicle's chord (final minus initial position).
    right : ndarray, shape (R, D)
        Each row's vehicle's right-hand direction (the tie break).
    mask : ndarray, shape (R, D)
        The axes that count for each row's obstacle (0/1).
    tiny : float
        Offsets at most this long count as zero.
    """
    d = np.array(d, dtype=float)
    norm = np.sqrt((d * d).sum(axis=1))
    inside = norm < radius
    if inside.any():
        u = chord[inside] * mask[inside]
        u /= np.maximum(np.linalg.norm(u, axis=1, keepdims=True), 1e-300)
        d[inside] -= np.einsum("rd,rd->r", d[inside], u)[:, None] * u
        norm[inside] = np.sqrt((d[inside] ** 2).sum(axis=1))
    small = norm <= tiny
    n = np.divide(d, norm[:, None], out=np.zeros_like(d), where=~small[:, None])
    if small.any():
        t = right[small] * mask[small]
        tn = np.linalg.norm(t, axis=1, keepdims=True)
        first = mask[small] * (np.cumsum(mask[small], axis=1) == 1)
        n[small] = np.where(tn > 1e-12, t / np.where(tn > 0, tn, 1.0), first)
    return n
