"""The geometry of a problem's separation norm and keep-out obstacles, as arrays the planner shares.

Separation is measured in the norm ``||(p_i - p_j) / ellipsoid||`` (elementwise; the
sphere without an ellipsoid): scaling the positions' coefficients axis by axis by
``1 / ellipsoid`` turns it into the Euclidean norm of a polynomial again, so the
certificate, the culling boxes and the grid screen work on scaled positions unchanged.

An obstacle ``k`` keeps every vehicle ``radius_k`` from its center in its axes: with the
0/1 mask of those axes, ``||mask_k * (p_i(t) - c_k)||`` is again the norm of a vector
polynomial. Obstacle pairs are (vehicle, obstacle) pairs numbered ``q = i * M + k``.
Nothing here is computed for a problem without an ellipsoid or obstacles.

The tie break of a 3-D group, every vehicle's "right" (:func:`lateral`), turns about z, or
about the normal of the plane its chords lie in (:func:`plane_normal`) for the roundabout of a
swap in a tilted plane.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from ..arrays import Array
from ..obstacles import obstacle_arrays
from ..problem import Problem

__all__ = [
    "Geometry",
    "geometry",
    "scaled_series",
    "obstacle_differences",
    "obstacle_normals",
    "plane_normal",
    "lateral",
]

_PLANAR = 0.01  # chords this near a plane (least over middle eigenvalue of sum c c^T) have its normal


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
    pair_radius : ndarray, shape (N M,)
        The radius of each obstacle pair q = i M + k (``radius[k]``; empty without obstacles).
    """

    inv_scale: Array | None
    mask: Array
    center: Array
    radius: Array
    pair_radius: Array

    @property
    def n_obstacles(self) -> int:
        """Number of obstacles M."""
        return int(self.radius.size)


_GEOMETRY: weakref.WeakKeyDictionary[Problem, Geometry] = weakref.WeakKeyDictionary()


@lru_cache(maxsize=8)
def _plain(dim: int) -> Geometry:
    """The geometry of every problem of dimension ``dim`` without an ellipsoid or obstacles."""
    mask, center, radius = obstacle_arrays((), dim)
    return Geometry(inv_scale=None, mask=mask, center=center, radius=radius, pair_radius=radius)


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
        pair_radius = radius[np.arange(problem.n_vehicles * len(radius)) % len(radius)] if len(radius) else radius
        pair_radius.setflags(write=False)
        got = _GEOMETRY[problem] = Geometry(
            inv_scale=inv, mask=mask, center=center, radius=radius, pair_radius=pair_radius
        )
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


def plane_normal(chord: Array) -> Array | None:
    """The unit normal (3,) of the plane a 3-D group's chords lie near, or None (no such plane, or z = const).

    The eigenvector of ``sum_i c_i c_i^T`` (first three axes) of the least eigenvalue, where that
    eigenvalue is below ``_PLANAR`` times the middle one; oriented with a non-negative z component.
    None where the chords span space evenly (a cube's diagonals) or lie on a line, and for a plane
    z = const, whose normal is z, the axis the tie break turns about anyway (:func:`lateral`).

    Parameters
    ----------
    chord : ndarray, shape (N, D), D >= 3
        Final minus initial positions.
    """
    c = np.asarray(chord, dtype=float)[:, :3]
    w, v = np.linalg.eigh(c.T @ c)
    if not (w[0] < _PLANAR * w[1] and w[1] > 1e-9 * w[2]):  # (the second: chords on a line, up to rounding)
        return None
    axis = v[:, 0]
    if abs(axis[2]) > 1.0 - 1e-12:
        return None
    flip = axis[2] < 0 or (axis[2] == 0 and axis[np.flatnonzero(axis)[0]] < 0)
    return -axis if flip else axis


def lateral(chord: Array, axis: Array | None = None) -> Array:
    """Deterministic unit vector to the right of each chord (N, D): the tie break; zero where undefined.

    In 2-D the chord turned clockwise; in 3-D (the first three axes) the chord crossed with ``axis``
    (default z; x for a chord along it). With a group's :func:`plane_normal` as the axis, a swap in
    a tilted plane bends every vehicle within that plane, the same way round, as z does in z = 0.

    Parameters
    ----------
    chord : ndarray, shape (N, D)
        Final minus initial positions.
    axis : ndarray, shape (3,), optional
        The unit axis the vehicles turn about in 3-D (default z).
    """
    chord = np.asarray(chord, dtype=float)
    out = np.zeros(chord.shape)
    if chord.shape[1] == 2:
        out = np.stack([chord[:, 1], -chord[:, 0]], axis=1)
    elif chord.shape[1] >= 3:
        out[:, :3] = _cross(chord, (0.0, 0.0, 1.0) if axis is None else axis)
        flat = np.sqrt((out * out).sum(axis=1)) < 1e-12 * (1 + np.sqrt((chord * chord).sum(axis=1)))
        if flat.any():
            out[flat, :3] = _cross(chord[flat], (1.0, 0.0, 0.0))
    norm = np.sqrt(np.einsum("nd,nd->n", out, out))[:, None]
    return np.divide(out, norm, out=np.zeros(out.shape), where=norm > 0)


def _cross(c: Array, axis: Any) -> Array:
    """``np.cross(c[:, :3], axis)`` (N, 3), the same products and differences, without its general machinery."""
    c0, c1, c2 = c[:, 0], c[:, 1], c[:, 2]
    a0, a1, a2 = (float(x) for x in axis)
    return np.stack([c1 * a2 - c2 * a1, c2 * a0 - c0 * a2, c0 * a1 - c1 * a0], axis=1)
