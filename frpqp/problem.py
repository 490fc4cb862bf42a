"""The FRP problem: group configurations and a frozen, validated problem object.

Arrays are checked once, here, at the public boundary; the layers above trust
them. Messages name the argument, the shape expected and the shape given.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InputError, SeparationError, ShapeError

__all__ = ["Configuration", "Problem", "Region", "positive_scalar"]

Array = NDArray[Any]  # float arrays, and int index arrays alike


def _finite_array(value: ArrayLike, name: str) -> Array:
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name}: expected an array of numbers, got {type(value).__name__}") from exc
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise InputError(f"{name}: contains NaN or inf (first at index {tuple(int(b) for b in bad)})")
    arr.setflags(write=False)
    return arr


def _finite_scalar(value: Any, name: str) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name}: expected a number, got {value!r}") from exc
    if not np.isfinite(x):
        raise InputError(f"{name}: must be finite, got {x}")
    return x


def positive_scalar(value: Any, name: str) -> float:
    """``value`` as a float that is positive and finite; an :class:`InputError` naming ``name`` otherwise."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected a number, got {value!r}") from None
    if not (np.isfinite(x) and x > 0):
        raise InputError(f"{name}: must be positive and finite, got {value!r}")
    return x


@dataclass(frozen=True, eq=False)
class Configuration:
    """Positions, velocities and accelerations of N vehicles at one instant.

    Parameters
    ----------
    p : array_like, shape (N, D)
        Positions (metres).
    v, a : array_like, shape (N, D), optional
        Velocities and accelerations; ``None`` means zero (hover).
    """

    p: Array
    v: Array = field(default=None)  # type: ignore[assignment,arg-type]
    a: Array = field(default=None)  # type: ignore[assignment,arg-type]

    def __post_init__(self) -> None:
        p = _finite_array(self.p, "p")
        if p.ndim != 2 or p.shape[0] < 1 or p.shape[1] < 1:
            raise ShapeError(f"p: expected shape (N, D), got {p.shape}")
        object.__setattr__(self, "p", p)
        for name in ("v", "a"):
            value = getattr(self, name)
            if value is None:
                arr = np.zeros_like(p)
                arr.setflags(write=False)
            else:
                arr = _finite_array(value, name)
                if arr.shape != p.shape:
                    raise ShapeError(f"{name}: expected shape {p.shape} (as p), got {arr.shape}")
            object.__setattr__(self, name, arr)

    @property
    def n_vehicles(self) -> int:
        """Number of vehicles N."""
        return int(self.p.shape[0])

    @property
    def dim(self) -> int:
        """Spatial dimension D."""
        return int(self.p.shape[1])

    @classmethod
    def coerce(cls, value: Configuration | ArrayLike, name: str) -> Configuration:
        """Return ``value`` as a configuration; an (N, D) array means rest at those positions."""
        if isinstance(value, Configuration):
            return value
        try:
            return cls(value)  # type: ignore[arg-type]
        except InputError as exc:
            raise type(exc)(f"{name}: {exc}") from None

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Configuration):
            return NotImplemented
        return all(np.array_equal(getattr(self, k), getattr(other, k)) for k in ("p", "v", "a"))

    __hash__ = None  # type: ignore[assignment]


@dataclass(frozen=True, eq=False)
class Region:
    """An axis-aligned box that vehicle ``vehicle`` must not leave, for all t in [0, T].

    Parameters
    ----------
    vehicle : int
        Index of the vehicle.
    lower, upper : array_like, shape (D,)
        Absolute bounds (metres), ``lower < upper``.
    """

    vehicle: int
    lower: Array
    upper: Array

    def __post_init__(self) -> None:
        lo = _finite_array(self.lower, "regions.lower")
        hi = _finite_array(self.upper, "regions.upper")
        if lo.ndim != 1 or hi.shape != lo.shape:
            raise ShapeError(f"regions: lower and upper must be (D,) arrays, got {lo.shape} and {hi.shape}")
        if np.any(hi <= lo):
            raise InputError(f"regions: every lower bound must be below its upper bound, got {lo} and {hi}")
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)
        object.__setattr__(self, "vehicle", int(self.vehicle))


