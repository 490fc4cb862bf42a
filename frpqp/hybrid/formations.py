"""Formations: named offsets of N vehicles around a group center.

Every generator takes the number of vehicles ``n`` and a ``spacing``, and
guarantees that every pair of vehicles is at least ``spacing`` apart (the
nearest pair is exactly ``spacing`` apart). Offsets are centred on the origin
(their mean is zero), so a formation placed at a group center ``c`` puts the
vehicles at ``c + offsets``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..arrays import Array
from ..errors import InputError, ShapeError
from ..numbers import count
from ..problem import pairwise_min_distance

__all__ = [
    "Formation",
    "line",
    "wedge",
    "circle",
    "diamond",
    "grid",
    "rectangle",
    "sphere",
]


@dataclass(frozen=True, eq=False)
class Formation:
    """Offsets of N vehicles around a group center.

    Parameters
    ----------
    name : str
        Non-empty name (used for modes such as ``"keep:line"``; it may not
        contain ``":"`` or ``"->"``, which the mode names use as separators).
    offsets : array_like, shape (N, D)
        Offset of every vehicle from the group center (metres).
    dimension : int, optional
        Spatial dimension D; inferred from ``offsets`` when omitted, and
        checked against it when given.
    """

    name: str
    offsets: Array
    dimension: int = field(default=None)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise InputError(f"name: expected a non-empty string, got {self.name!r}")
        if ":" in self.name or "->" in self.name:
            raise InputError(f"name: may not contain ':' or '->', got {self.name!r}")
        try:
            off = np.array(self.offsets, dtype=float)
        except (TypeError, ValueError) as exc:
            kind = type(self.offsets).__name__
            raise InputError(f"offsets: expected an array of numbers, got {kind}") from exc
        if off.ndim != 2 or off.shape[0] < 1 or off.shape[1] < 1:
            raise ShapeError(f"offsets: expected shape (N, D), got {off.shape}")
        if not np.all(np.isfinite(off)):
            raise InputError(f"offsets: formation {self.name!r} contains NaN or inf")
        if self.dimension is None:
            dim = off.shape[1]
        else:
            dim = int(self.dimension)
            if dim != off.shape[1]:
                raise ShapeError(f"dimension: expected {off.shape[1]} (offsets are {off.shape}), got {dim}")
        off.setflags(write=False)
        object.__setattr__(self, "offsets", off)
        object.__setattr__(self, "dimension", dim)

    @property
    def n_vehicles(self) -> int:
        """Number of vehicles N."""
        return int(self.offsets.shape[0])

    def min_separation(self) -> float:
        """Smallest distance between two vehicles (``inf`` for one vehicle)."""
        return pairwise_min_distance(self.offsets)[0]

    def positions(self, center: ArrayLike | None = None) -> Array:
        """Absolute positions, shape (N, D), around ``center`` (D,) (default the origin).

        Parameters
        ----------
        center : array_like, shape (D,), optional
            Where the group's center is (default the origin).
        """
        if center is None:
            return np.array(self.offsets)
        c = np.asarray(center, dtype=float)
        if c.shape != (self.dimension,):
            raise ShapeError(f"center: expected shape ({self.dimension},), got {c.shape}")
        return self.offsets + c

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Formation):
            return NotImplemented
        return self.name == other.name and np.array_equal(self.offsets, other.offsets)

    __hash__ = None  # type: ignore[assignment]


def _check(n: Any, spacing: Any, dimension: Any, planar: bool = True) -> tuple[int, float, int]:
    n = count(n, "n", 1)
    try:
        s = float(spacing)
    except (TypeError, ValueError) as exc:
        raise InputError(f"spacing: expected a number, got {spacing!r}") from exc
    if not np.isfinite(s) or s <= 0:
        raise InputError(f"spacing: must be positive and finite, got {spacing!r}")
    allowed = (2, 3) if planar else (3,)
    if dimension not in allowed:
        raise InputError(f"dimension: expected one of {allowed}, got {dimension!r}")
    return int(n), s, int(dimension)


def _finish(name: str, xy: Array, dimension: int, spacing: float) -> Formation:
    off = xy - xy.mean(axis=0)
    if off.shape[1] < dimension:
        off = np.hstack([off, np.zeros((off.shape[0], dimension - off.shape[1]))])
    # Centring adds round-off of order 1e-15 relative; snap it away so symmetric formations stay exact.
    off[np.abs(off) < 1e-12 * max(1.0, float(np.abs(off).max(initial=0.0)))] = 0.0
    # Trigonometry and centring can leave the nearest pair a few ulps short of ``spacing``:
    # stretch by that much, so that "at least spacing apart" holds in floating point too.
    nudge = 4.0 * np.finfo(float).eps
    while (dmin := pairwise_min_distance(off)[0]) < spacing:
        off = off * (spacing / dmin) * (1.0 + nudge)
        nudge *= 2.0
    return Formation(name, off)


def line(n: int, spacing: float, *, dimension: int = 2, name: str = "line") -> Formation:
    """``n`` vehicles evenly spaced along the x axis.

    Parameters
    ----------
    n : int
        Number of vehicles.
    spacing : float
        Distance between neighbours (metres).
    dimension : {2, 3}
        Spatial dimension (extra axes are zero).
    name : str
        Name of the formation.

    Returns
    -------
    Formation
    """
    n, s, d = _check(n, spacing, dimension)
    xy = np.zeros((n, 2))
    xy[:, 0] = np.arange(n) * s
    return _finish(name, xy, d, s)


def wedge(
    n: int, spacing: float, *, half_angle: float = np.pi / 4, dimension: int = 2, name: str = "wedge"
) -> Formation:
    """Place a V with the leader at the apex (pointing +y) and the others alternating on two arms.

    Parameters
    ----------
    n : int
        Number of vehicles.
    spacing : float
        Distance between neighbours on an arm (metres); every pair is at least this far apart.
    half_angle : float
        Angle (radians) between each arm and the -y axis, in [pi/6, pi/2]; below pi/6
        the two arms come closer than ``spacing``.
    dimension : {2, 3}
        Spatial dimension.
    name : str
        Name of the formation.

    Returns
    -------
    Formation
    """
    n, s, d = _check(n, spacing, dimension)
    if not np.pi / 6 - 1e-12 <= half_angle <= np.pi / 2 + 1e-12:
        raise InputError(f"half_angle: expected a value in [pi/6, pi/2] radians, got {half_angle!r}")
    k = np.arange(n)
    rank = (k + 1) // 2
    side = np.where(k % 2 == 1, -1.0, 1.0)
    xy = np.stack([side * rank * s * np.sin(half_angle), -rank * s * np.cos(half_angle)], axis=1)
    return _finish(name, xy, d, s)


def circle(n: int, spacing: float, *, phase: float = 0.0, dimension: int = 2, name: str = "circle") -> Formation:
    """``n`` vehicles evenly spaced on a circle whose chord between neighbours is ``spacing``.

    Parameters
    ----------
    n : int
        Number of vehicles.
    spacing : float
        Distance between neighbours on the circle (metres).
    phase : float
        Angle (radians) of the first vehicle.
    dimension : {2, 3}
        Spatial dimension.
    name : str
        Name of the formation.

    Returns
    -------
    Formation
    """
    n, s, d = _check(n, spacing, dimension)
    if n == 1:
        return _finish(name, np.zeros((1, 2)), d, s)
    radius = s / (2.0 * np.sin(np.pi / n))
    ang = phase + 2.0 * np.pi * np.arange(n) / n
    return _finish(name, radius * np.stack([np.cos(ang), np.sin(ang)], axis=1), d, s)


def diamond(n: int, spacing: float, *, dimension: int = 2, name: str = "diamond") -> Formation:
    """Place a circle that starts at the top: for ``n = 4``, top, left, bottom and right vertices.

    See :func:`circle` for the parameters.

    Parameters
    ----------
    n : int
        Number of vehicles.
    spacing : float
        Distance between neighbours (m).
    dimension : int, default 2
        D (the circle lies in the first two axes).
    name : str, default "diamond"
        The formation's name.
    """
    return circle(n, spacing, phase=np.pi / 2, dimension=dimension, name=name)


def grid(n: int, spacing: float, *, columns: int | None = None, dimension: int = 2, name: str = "grid") -> Formation:
    """``n`` vehicles on a square lattice, filled row by row from the top.

    Parameters
    ----------
    n : int
        Number of vehicles.
    spacing : float
        Lattice step (metres).
    columns : int, optional
        Vehicles per row (default ``ceil(sqrt(n))``).
    dimension : {2, 3}
        Spatial dimension.
    name : str
        Name of the formation.

    Returns
    -------
    Formation
    """
    n, s, d = _check(n, spacing, dimension)
    cols = int(np.ceil(np.sqrt(n))) if columns is None else columns
    cols = count(cols, "columns", 1)
    k = np.arange(n)
    xy = np.stack([(k % cols) * s, -(k // cols) * s], axis=1).astype(float)
    return _finish(name, xy, d, s)


def rectangle(
    n: int, spacing: float, *, columns: int | None = None, dimension: int = 2, name: str = "rectangle"
) -> Formation:
    """Place a :func:`grid` named ``"rectangle"`` (for ``n = 4``: a 2 x 2 square).

    Parameters
    ----------
    n : int
        Number of vehicles.
    spacing : float
        Distance between neighbours (m).
    columns : int, optional
        Vehicles per row (as :func:`grid`).
    dimension : int, default 2
        D (the grid lies in the first two axes).
    name : str, default "rectangle"
        The formation's name.
    """
    return grid(n, spacing, columns=columns, dimension=dimension, name=name)


def sphere(n: int, spacing: float, *, name: str = "sphere") -> Formation:
    """``n`` vehicles on a Fibonacci sphere, scaled so that the nearest pair is ``spacing`` apart.

    Parameters
    ----------
    n : int
        Number of vehicles.
    spacing : float
        Distance of the nearest pair (metres).
    name : str
        Name of the formation.

    Returns
    -------
    Formation
        Three-dimensional, centred on the origin.
    """
    n, s, _ = _check(n, spacing, 3, planar=False)
    if n == 1:
        return Formation(name, np.zeros((1, 3)))
    k = np.arange(n) + 0.5
    z = 1.0 - 2.0 * k / n
    r = np.sqrt(1.0 - z * z)
    golden = np.pi * (3.0 - np.sqrt(5.0))
    ang = golden * k
    unit = np.stack([r * np.cos(ang), r * np.sin(ang), z], axis=1)
    dmin = pairwise_min_distance(unit)[0]
    # Scale by the measured nearest pair, so the guarantee holds exactly, whatever n.
    return _finish(name, unit * (s / dmin), 3, s)
