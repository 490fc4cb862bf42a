"""Keep-out obstacles: spheres (discs in 2-D) and vertical cylinders that every vehicle stays out of.

An obstacle is a center and a radius; its :attr:`~Obstacle.axes` say which coordinates
count. Every vehicle's position stays at least ``radius`` from the center in those axes,
for all t in [0, T]: for a :class:`Sphere` the distance to its center point, for a
:class:`Cylinder` (vertical, of infinite height) the distance to its vertical axis, the
xy part of the position only. In 2-D a cylinder is a disc, the same as a sphere there.
The planner certifies the clearance exactly (:mod:`frpqp.plan.certificate`).

Numbers follow :class:`frpqp.Problem`'s rule: ints and floats (numpy's too), finite; bools,
strings and complex numbers are refused, with the argument named.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from .arrays import Array
from .errors import InputError, ShapeError
from .numbers import describe, finite_array, positive_scalar

__all__ = [
    "Obstacle",
    "Sphere",
    "Cylinder",
    "obstacle_from_dict",
    "obstacle_to_dict",
    "coerce_obstacles",
    "check_outside",
    "obstacle_arrays",
    "OBSTACLE_KINDS",
]


def _vector(value: Any, name: str) -> Array:
    """``value`` as a read-only 1-D float array of finite real numbers (the rule of :mod:`frpqp.numbers`)."""
    arr = finite_array(value, name)
    if arr.ndim != 1 or arr.size == 0:
        raise ShapeError(f"{name}: expected a 1-D array of coordinates, got shape {arr.shape}")
    return arr


@dataclass(frozen=True, eq=False)
class Obstacle:
    """A keep-out zone: every vehicle stays at least ``radius`` from ``center`` in the coordinates :attr:`axes`.

    Parameters
    ----------
    center : array_like, shape (len(axes),)
        The center (metres), in the obstacle's axes.
    radius : float
        Positive, finite (metres).
    """

    center: Array
    radius: float
    kind: ClassVar[str] = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _vector(self.center, "center"))
        object.__setattr__(self, "radius", positive_scalar(self.radius, "radius"))

    @property
    def axes(self) -> tuple[int, ...]:
        """The coordinates that count for the distance (indices into a position of D axes)."""
        return tuple(range(self.center.size))

    def check_dim(self, dim: int) -> None:
        """Refuse an obstacle that does not fit positions of ``dim`` axes (:class:`ShapeError`).

        Parameters
        ----------
        dim : int
            Axes of the problem's positions.
        """
        if self.center.size != dim:
            raise ShapeError(
                f"center: a {type(self).__name__} in {dim}-D needs a center of shape ({dim},), "
                f"got ({self.center.size},)"
            )

    def distance(self, p: ArrayLike) -> Array:
        """Distance from points to the obstacle's center in its axes.

        Parameters
        ----------
        p : array_like, shape (..., D)
            Positions.

        Returns
        -------
        ndarray, shape (...)
        """
        q = np.asarray(p, dtype=float)[..., list(self.axes)] - self.center
        return np.sqrt(np.sum(q * q, axis=-1))

    def describe(self) -> str:
        """``"Sphere at [x, y, z], radius r"``, for messages."""
        return f"{type(self).__name__} at {[float(f'{c:.6g}') for c in self.center]}, radius {self.radius:g}"

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Obstacle):
            return NotImplemented
        return type(self) is type(other) and self.radius == other.radius and np.array_equal(self.center, other.center)

    __hash__ = None  # type: ignore[assignment]


@dataclass(frozen=True, eq=False)
class Sphere(Obstacle):
    """A ball (a disc in 2-D): every vehicle stays at least ``radius`` from the point ``center``.

    Parameters
    ----------
    center : array_like, shape (D,)
        The center (metres).
    radius : float
        Positive, finite (metres).

    Examples
    --------
    >>> import frpqp
    >>> frpqp.Sphere([10.0, 0.0, 5.0], 2.0).describe()
    'Sphere at [10.0, 0.0, 5.0], radius 2'
    """

    kind: ClassVar[str] = "sphere"


@dataclass(frozen=True, eq=False)
class Cylinder(Obstacle):
    """A vertical cylinder of infinite height: every vehicle's xy position stays ``radius`` from ``center``.

    In 2-D it is a disc (the same as a :class:`Sphere` there).

    Parameters
    ----------
    center : array_like, shape (2,)
        The axis's (x, y) (metres).
    radius : float
        Positive, finite (metres).
    """

    kind: ClassVar[str] = "cylinder"

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.center.size != 2:
            raise ShapeError(f"center: a Cylinder's center is its axis's (x, y), shape (2,), got ({self.center.size},)")

    @property
    def axes(self) -> tuple[int, ...]:
        """(0, 1): only x and y count."""
        return (0, 1)

    def check_dim(self, dim: int) -> None:
        """Refuse a cylinder in fewer than 2 dimensions (:class:`ShapeError`).

        Parameters
        ----------
        dim : int
            Axes of the problem's positions.
        """
        if dim < 2:
            raise ShapeError(f"center: a Cylinder needs positions of 2 or more axes, got D = {dim}")


OBSTACLE_KINDS: dict[str, type[Obstacle]] = {"sphere": Sphere, "cylinder": Cylinder}
"""Document kinds of the obstacles (``"kind"`` field of a problem document's obstacle)."""


def obstacle_to_dict(obstacle: Obstacle) -> dict[str, Any]:
    """The JSON object of an obstacle: ``{"kind": "sphere", "center": [...], "radius": r}``.

    Parameters
    ----------
    obstacle : Obstacle
        A :class:`Sphere` or :class:`Cylinder`.
    """
    return {"kind": obstacle.kind, "center": obstacle.center.tolist(), "radius": float(obstacle.radius)}


def obstacle_from_dict(d: Mapping[str, Any]) -> Obstacle:
    """The obstacle of a JSON object as :func:`obstacle_to_dict` writes it (:class:`InputError` if malformed).

    Parameters
    ----------
    d : mapping
        The JSON object.
    """
    for key in ("kind", "center", "radius"):
        if key not in d:
            raise InputError(f"an obstacle needs 'kind', 'center' and 'radius', missing {key!r}")
    extra = sorted(set(d) - {"kind", "center", "radius"})
    if extra:
        raise InputError(f"unknown field {extra[0]!r} of an obstacle (allowed: kind, center, radius)")
    cls = OBSTACLE_KINDS.get(d["kind"]) if isinstance(d["kind"], str) else None
    if cls is None:
        raise InputError(f"kind: expected one of {sorted(OBSTACLE_KINDS)}, got {d['kind']!r}")
    return cls(d["center"], d["radius"])


def coerce_obstacles(obstacles: Any, dim: int, max_coordinate: float = math.inf) -> tuple[Obstacle, ...]:
    """Obstacles as a tuple, each checked against positions of ``dim`` axes.

    Parameters
    ----------
    obstacles : None, Obstacle, dict or iterable of them
        Each an :class:`Obstacle` or a dict ``{"kind": "sphere" | "cylinder", "center": [...], "radius": r}``.
    dim : int
        Spatial dimension D of the problem.
    max_coordinate : float
        Largest |center coordinate| and radius accepted (metres).

    Raises
    ------
    InputError, ShapeError
        ``"obstacles: ..."`` or ``"obstacles[k]: ..."``, naming the field and what was given.
    """
    if obstacles is None:
        return ()
    if isinstance(obstacles, (Obstacle, Mapping)):
        obstacles = [obstacles]
    if isinstance(obstacles, (str, bytes)) or not isinstance(obstacles, Iterable):
        raise InputError(
            "obstacles: expected a sequence of obstacles (each a frpqp.Sphere, a frpqp.Cylinder or a dict with "
            f"'kind', 'center' and 'radius'), got {describe(obstacles)}"
        )
    out = []
    for k, o in enumerate(obstacles):
        try:
            if isinstance(o, Mapping):
                o = obstacle_from_dict(o)
            elif not isinstance(o, Obstacle):
                raise InputError(f"expected a frpqp.Sphere, a frpqp.Cylinder or a dict, got {describe(o)}")
            o.check_dim(dim)
            if float(np.max(np.abs(o.center))) > max_coordinate or o.radius > max_coordinate:
                raise InputError(
                    f"a center coordinate or a radius beyond what frpqp accepts (<= {max_coordinate:g} m, "
                    f"got {o.describe()}); give positions in metres"
                )
        except InputError as exc:
            raise type(exc)(f"obstacles[{k}]: {exc}") from None
        out.append(o)
    return tuple(out)


def check_outside(obstacles: Sequence[Obstacle], p: Array, name: str) -> None:
    """Refuse positions ``p`` (N, D) inside an obstacle: ``"{name}: vehicle i is d m from obstacle k (...)"``.

    Parameters
    ----------
    obstacles : sequence of Obstacle
        The keep-out zones.
    p : ndarray, shape (N, D)
        Positions (a configuration's).
    name : str
        The argument's name (``"initial"``, ``"final"``), which starts the message.
    """
    for k, o in enumerate(obstacles):
        dist = o.distance(p)
        inside = np.flatnonzero(dist < o.radius)
        if inside.size:
            v = int(inside[np.argmin(dist[inside])])
            raise InputError(
                f"{name}: vehicle {v} is {dist[v]:.6g} m from obstacle {k} ({o.describe()}), inside it; "
                "every vehicle must start and end outside the obstacles"
            )


def obstacle_arrays(obstacles: Sequence[Obstacle], dim: int) -> tuple[Array, Array, Array]:
    """The obstacles as arrays for vectorised work: mask (M, D) of the axes that count, centers (M, D), radii (M,).

    A center's coordinates outside its axes are 0 (the mask zeroes them anyway).

    Parameters
    ----------
    obstacles : sequence of Obstacle
        The keep-out zones (M of them).
    dim : int
        The dimension D.
    """
    m = len(obstacles)
    mask, center = np.zeros((m, dim)), np.zeros((m, dim))
    for k, o in enumerate(obstacles):  # a loop over obstacles, once per problem
        mask[k, list(o.axes)] = 1.0
        center[k, list(o.axes)] = o.center
    radius = np.array([o.radius for o in obstacles], dtype=float)
    for a in (mask, center, radius):
        a.setflags(write=False)
    return mask, center, radius