def _coerce_regions(regions: Any, n: int, d: int) -> tuple[Region, ...]:
    if regions is None:
        return ()
    if isinstance(regions, (Region, dict)):
        regions = [regions]
    out = []
    for r in regions:
        if isinstance(r, dict):
            try:
                r = Region(r["vehicle"], r["lower"], r["upper"])
            except KeyError as exc:
                raise InputError(f"regions: each region needs 'vehicle', 'lower' and 'upper', missing {exc}") from None
        elif not isinstance(r, Region):
            if len(r) != 3:
                raise InputError("regions: each region is (vehicle, lower, upper)")
            r = Region(*r)
        if not 0 <= r.vehicle < n:
            raise InputError(f"regions: vehicle {r.vehicle} out of range for {n} vehicles")
        if r.lower.shape != (d,):
            raise ShapeError(f"regions: expected lower/upper of shape ({d},), got {r.lower.shape}")
        out.append(r)
    return tuple(out)


def _coerce_weights(W: Any, n: int, d: int) -> Array:
    if W is None or (isinstance(W, str) and W == "identity"):
        w = np.ones((n, d))
    else:
        arr = _finite_array(W, "W")
        if arr.ndim == 0:
            w = np.full((n, d), float(arr))
        elif arr.shape == (n,):
            w = np.repeat(arr[:, None], d, axis=1)
        elif arr.shape == (n, d):
            w = np.array(arr)
        else:
            raise ShapeError(f"W: expected a scalar, shape ({n},) or ({n}, {d}), got {arr.shape}")
    if np.any(w <= 0):
        raise InputError(f"W: weights must be positive, got minimum {w.min()}")
    w.setflags(write=False)
    return w


def pairwise_min_distance(p: Array) -> tuple[float, int, int]:
    """Smallest distance between two rows of ``p`` (N, D) and the pair (i, j), i < j."""
    n = p.shape[0]
    if n < 2:
        return float("inf"), -1, -1
    if n <= 2048:
        # Squares of coordinates scaled by a power of two neither overflow nor underflow, and
        # the scaling is exact: ties are broken as without it.
        top = float(np.max(np.abs(p)))
        scale = math.ldexp(1.0, math.frexp(top)[1]) if 0.0 < top < np.inf else 1.0
        q = p / scale
        d2 = np.sum((q[:, None, :] - q[None, :, :]) ** 2, axis=-1)
        d2[np.diag_indices(n)] = np.inf
        k = int(np.argmin(d2))
        i, j = divmod(k, n)
        return float(np.sqrt(d2[i, j]) * scale), min(i, j), max(i, j)
    from scipy.spatial import cKDTree

    dist, idx = cKDTree(p).query(p, k=2)
    i = int(np.argmin(dist[:, 1]))
    j = int(idx[i, 1])
    return float(dist[i, 1]), min(i, j), max(i, j)


