"""The FRP problem: group configurations and a frozen, validated problem object.

Arrays are checked once, here, at the public boundary; the layers above trust
them. Messages name the argument, the shape expected and the shape given.

Numbers follow the one rule of :mod:`frpqp.numbers` (Python and numpy ints and floats, and 0-d
arrays of them, are numbers; bools, strings and complex numbers are not). :class:`Problem`
refuses a coordinate beyond :data:`MAX_COORDINATE`; :func:`check_magnitudes` (run by
:func:`frpqp.solve_problem`) what the solver cannot certify.

Longer than 500 lines: every field's check with its message, and Problem.replace's re-validation of what changes.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Iterable
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .arrays import Array
from .errors import InputError, SeparationError, ShapeError
from .numbers import describe as _describe
from .numbers import finite_array as _finite_array
from .numbers import first_index as _first_index
from .numbers import integer as _integer
from .numbers import number as _number
from .numbers import positive_scalar
from .obstacles import Obstacle, check_outside, coerce_obstacles

__all__ = ["Configuration", "Problem", "Region", "check_magnitudes", "positive_scalar"]


# Accepted magnitudes, measured (docs/bad-inputs.md, "Magnitudes"): 2-, 4- and 5-vehicle swaps
# scaled by 10**k, k in -300..300, durations 1e-6..1e9 s, offsets up to 1e16, K = 4..16. Each
# bound keeps a margin of 10 or more from where certification starts to fail.
MAX_COORDINATE = 1e12
"""Largest |coordinate| of an initial or final position (m): the certificate squares distances."""
MIN_EPS = 1e-6
"""Smallest eps (m) that :func:`frpqp.solve` takes: below ~1e-8 m the SCP's absolute thresholds fail."""
MIN_EPS_RATIO = 1e-9
"""Smallest eps / (largest |coordinate|) that :func:`frpqp.solve` takes (failures from 1e-10 down)."""
MAX_MEAN_SPEED = 1e5
"""Largest motion / T (m/s) that :func:`frpqp.solve` takes (boundary error <= 2e-15 x peak; fails ~5e6)."""
MAX_MEAN_ACCEL = 1e5
"""Largest motion / T^2 (m/s^2) that :func:`frpqp.solve` takes (boundary error <= 1e-15 x peak; fails ~7e6)."""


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
                arr = np.zeros(p.shape)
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
        object.__setattr__(self, "vehicle", _integer(self.vehicle, "regions.vehicle", "an integer index"))


def _coerce_regions(regions: Any, n: int, d: int) -> tuple[Region, ...]:
    if regions is None:
        return ()
    if isinstance(regions, (Region, dict)):
        regions = [regions]
    if isinstance(regions, (str, bytes)) or not isinstance(regions, Iterable):
        raise InputError(
            "regions: expected a sequence of regions (each a Region, a dict with 'vehicle', 'lower' and "
            f"'upper', or a (vehicle, lower, upper) tuple), got {_describe(regions)}"
        )
    out = []
    for r in regions:
        if isinstance(r, dict):
            try:
                r = Region(r["vehicle"], r["lower"], r["upper"])
            except KeyError as exc:
                raise InputError(f"regions: each region needs 'vehicle', 'lower' and 'upper', missing {exc}") from None
        elif not isinstance(r, Region):
            if isinstance(r, (str, bytes)) or not hasattr(r, "__len__") or len(r) != 3:
                raise InputError(
                    f"regions: each region is a Region, a dict or a (vehicle, lower, upper) tuple, got {_describe(r)}"
                )
            r = Region(*r)
        if not 0 <= r.vehicle < n:
            raise InputError(f"regions: vehicle {r.vehicle} out of range for {n} vehicles")
        if r.lower.shape != (d,):
            raise ShapeError(f"regions: expected lower/upper of shape ({d},), got {r.lower.shape}")
        out.append(r)
    return tuple(out)