@dataclass(frozen=True, eq=False)
class Problem:
    """A validated FRP instance.

    Parameters
    ----------
    initial, final : Configuration or array_like, shape (N, D)
        Group configurations at t = 0 and t = T.
    T : float
        Duration (seconds), > 0.
    eps : float
        Minimum separation (metres), > 0.
    K : int
        Order of the input polynomial, >= 4.
    W : None, float, array_like of shape (N,) or (N, D)
        Diagonal input weights (default identity).
    a_max, v_max : float, optional
        Bounds on ||a_i(t)|| and ||v_i(t)|| for all t.
    regions : sequence of Region, dict or (vehicle, lower, upper), optional
        Boxes that given vehicles must not leave, for all t.
    samples : int or None
        Number of uniform sample times for the separation half-spaces; ``None``
        picks ``max(16, 4 (K + 2))``. More are added lazily where the
        continuous-time certificate finds a violation.
    """

    initial: Configuration
    final: Configuration
    T: float
    eps: float
    K: int = 4
    W: Array = field(default=None)  # type: ignore[assignment,arg-type]
    a_max: float | None = None
    v_max: float | None = None
    regions: tuple[Region, ...] = ()
    samples: int | None = None

    def __post_init__(self) -> None:
        init = Configuration.coerce(self.initial, "initial")
        fin = Configuration.coerce(self.final, "final")
        if fin.p.shape != init.p.shape:
            raise ShapeError(f"final: expected shape {init.p.shape} (as initial), got {fin.p.shape}")
        object.__setattr__(self, "initial", init)
        object.__setattr__(self, "final", fin)
        T = _finite_scalar(self.T, "T")
        if T <= 0:
            raise InputError(f"T: the duration must be positive, got {T}")
        if not 1e-6 <= T <= 1e9:
            raise InputError(f"T: {T:g} s cannot be right (a reconfiguration lasts between 1e-6 s and 1e9 s); "
                             "give T in seconds")
        eps = _finite_scalar(self.eps, "eps")
        if eps <= 0:
            raise InputError(f"eps: the minimum separation must be positive, got {eps}")
        object.__setattr__(self, "T", T)
        object.__setattr__(self, "eps", eps)
        if isinstance(self.K, bool) or not isinstance(self.K, (int, np.integer)):
            raise InputError(f"K: expected an integer, got {self.K!r}")
        if self.K < 4:
            raise InputError(
                f"K: must be >= 4, got {self.K}: each axis has 4 boundary conditions "
                "(a(0), a(T), v(T), p(T)) on K+1 input coefficients, so K >= 4 leaves a free one"
            )
        if self.K > 16:
            raise InputError(f"K: must be <= 16 for a well-conditioned basis, got {self.K}")
        object.__setattr__(self, "K", int(self.K))
        n, d = init.p.shape
        object.__setattr__(self, "W", _coerce_weights(self.W, n, d))
        for name in ("a_max", "v_max"):
            value = getattr(self, name)
            if value is not None:
                x = _finite_scalar(value, name)
                if x <= 0:
                    raise InputError(f"{name}: must be positive, got {x}")
                object.__setattr__(self, name, x)
        object.__setattr__(self, "regions", _coerce_regions(self.regions, n, d))
        if self.samples is not None:
            if isinstance(self.samples, bool) or not isinstance(self.samples, (int, np.integer)) or self.samples < 2:
                raise InputError(f"samples: expected an integer >= 2, got {self.samples!r}")
            object.__setattr__(self, "samples", int(self.samples))
        for name, cfg in (("initial", init), ("final", fin)):
            dmin, i, j = pairwise_min_distance(cfg.p)
            if dmin < eps:
                raise SeparationError(
                    f"{name}: vehicles {i} and {j} are {dmin:.6g} apart, less than eps = {eps:g}"
                )
        for r in self.regions:
            for name, cfg in (("initial", init), ("final", fin)):
                p = cfg.p[r.vehicle]
                if np.any(p < r.lower) or np.any(p > r.upper):
                    raise InputError(
                        f"regions: vehicle {r.vehicle} starts or ends outside its region "
                        f"({name} position {p.tolist()}, box {r.lower.tolist()}..{r.upper.tolist()})"
                    )

    @property
    def n_vehicles(self) -> int:
        """Number of vehicles N."""
        return self.initial.n_vehicles

    @property
    def dim(self) -> int:
        """Spatial dimension D."""
        return self.initial.dim

    @property
    def n_samples(self) -> int:
        """Number of uniform sample times used before lazy refinement."""
        return self.samples if self.samples is not None else max(16, 4 * (self.K + 2))