def _coerce_ellipsoid(ellipsoid: Any, d: int) -> tuple[float, ...] | None:
    """The axis scales of the separation norm ``||(p_i - p_j) / ellipsoid||`` as a tuple, or None (a sphere)."""
    if ellipsoid is None:
        return None
    if isinstance(ellipsoid, (str, bytes)) or not isinstance(ellipsoid, Iterable):
        raise InputError(
            f"ellipsoid: expected None or a sequence of {d} positive axis scales, got {_describe(ellipsoid)}"
        )
    scales = _finite_array(list(ellipsoid), "ellipsoid")
    if scales.shape != (d,):
        raise ShapeError(f"ellipsoid: expected {d} axis scales (one per axis, D = {d}), got shape {scales.shape}")
    if np.any(scales <= 0) or np.any(scales < 1e-3) or np.any(scales > 1e3):
        raise InputError(
            f"ellipsoid: every axis scale must be positive, between 1e-3 and 1e3 (the shape; eps gives "
            f"the size), got {scales.tolist()}"
        )
    return tuple(float(x) for x in scales)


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
    if (w <= 0).any():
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
        top = float(abs(p).max())
        scale = math.ldexp(1.0, math.frexp(top)[1]) if 0.0 < top < np.inf else 1.0
        q = p / scale
        d2 = ((q[:, None, :] - q[None, :, :]) ** 2).sum(axis=-1)
        d2.flat[:: n + 1] = np.inf  # the diagonal
        k = int(d2.argmin())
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
    ellipsoid : sequence of D positive floats, optional
        Axis scales of the separation norm: every pair keeps ``||(p_i(t) - p_j(t)) / ellipsoid|| >= eps``
        (elementwise division; ``None``, the default, is the sphere ``||p_i - p_j|| >= eps``).
    obstacles : sequence of Obstacle or dict, optional
        Keep-out zones (:class:`frpqp.Sphere`, :class:`frpqp.Cylinder`, or dicts
        ``{"kind": "sphere" | "cylinder", "center": [...], "radius": r}``): every vehicle stays at least
        ``radius`` from each, for all t.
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
    ellipsoid: tuple[float, ...] | None = None
    obstacles: tuple[Obstacle, ...] = ()

    def __post_init__(self) -> None:
        self._validate(None)

    def replace(self, **changes: Any) -> Problem:
        """A copy with the fields ``changes`` names replaced, validated as a new problem would be.

        What ``dataclasses.replace(problem, **changes)`` gives (the same problem, or the same error),
        checking only what the changes can break: a new initial configuration, for one, is checked
        for shape, magnitude and its own separation, obstacles and regions, not the final one, the
        weights or the obstacles again. A change of N or D validates everything.

        Parameters
        ----------
        **changes
            New values of fields of :class:`Problem` (``initial=...``, ``T=...``, ...), taken as the
            constructor takes them.

        Returns
        -------
        Problem
            A new problem (this one is not changed).
        """
        unknown = sorted(set(changes) - set(_FIELDS))
        if unknown:
            raise TypeError(f"Problem.replace: unknown field(s) {unknown}; the fields are {list(_FIELDS)}")
        new = object.__new__(Problem)
        new.__dict__.update(self.__dict__)
        for name, value in changes.items():
            object.__setattr__(new, name, value)
        known = _CLOSEST.get(self)
        if known and "ellipsoid" not in changes:  # a configuration's closest pair stays while it and the norm do
            kept = {name: pair for name, pair in known.items() if name not in changes}
            if kept:
                _CLOSEST[new] = kept
        new._validate(set(changes), self.initial.p.shape)
        return new

    def closest_pair(self, name: str) -> tuple[float, int, int]:
        """The closest pair (distance, i, j), i < j, of the ``"initial"`` or ``"final"`` configuration.

        In the separation norm ``||(p_i - p_j) * (1 / ellipsoid)||``; (inf, -1, -1) for one vehicle.
        Computed once (:meth:`replace` carries it while the configuration and the ellipsoid stay).

        Parameters
        ----------
        name : {"initial", "final"}
            The configuration.
        """
        known = _CLOSEST.get(self)
        if known is None:
            known = _CLOSEST[self] = {}
        got = known.get(name)
        if got is None:
            p = getattr(self, name).p
            scaled = p if self.ellipsoid is None else p * (1.0 / np.asarray(self.ellipsoid))
            got = known[name] = pairwise_min_distance(scaled)
        return got

    def _validate(self, changed: set[str] | None, shape: tuple[int, ...] | None = None) -> None:
        """Coerce and check the fields; only the ``changed`` ones and what depends on them (None: all).

        ``shape`` is the (N, D) the unchanged fields were checked for: another one checks them all.
        """
        every = changed is None
        if changed is None or changed & {"initial", "final"}:
            every = self._coerce_ends(changed, shape) or every
        touched = set(_FIELDS) if every or changed is None else changed
        if touched & {"T", "eps", "K"}:
            self._check_scalars()
        self._coerce_fields(touched)
        self._check_ends(touched)

    def _coerce_ends(self, changed: set[str] | None, shape: tuple[int, ...] | None) -> bool:
        """Both configurations coerced, the changed ones' coordinates checked; whether (N, D) is not ``shape``."""
        init = Configuration.coerce(self.initial, "initial")
        fin = Configuration.coerce(self.final, "final")
        if fin.p.shape != init.p.shape:
            raise ShapeError(f"final: expected shape {init.p.shape} (as initial), got {fin.p.shape}")
        for name, cfg in (("initial", init), ("final", fin)):
            if changed is not None and name not in changed:
                continue
            far = abs(cfg.p) > MAX_COORDINATE
            if far.any():
                at = _first_index(far)
                raise InputError(
                    f"{name}: p: a coordinate of {cfg.p[at]:g} m (at index {at}) is beyond what frpqp accepts "
                    f"(|coordinate| <= {MAX_COORDINATE:g} m); give positions in metres"
                )
        object.__setattr__(self, "initial", init)
        object.__setattr__(self, "final", fin)
        return init.p.shape != shape  # another N or D: every field is checked against it

    def _coerce_fields(self, touched: set[str]) -> None:
        """The ``touched`` fields besides the configurations and the scalars, coerced for this (N, D)."""
        n, d = self.initial.p.shape
        if "W" in touched:
            object.__setattr__(self, "W", _coerce_weights(self.W, n, d))
        for name in ("a_max", "v_max"):
            value = getattr(self, name)
            if name in touched and value is not None:
                x = _number(value, name)
                if x <= 0:
                    raise InputError(f"{name}: must be positive, got {x}")
                object.__setattr__(self, name, x)
        if "regions" in touched:
            object.__setattr__(self, "regions", _coerce_regions(self.regions, n, d))
        if "samples" in touched and self.samples is not None:
            samples = _integer(self.samples, "samples", "an integer >= 2")
            if samples < 2:
                raise InputError(f"samples: expected an integer >= 2, got {samples!r}")
            object.__setattr__(self, "samples", samples)
        if "ellipsoid" in touched:
            object.__setattr__(self, "ellipsoid", _coerce_ellipsoid(self.ellipsoid, d))
        if "obstacles" in touched:
            object.__setattr__(self, "obstacles", coerce_obstacles(self.obstacles, d, MAX_COORDINATE))

    def _check_scalars(self) -> None:
        """T, eps and K: numbers of the right kind, in the ranges frpqp works in."""
        T = _number(self.T, "T")
        if T <= 0:
            raise InputError(f"T: the duration must be positive, got {T}")
        if not 1e-6 <= T <= 1e9:
            raise InputError(
                f"T: {T:g} s cannot be right (a reconfiguration lasts between 1e-6 s and 1e9 s); give T in seconds"
            )
        eps = _number(self.eps, "eps")
        if eps <= 0:
            raise InputError(f"eps: the minimum separation must be positive, got {eps}")
        object.__setattr__(self, "T", T)
        object.__setattr__(self, "eps", eps)
        K = _integer(self.K, "K")
        if K < 4:
            raise InputError(
                f"K: must be >= 4, got {K}: each axis has 4 boundary conditions "
                "(a(0), a(T), v(T), p(T)) on K+1 input coefficients, so K >= 4 leaves a free one"
            )
        if K > 16:
            raise InputError(f"K: must be <= 16 for a well-conditioned basis, got {K}")
        object.__setattr__(self, "K", K)

    def _check_ends(self, touched: set[str]) -> None:
        """Both configurations keep eps (in the ellipsoid norm), stay out of obstacles and in their regions.

        Only what the ``touched`` fields can break: a configuration's separation when it, eps or the
        ellipsoid changed, its obstacles when it or they did, the regions when a configuration or they did.
        """
        init, fin, ellipsoid, obstacles = self.initial, self.final, self.ellipsoid, self.obstacles
        ends = [(name, cfg) for name, cfg in (("initial", init), ("final", fin))]
        for name, cfg in ends:
            if touched & {name, "eps", "ellipsoid"}:
                dmin, i, j = self.closest_pair(name)
                if dmin < self.eps:
                    norm = "" if ellipsoid is None else f" in the ellipsoid norm (axis scales {list(ellipsoid)})"
                    raise SeparationError(
                        f"{name}: vehicles {i} and {j} are {dmin:.6g} apart{norm}, less than eps = {self.eps:g}"
                    )
            if touched & {name, "obstacles"}:
                check_outside(obstacles, cfg.p, name)
        if not touched & {"initial", "final", "regions"}:
            return
        for r in self.regions:
            for name, cfg in ends:
                p = cfg.p[r.vehicle]
                if (p < r.lower).any() or (p > r.upper).any():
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


_FIELDS = tuple(f.name for f in fields(Problem))
_CLOSEST: weakref.WeakKeyDictionary[Problem, dict[str, tuple[float, int, int]]] = weakref.WeakKeyDictionary()


def check_magnitudes(problem: Problem) -> None:
    """Refuse magnitudes that :func:`frpqp.solve` cannot certify, though the problem is well posed.

    Run by :func:`frpqp.solve_problem` (a :class:`Problem` takes them: it may still be certified,
    saved or checked for units). Measured bounds (docs/bad-inputs.md, "Magnitudes"), margins >= 10:

    - with two vehicles or more, ``eps >= MIN_EPS`` (1e-6 m) and
      ``eps >= MIN_EPS_RATIO * max |coordinate|`` (1e-9): below, double precision cannot
      resolve the separation;
    - ``d / T <= MAX_MEAN_SPEED`` (1e5 m/s), ``d / T**2 <= MAX_MEAN_ACCEL`` (1e5 m/s^2), ``d`` the largest
      move ``||p(T) - p(0)||``, ``||v|| T`` or ``||a|| T**2`` of a vehicle: the boundary conditions hold to
      an absolute 1e-8 (m/s, m/s^2), and their rounding error is 3e-16 to 2e-15 times the peak speed
      and acceleration (about 2 d / T and 7 d / T**2).

    Parameters
    ----------
    problem : Problem

    Raises
    ------
    InputError
        ``"eps: ..."`` or ``"T: ..."``, with the accepted range.
    """
    init, fin = problem.initial, problem.final
    if problem.n_vehicles >= 2:
        inv = 1.0 if problem.ellipsoid is None else 1.0 / np.asarray(problem.ellipsoid)  # eps is in the scaled norm
        top = max(float(abs(init.p * inv).max()), float(abs(fin.p * inv).max()))
        floor = max(MIN_EPS, MIN_EPS_RATIO * top)
        if problem.eps < floor:
            raise InputError(
                f"eps: {problem.eps:g} m is below the smallest separation frpqp certifies here, {floor:g} m "
                f"(eps >= {MIN_EPS:g} m, and >= {MIN_EPS_RATIO:g} of the largest |coordinate|, {top:g} m)"
            )
    T = problem.T
    with np.errstate(over="ignore", invalid="ignore"):
        # Per vehicle: the largest of ||p(T) - p(0)||, ||v|| T and ||a|| T^2 at either end (one pass).
        moves = np.stack([fin.p - init.p, init.v * T, fin.v * T, init.a * T**2, fin.a * T**2])  # (5, N, D)
        reach = np.sqrt(np.einsum("knd,knd->kn", moves, moves)).max(axis=0)
    i = int(reach.argmax())
    d = float(reach[i])
    speed, accel = d / T, d / T**2
    if not (speed <= MAX_MEAN_SPEED and accel <= MAX_MEAN_ACCEL):
        raise InputError(
            f"T: vehicle {i} covers {d:.6g} m in T = {T:g} s (the largest of its move, |v| T and |a| T^2), "
            f"a mean speed d / T of {speed:.3g} m/s and a mean acceleration d / T^2 of {accel:.3g} m/s^2; "
            f"frpqp certifies up to {MAX_MEAN_SPEED:g} m/s and {MAX_MEAN_ACCEL:g} m/s^2 (the boundary "
            "conditions hold to an absolute 1e-8): give T in seconds and positions in metres, or a longer T"
        )
