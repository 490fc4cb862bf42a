"""Continuous-time certificates: exact extrema of polynomial trajectories over [0, T].

Samples say nothing between samples. The certificate finds, for every pair, the
minimum over the whole interval of ``||p_i(t) - p_j(t)||^2`` (a polynomial of degree
2K+4) from the real roots of its derivative plus the end points, vectorised over
pairs with batched companion-matrix eigenvalues; likewise the maxima of
``||v_i||`` and ``||a_i||``, the extrema of each position axis for region bounds and the
clearance ``||mask (p_i - c)|| - r`` of every (vehicle, obstacle) pair.

Roots are taken of polynomials in x = 2 t / T - 1 on [-1, 1] (monomials there are
well-scaled) and joined by a fixed grid of candidate points (2 deg + 1 Chebyshev
points). With an ellipsoid the pairs are measured in ``||(p_i - p_j) / ellipsoid||``
(positions scaled axis by axis, :mod:`frpqp.plan.geometry`).

One implementation, :func:`check`, gives every row (pair, vehicle, region, obstacle pair)
its extremum as an :class:`Extrema` record; :func:`summarise` keeps the worst of each
quantity as an :class:`Extremum` and decides whether the problem's bounds hold. With
``prune=True`` (what :func:`certify` does) rows whose Bernstein bounds on 16 parts of
[-1, 1] show that they cannot attain their quantity's extremum skip the root finding:
the summary is that of the exhaustive check, which tests compare it with.

Every value carries an absolute bound on its rounding error, from the magnitudes of the
position series and the degree (:func:`_norm_bound`): separation and obstacle clearance
hold when ``value - bound`` clears eps (0), so a minimum that rounding raised cannot pass.

Longer than 500 lines: one exact certificate (pairs, limits, regions, obstacles), its pruning and its bounds.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from ..arrays import Array
from ..poly import (
    bounds,
    derivative,
    extrema,
    horner,
    legendre_x_to_monomial,
    real_roots,
    squared_norm,
    stacked_squares,
    to_monomial,
)
from ..problem import Problem
from ..solution import Certificate
from ..trajectory import Trajectory
from .culling import all_pairs, near_pairs_of
from .geometry import geometry, obstacle_differences, scaled_series

__all__ = [
    "Checks",
    "Extrema",
    "Extremum",
    "check",
    "check_all",
    "summarise",
    "certify",
    "pair_dips",
    "pair_minima",
    "separation_series",
    "obstacle_dips",
    "UNIT_ROUNDOFF",
    "FIRST_RADIUS",
]

_CHUNK = 16384  # pairs per batch: bounds memory at (chunk x degree^2) floats
_DISTINCT = 0.875  # rows to root: below this fraction of them distinct, each distinct one is rooted once
FIRST_RADIUS = 1.01
"""The first culling radius of :func:`certify`, in eps: the pairs it certifies first are those that may come
this near (certified answers keep a little over eps: one culling, not two)."""
UNIT_ROUNDOFF = float(np.finfo(float).eps) / 2.0
"""u = 2**-53, the relative rounding error of one float64 operation."""


@lru_cache(maxsize=64)
def _weights(n: int) -> Array:
    """(n,): sum of |monomial coefficients| of P_k in x, so that |A| @ w bounds sum_k |monomial coefficient|."""
    w = np.abs(legendre_x_to_monomial(n)).sum(axis=0)
    w.setflags(write=False)
    return w


def _gamma(n: int) -> float:
    """Relative rounding bound of converting n Legendre coefficients to monomials and evaluating them.

    Two dot products of length n (conversion, evaluation: gamma_n = n u / (1 - n u) each), the
    subtraction of two vehicles and the ellipsoid's scaling (u each): 4 n u / (1 - 4 n u) covers them.
    """
    g = 4.0 * n * UNIT_ROUNDOFF
    return g / (1.0 - g)


_NO_ROOTS = np.empty((0, 1))  # no stationary points kept (an exhaustive check's n_local = 0)
_NO_ROOTS.setflags(write=False)


def _filled(shape: int | tuple[int, ...], value: float, dtype: type = float) -> Array:
    """A new array of ``shape`` filled with ``value`` (``np.full`` without its Python-level layer)."""
    out: Array = np.empty(shape, dtype=dtype)
    out.fill(value)
    return out


def _norm_bound(magnitude: Array, value: Array) -> Array:
    """Absolute rounding bound of ``||y(x)||`` for vectors y whose per-axis magnitudes are ``magnitude`` (R, D, n).

    ``magnitude[..., k]`` are |Legendre coefficients| of the summed operands; an axis's error is at most
    gamma * (|A| @ w), the norm's at most the norm of those plus (D + 2) u of the value (squares, sum, sqrt).
    """
    n, d = magnitude.shape[-1], magnitude.shape[1]
    axis = _gamma(n) * (magnitude @ _weights(n))  # (R, D)
    return np.sqrt((axis * axis).sum(axis=1)) + (d + 2) * UNIT_ROUNDOFF * np.abs(value)


@dataclass(frozen=True)
class Extrema:
    """One quantity's extremum over [0, T] for every row of it (pairs, vehicles, regions, obstacle pairs).

    Attributes
    ----------
    value : ndarray, shape (R,)
        The extremum (+-inf for a row pruned because it cannot attain its quantity's extremum).
    time : ndarray, shape (R,)
        When (s).
    index : ndarray of int, shape (R,) or (R, 2)
        Whose: the pair (i, j), the vehicle, the region's vehicle, the obstacle pair q = i M + k.
    bound : ndarray, shape (R,)
        Absolute bound on the rounding error of ``value`` for pairs and obstacle pairs; 0 for speed,
        acceleration and region rows (their verdicts keep a relative tolerance instead: :func:`summarise`).
    local : ndarray, shape (R, n_local)
        Times (s) of the row's lowest interior dips (pairs and obstacle pairs of an exhaustive
        check with ``n_local``; see :func:`pair_minima`).
    """

    value: Array
    time: Array
    index: Array
    bound: Array
    local: Array

    @staticmethod
    def empty(index_shape: tuple[int, ...] = (0,), n_local: int = 0) -> Extrema:
        """No rows."""
        z = np.empty(0)
        return Extrema(z, z, np.empty(index_shape, dtype=np.int64), z, np.empty((0, n_local)))


@dataclass(frozen=True)
class Checks:
    """Per-row extrema over [0, T], from which a certificate is summarised.

    Attributes
    ----------
    separation : Extrema
        Minimum distance (the separation norm) of each pair; ``index`` (P, 2).
    speed, accel : Extrema
        Maximum speed and acceleration norm of each vehicle.
    region : Extrema
        Largest excess of each region's vehicle over its box (<= 0 holds); ``index`` the vehicle.
    obstacle : Extrema
        Minimum of distance - radius of every (vehicle i, obstacle k) pair q = i M + k.
    boundary_error : float
        Largest relative mismatch of p, v, a at t = 0 and T with the problem's.
    """

    separation: Extrema
    speed: Extrema
    accel: Extrema
    region: Extrema
    obstacle: Extrema
    boundary_error: float


@dataclass(frozen=True)
class Extremum:
    """The worst row of one quantity: its value, whose it is, when, and the value's rounding bound.

    Parameters
    ----------
    value : float
        The quantity's worst value.
    index : int or (int, int)
        Whose: a vehicle, or a pair (i, j); -1 (or (-1, -1)) when there is none.
    time : float
        When (s).
    bound : float, default 0.0
        Absolute bound on the rounding error of ``value``.
    """

    value: float
    index: Any  # int, or (i, j) for a pair; -1 (or (-1, -1)) when there is none
    time: float
    bound: float = 0.0


def pair_minima(pos_series: Array, pairs: Array, n_local: int = 0) -> tuple[Array, Array, Array]:
    """Exact minimum distance over [-1, 1] for the given pairs, and their lowest dips.

    Parameters
    ----------
    pos_series : ndarray, shape (N, D, n)
        Legendre series in x of the positions.
    pairs : ndarray of int, shape (P, 2)
    n_local : int
        How many of the lowest interior stationary points of each pair's distance to return.

    Returns
    -------
    dist : ndarray, shape (P,)
        Minimum of ``||p_i - p_j||`` over the interval.
    x : ndarray, shape (P,)
        Where it is attained (in x = 2 t / T - 1).
    local : ndarray, shape (P, n_local)
        The ``n_local`` lowest interior stationary points (x); pairs with fewer repeat
        their lowest, and pairs with none give their minimiser ``x``.
    """
    mono = to_monomial(pos_series)
    n_pairs = pairs.shape[0]
    dist = np.empty(n_pairs)
    xs = np.empty(n_pairs)
    local = np.empty((n_pairs, n_local))
    for start in range(0, n_pairs, _CHUNK):  # chunks bound memory, each chunk vectorised
        sl = slice(start, start + _CHUNK)
        diff = mono[pairs[sl, 0]] - mono[pairs[sl, 1]]
        _, xmin, _, _, roots, rvals = extrema(squared_norm(diff), keep_roots=True)
        dist[sl] = _distance_at(diff, xmin)
        xs[sl] = xmin
        if n_local:
            local[sl] = _lowest(roots, rvals, xmin, n_local)
    return dist, xs, local


def _distance_at(diff: Array, x: Array) -> Array:
    """``||diff_b(x_b)||`` for vector polynomials diff (B, D, n) in x: accurate where sqrt(f) is not (f ~ 0)."""
    y = (diff @ (x[:, None] ** np.arange(diff.shape[-1]))[:, :, None])[..., 0]  # (B, D)
    return np.sqrt((y * y).sum(axis=1))


def _lowest(roots: Array, values: Array, fallback: Array, n_local: int) -> Array:
    """The n_local stationary points (B, n_local) of lowest value; missing ones repeat the lowest."""
    if roots.shape[1] < n_local:
        pad = n_local - roots.shape[1]
        roots = np.pad(roots, ((0, 0), (0, pad)), constant_values=np.nan)
        values = np.pad(values, ((0, 0), (0, pad)))
    values = np.where(np.isnan(roots), np.inf, values)
    order = values.argsort(axis=1)[:, :n_local]
    picked = roots[np.arange(len(roots))[:, None], order]
    first = np.where(np.isnan(picked[:, :1]), fallback[:, None], picked[:, :1])
    return np.where(np.isnan(picked), first, picked)


def separation_series(traj: Trajectory) -> Array:
    """Legendre series in x (N, D, K+3) of the positions in the separation norm's coordinates (scaled).

    Parameters
    ----------
    traj : Trajectory
        The trajectories.
    """
    return scaled_series(traj.problem, traj.series[0])


def obstacle_dips(traj: Trajectory, index: Array, threshold: float | Array) -> tuple[Array, Array]:
    """Every stationary point of the distance of obstacle pairs ``index`` (q = i M + k) below ``threshold``.

    Parameters
    ----------
    traj : Trajectory
        The trajectories.
    index : ndarray of int, shape (Q,)
        Obstacle pairs q = i M + k.
    threshold : float or ndarray, shape (Q,)
        Distances below which a stationary point counts.

    Returns
    -------
    index : ndarray of int, shape (Q,)
        Position in ``index`` of each dip.
    x : ndarray, shape (Q,)
        Where (in x = 2 t / T - 1).
    """
    m = geometry(traj.problem).n_obstacles
    f = squared_norm(obstacle_differences(traj.problem, to_monomial(traj.series[0]))[index])
    roots = real_roots(derivative(f))
    vals = horner(f[:, None, :], np.where(np.isnan(roots), 0.0, roots))
    radius = geometry(traj.problem).radius[np.asarray(index) % m]
    below = ~np.isnan(roots) & (vals < (np.asarray(threshold) * radius)[:, None] ** 2)
    k, j = below.nonzero()
    return k, roots[k, j]


def pair_dips(pos_series: Array, pairs: Array, threshold: float) -> tuple[Array, Array]:
    """Every stationary point of ``||p_i - p_j||`` below ``threshold``, for the given pairs.

    Used for lazy refinement: one new row per dip, not only at each pair's global minimum.

    Parameters
    ----------
    pos_series : ndarray, shape (N, D, n)
        Legendre series in x of the positions (in the separation norm's coordinates).
    pairs : ndarray of int, shape (P, 2)
        Pairs (i, j), i < j.
    threshold : float
        Distance below which a stationary point counts.

    Returns
    -------
    index : ndarray of int, shape (Q,)
        Row of ``pairs`` of each dip.
    x : ndarray, shape (Q,)
        Where (in x = 2 t / T - 1).
    """
    mono = to_monomial(pos_series)
    f = squared_norm(mono[pairs[:, 0]] - mono[pairs[:, 1]])
    g = derivative(f)
    roots = real_roots(g)
    vals = horner(f[:, None, :], np.where(np.isnan(roots), 0.0, roots))
    below = ~np.isnan(roots) & (vals < threshold**2)
    index, k = below.nonzero()
    return index, roots[index, k]


@dataclass(frozen=True)
class _Constants:
    """What the certificate needs of a problem, computed once per problem (arrays read-only)."""

    n: int  # vehicles
    dim: int
    half_T: float  # t = (x + 1) T / 2
    ends: Array  # (n_p + n_v + n_a, 6): stacked Legendre series to p, v, a at x = -1 and x = 1
    target: Array  # (N, D, 6): the problem's p, v, a at t = 0 and t = T
    scale: Array  # (6,): 1 + their largest magnitude, per quantity and end
    vehicles: Array  # (N,): the index of the speed and acceleration rows
    no_bound: Array  # (N,) of 0: the rounding bound of speed and acceleration rows (not computed)
    no_dips: Array  # (N, 0): the dips of speed and acceleration rows (none)
    pruned_max: Array  # (N,) of -inf: the maximum of a pruned speed or acceleration row
    region_vehicle: Array  # (R,)
    region_lower: Array  # (R * D,)
    region_upper: Array
    region_rows: Array  # (R,): 0 .. R-1
    region_dips: Array  # (R, 0): the dips of region rows (none)
    region_no_bound: Array  # (R,) of 0: the rounding bound of region rows (not computed)
    position_scale: float  # 1 + the largest end-point coordinate: the region tolerance's scale
    n_obs: int  # obstacle pairs N M
    obstacle_radius: Array  # (N M,): the radius of obstacle pair q = i M + k


_CONSTANTS: weakref.WeakKeyDictionary[Problem, _Constants] = weakref.WeakKeyDictionary()


def _read_only(a: Array) -> Array:
    a.setflags(write=False)
    return a


@lru_cache(maxsize=64)
def _ends(K: int) -> Array:
    """(3 n_p - 3, 6): stacked Legendre series of p, v, a (n_p = K + 3 coefficients) to their values at x = -1, 1."""
    n_p = K + 3
    ends = np.zeros((3 * n_p - 3, 6))
    r0 = 0
    for q, m in enumerate((n_p, n_p - 1, n_p - 2)):  # P_k(-1) = (-1)^k, P_k(1) = 1
        ends[r0 : r0 + m, 2 * q] = (-1.0) ** np.arange(m)
        ends[r0 : r0 + m, 2 * q + 1] = 1.0
        r0 += m
    return _read_only(ends)


@lru_cache(maxsize=64)
def _per_size(n: int) -> tuple[Array, Array, Array, Array]:
    """The read-only arrays of N vehicles: their row indices, no dips (N, 0), pruned maxima (-inf), zeros."""
    return tuple(_read_only(a) for a in (np.arange(n), np.empty((n, 0)), _filled(n, -np.inf), np.zeros(n)))  # type: ignore[return-value]


def _no_rows() -> Extrema:
    e = Extrema.empty()
    for a in (e.value, e.time, e.index, e.bound, e.local):
        a.setflags(write=False)
    return e


_NO_ROWS = _no_rows()  # the records of absent regions or obstacles (no dips; read-only)
_NO_REGIONS = (*(_read_only(np.empty(0, dtype=t)) for t in (np.int64, float, float)), np.arange(0))


def _constants(problem: Problem) -> _Constants:
    got = _CONSTANTS.get(problem)
    if got is not None:
        return got
    init, fin = problem.initial, problem.final
    n, d = problem.n_vehicles, problem.dim
    target = np.empty((n, d, 6))
    for k, x in enumerate((init.p, fin.p, init.v, fin.v, init.a, fin.a)):
        target[..., k] = x
    regions = problem.regions
    if regions:
        vehicle = np.array([r.vehicle for r in regions], dtype=np.int64)
        lower = np.array([r.lower for r in regions], dtype=float).ravel()
        upper = np.array([r.upper for r in regions], dtype=float).ravel()
        rows = np.arange(len(regions))
    else:
        vehicle, lower, upper, rows = _NO_REGIONS
    scale = 1.0 + np.abs(target).max(axis=(0, 1))
    geo = geometry(problem)
    vehicles, no_dips, pruned_max, no_bound = _per_size(n)
    out = _Constants(
        n=n,
        dim=d,
        half_T=problem.T / 2.0,
        ends=_ends(problem.K),
        target=_read_only(target),
        scale=_read_only(scale),
        vehicles=vehicles,
        no_bound=no_bound,
        no_dips=no_dips,
        pruned_max=pruned_max,
        region_vehicle=_read_only(vehicle),
        region_lower=_read_only(lower),
        region_upper=_read_only(upper),
        region_rows=_read_only(rows),
        region_dips=_read_only(np.empty((len(regions), 0))),
        region_no_bound=_read_only(np.zeros(len(regions))),
        position_scale=float(scale[:2].max()),  # 1 + max(|p|) (rounding is monotonic: the same float)
        n_obs=n * geo.n_obstacles,
        obstacle_radius=geo.pair_radius,
    )
    _CONSTANTS[problem] = out
    return out


def _boundary_error(c: _Constants, series: tuple[Array, Array, Array]) -> float:
    """Largest relative mismatch of p, v, a at t = 0 and T with the problem's."""
    got = np.concatenate(series, axis=-1) @ c.ends  # (N, D, 6)
    return float(np.maximum.reduce(np.abs(got - c.target) / c.scale, axis=None))


def _pair_array(pairs: Array | None, n: int) -> Array:
    """(P, 2) int64 pairs; None gives all i < j."""
    if pairs is None:
        return all_pairs(n)
    if isinstance(pairs, np.ndarray) and pairs.dtype == np.int64 and pairs.ndim == 2 and pairs.shape[1] == 2:
        return pairs
    return np.asarray(pairs, dtype=np.int64).reshape(-1, 2)


@dataclass
class _Rows:
    """The polynomials in x of one certificate pass, stacked in one array ``f``.

    Squared speeds, squared accelerations, region axes, squared obstacle distances, then (when
    few) squared pair distances; the slices say where each quantity's rows are.
    """

    f: Array
    speed: slice
    accel: slice
    region: slice
    obstacle: slice
    pairs: slice | None  # None: the pairs are taken chunk by chunk
    obstacle_diff: Array | None  # (N M, D, n): the obstacle pairs' vectors in monomials (None without)
    pair_diff: Array | None  # (P, D, n): the pairs' vectors in monomials (None: chunk by chunk)


def _rows(
    problem: Problem, c: _Constants, mono: tuple[Array, Array, Array], mono_s: Array, pairs: Array, few: bool
) -> _Rows:
    n, n_obs = c.n, c.n_obs
    n_reg = c.region_vehicle.size * c.dim
    mono_p, mono_v, mono_a = mono
    vectors = [mono_v, mono_a]
    odiff = pdiff = None
    if n_obs:
        odiff = obstacle_differences(problem, mono_p)
        vectors.append(odiff)
    if few:
        pdiff = mono_s[pairs[:, 0]] - mono_s[pairs[:, 1]]
        vectors.append(pdiff)
    sq = stacked_squares(vectors)
    if n_reg:
        f = np.zeros((len(sq) + n_reg, sq.shape[1]))
        f[: 2 * n] = sq[: 2 * n]
        f[2 * n : 2 * n + n_reg, : mono_p.shape[-1]] = mono_p[c.region_vehicle].reshape(n_reg, -1)
        f[2 * n + n_reg :] = sq[2 * n :]
    else:
        f = sq
    obs = slice(2 * n + n_reg, 2 * n + n_reg + n_obs)
    return _Rows(
        f=f,
        speed=slice(0, n),
        accel=slice(n, 2 * n),
        region=slice(2 * n, 2 * n + n_reg),
        obstacle=obs,
        pairs=slice(obs.stop, len(f)) if few else None,
        obstacle_diff=odiff,
        pair_diff=pdiff,
    )


def _keep(c: _Constants, rows: _Rows) -> Array:
    """Rows whose Bernstein bounds allow them to attain their quantity's extremum (the others cannot)."""
    f = rows.f
    lower, upper, end_min, end_max = bounds(f)
    keep = np.empty(len(f), dtype=bool)  # every row is one quantity's
    n = c.n
    # May attain the maximum speed (acceleration): speeds and accelerations side by side.
    attained = np.maximum.reduce(end_max[: 2 * n].reshape(2, n), axis=1, keepdims=True)
    keep[: 2 * n] = (upper[: 2 * n].reshape(2, n) >= attained).ravel()
    reg = rows.region
    if reg.stop > reg.start:  # an axis whose excess bound stays below an excess that another axis of the region attains
        bound = np.maximum(c.region_lower - lower[reg], upper[reg] - c.region_upper).reshape(-1, c.dim)
        excess = np.maximum(c.region_lower - end_min[reg], end_max[reg] - c.region_upper).reshape(-1, c.dim)
        keep[reg] = (bound >= np.maximum.reduce(excess, axis=1, keepdims=True)).ravel()
    obs = rows.obstacle
    if obs.stop > obs.start:  # a clearance bound above a clearance that another obstacle pair attains
        radius = c.obstacle_radius
        least = (np.sqrt(np.maximum(end_min[obs], 0.0)) - radius).min()
        keep[obs] = np.sqrt(np.maximum(lower[obs], 0.0)) - radius <= least
    if rows.pairs is not None:
        pr = rows.pairs
        keep[pr] = lower[pr] <= end_min[pr].min(initial=np.inf)
    return keep


@lru_cache(maxsize=64)
def _row_key(m: int) -> Array:
    """(m,): a fixed projection of rows of m coefficients, equal for equal rows (read-only)."""
    return _read_only(np.cos(np.arange(m)))


def _distinct_extrema(f: Array, keep_roots: bool) -> tuple[Array, ...]:
    """:func:`~frpqp.poly.extrema` of rows f (B, m) by companion eigenvalues, each distinct row once.

    Identical rows are common where vehicles share a displacement (shifted goals: every speed and
    acceleration row the same), and the eigenvalues are most of a certificate's time; the distinct
    rows keep the order of their first occurrence; a batch with few repeats is solved as it is.
    """
    b = len(f)
    order = (f @ _row_key(f.shape[1])).argsort(kind="stable")  # equal rows: equal keys, side by side
    same = np.logical_and.reduce(f[order[1:]] == f[order[:-1]], axis=1)
    if np.count_nonzero(same) < (1.0 - _DISTINCT) * b:  # few repeats: not worth the bookkeeping
        return extrema(f, keep_roots=keep_roots, isolate=False)
    group = np.empty(b, dtype=np.int64)
    group[order] = np.concatenate([[0], ~same]).cumsum()
    first = np.full(group[order[-1]] + 1, b)
    np.minimum.at(first, group, np.arange(b))  # each group's first row
    rank = np.empty(first.shape, dtype=np.int64)
    by_row = first.argsort()
    rank[by_row] = np.arange(first.size)
    out = extrema(f[first[by_row]], keep_roots=keep_roots, isolate=False)
    return tuple(o[rank[group]] for o in out)


def check(traj: Trajectory, pairs: Array | None = None, *, prune: bool = False, n_local: int = 0) -> Checks:
    """Extrema over [0, T] of every row: the given pairs (default all), every vehicle, region and obstacle pair.

    Parameters
    ----------
    traj : Trajectory
    pairs : ndarray of int, shape (P, 2), optional
    prune : bool
        Skip the root finding of rows that cannot attain their quantity's extremum (their
        value is +-inf): the :func:`summarise` of the result is unchanged.
    n_local : int
        Times of each pair's and obstacle pair's lowest interior dips to keep (exhaustive only).

    Returns
    -------
    Checks
    """
    if prune and n_local:
        raise ValueError("n_local needs the exhaustive check (prune=False)")
    problem = traj.problem
    c = _constants(problem)
    pairs = _pair_array(pairs, c.n)
    series = traj.series
    mono = (to_monomial(series[0]), to_monomial(series[1]), to_monomial(series[2]))
    scaled = scaled_series(problem, series[0])
    mono_s = mono[0] if scaled is series[0] else to_monomial(scaled)
    few = len(pairs) <= _CHUNK
    rows = _rows(problem, c, mono, mono_s, pairs, few)
    f = rows.f
    keep = _keep(c, rows) if prune else _filled(len(f), True, bool)
    kept = keep.nonzero()[0]
    # Exact extrema of the kept rows; the others get extrema that cannot win (+-inf).
    fmin, xmin, fmax, xmax = np.zeros((4, len(f)))
    fmin.fill(np.inf)
    fmax.fill(-np.inf)
    roots = rvals = _NO_ROOTS
    if n_local:
        roots = _filled((len(f), max(f.shape[1] - 2, 1)), np.nan)
        rvals = np.zeros(roots.shape)
    if kept.size:
        # The companion eigenvalues, whatever the batch: a pruned check and the exhaustive one of the
        # same trajectory then name the same pair and time where minima tie (crossings in D = 1).
        out = _distinct_extrema(f[kept], n_local > 0)
        fmin[kept], xmin[kept], fmax[kept], xmax[kept] = out[:4]
        if n_local:
            roots[kept], rvals[kept] = out[4], out[5]
    t_min, t_max = (xmin + 1.0) * c.half_T, (xmax + 1.0) * c.half_T
    speed = _norm_max(c, mono[1], keep[rows.speed], xmax[rows.speed], t_max[rows.speed])
    accel = _norm_max(c, mono[2], keep[rows.accel], xmax[rows.accel], t_max[rows.accel])
    region = _region(c, fmin, fmax, t_min, t_max, rows.region)
    obstacle = _obstacle(problem, c, series[0], rows, keep, xmin, t_min, roots, rvals, n_local)
    if rows.pairs is not None:
        pr = rows.pairs
        ok = keep[pr]
        xs = xmin[pr]
        dist = _filled(len(pairs), np.inf)
        assert rows.pair_diff is not None
        dist[ok] = _distance_at(rows.pair_diff[ok], xs[ok])
        times = t_min[pr]
        local = _lowest(roots[pr], rvals[pr], xs, n_local) if n_local else np.empty((len(pairs), 0))
    else:
        dist, xs, local = _many_pairs(scaled, mono_s, pairs, prune, n_local)
        ok = np.isfinite(dist)
        times = (xs + 1.0) * c.half_T
    bound = np.zeros(len(pairs))
    bound[ok] = _norm_bound(np.abs(scaled[pairs[ok, 0]]) + np.abs(scaled[pairs[ok, 1]]), dist[ok])
    separation = Extrema(dist, times, pairs, bound, (local + 1.0) * c.half_T if n_local else local)
    return Checks(
        separation=separation,
        speed=speed,
        accel=accel,
        region=region,
        obstacle=obstacle,
        boundary_error=_boundary_error(c, series),
    )


def _norm_max(c: _Constants, mono: Array, ok: Array, x: Array, t: Array) -> Extrema:
    """Per vehicle: the maximum norm of a vector polynomial (speed, acceleration) at its maximiser x.

    ``mono`` are its monomial coefficients (N, D, n); rows not ``ok`` were pruned. No rounding bound
    (0): a limit's verdict keeps its relative tolerance.
    """
    value = c.pruned_max.copy()
    value[ok] = _distance_at(mono[ok], x[ok])
    return Extrema(value, t, c.vehicles, c.no_bound, c.no_dips)


def _many_pairs(scaled: Array, mono_s: Array, pairs: Array, prune: bool, n_local: int) -> tuple[Array, Array, Array]:
    """(dist, x, local) of more pairs than one batch holds: bounds chunk by chunk, then the exact minima of the kept."""
    if not prune:
        return pair_minima(scaled, pairs, n_local)
    low, least = [], np.inf
    for start in range(0, len(pairs), _CHUNK):
        sl = pairs[start : start + _CHUNK]
        lo, _, e_min, _ = bounds(squared_norm(mono_s[sl[:, 0]] - mono_s[sl[:, 1]]))
        low.append(lo)
        least = min(least, float(e_min.min()))
    ok = np.concatenate(low) <= least
    dist, xs = np.full(len(pairs), np.inf), np.zeros(len(pairs))
    dist[ok], xs[ok], _ = pair_minima(scaled, pairs[ok])
    return dist, xs, np.empty((len(pairs), 0))


def _region(c: _Constants, fmin: Array, fmax: Array, t_min: Array, t_max: Array, part: slice) -> Extrema:
    """Per region, from its vehicle's axis extrema (R * D,): the largest excess and when (no rounding bound: 0)."""
    if not c.region_vehicle.size:
        return _NO_ROWS
    d = c.dim
    below, above = c.region_lower - fmin[part], fmax[part] - c.region_upper
    exc = np.maximum(below, above).reshape(-1, d)
    ts = np.where(below >= above, t_min[part], t_max[part]).reshape(-1, d)
    k = exc.argmax(axis=1)
    r = c.region_rows
    return Extrema(exc[r, k], ts[r, k], c.region_vehicle, c.region_no_bound, c.region_dips)


def _obstacle(
    problem: Problem,
    c: _Constants,
    pos: Array,
    rows: _Rows,
    keep: Array,
    xmin: Array,
    t_min: Array,
    roots: Array,
    rvals: Array,
    n_local: int,
) -> Extrema:
    """Per obstacle pair q = i M + k: the least clearance ``||mask (p_i - c_k)|| - r_k``, when, and its bound."""
    if not c.n_obs:
        return _NO_ROWS if not n_local else Extrema.empty(n_local=n_local)
    geo = geometry(problem)
    n, m = c.n, geo.n_obstacles
    part = rows.obstacle
    radius = c.obstacle_radius
    ok = keep[part]
    xo = xmin[part]
    assert rows.obstacle_diff is not None
    clear = _filled(n * m, np.inf)
    dist = _distance_at(rows.obstacle_diff[ok], xo[ok])
    clear[ok] = dist - radius[ok]
    # mask |A_i| with |c_k| added to the constant coefficient (P_0 = 1): the operands' magnitudes
    mag = obstacle_differences(problem, np.abs(pos))
    mag[..., 0] += (geo.center + np.abs(geo.center))[np.arange(n * m) % m]
    bound = np.zeros(n * m)
    bound[ok] = _norm_bound(mag[ok], dist) + UNIT_ROUNDOFF * (dist + radius[ok])
    local = _lowest(roots[part], rvals[part], xo, n_local) if n_local else np.empty((n * m, 0))
    return Extrema(clear, t_min[part], np.arange(n * m), bound, (local + 1.0) * c.half_T if n_local else local)


def _worst(e: Extrema, lowest: bool, none: Extremum, bounded: bool = True) -> Extremum:
    """The row of ``e`` that attains the quantity's extremum; its bound makes ``value -+ bound`` the guaranteed one.

    ``bounded=False``: the bound is not wanted (0): a limit's or region's verdict keeps its relative tolerance.
    """
    v = e.value
    if not v.size:
        return none
    k = int(v.argmin()) if lowest else int(v.argmax())
    value = float(v[k])
    bound = 0.0
    if math.isfinite(value):
        # No NaN (it would be the arg-extremum) and no row beyond the value: the rows pruned to
        # +-inf (bound 0) cannot give the guaranteed extremum, so no mask is needed.
        if bounded:
            if lowest:
                bound = value - float(np.minimum.reduce(v - e.bound))
            else:
                bound = float(np.maximum.reduce(v + e.bound)) - value
    else:
        ok = np.isfinite(v)
        if not ok.any():
            return Extremum(float(v[0]), none.index, 0.0)
        if bounded:
            if lowest:
                bound = value - float((v[ok] - e.bound[ok]).min())
            else:
                bound = float((v[ok] + e.bound[ok]).max()) - value
    idx = e.index[k]
    index = (int(idx[0]), int(idx[1])) if idx.ndim else int(idx)
    return Extremum(value, index, float(e.time[k]), max(bound, float(e.bound[k])) if bounded else 0.0)


_NO_PAIR = Extremum(float("inf"), (-1, -1), 0.0)
_NO_LIMIT = Extremum(float("nan"), 0, 0.0)
_NO_REGION = Extremum(float("-inf"), -1, 0.0)
_NO_OBSTACLE = Extremum(float("inf"), -1, 0.0)


def summarise(problem: Problem, ch: Checks) -> Certificate:
    """The :class:`Certificate` of :class:`Checks`: each quantity's worst row, and whether ``problem``'s bounds hold.

    Parameters
    ----------
    problem : Problem
        Whose bounds hold or not.
    ch : Checks
        The per-row checks.
    """
    sep = _worst(ch.separation, True, _NO_PAIR)
    # Limits and regions keep their relative tolerance: their rounding bounds are not read.
    speed = _worst(ch.speed, False, _NO_LIMIT, bounded=False)
    accel = _worst(ch.accel, False, _NO_LIMIT, bounded=False)
    region = _worst(ch.region, False, _NO_REGION, bounded=False)
    obstacle = _worst(ch.obstacle, True, _NO_OBSTACLE)
    return _certificate(problem, sep, speed, accel, region, obstacle, ch.boundary_error)


def _certificate(
    problem: Problem,
    sep: Extremum,
    speed: Extremum,
    accel: Extremum,
    region: Extremum,
    obstacle: Extremum,
    boundary_error: float,
) -> Certificate:
    """The certificate of these extrema, and whether every bound of ``problem`` holds.

    Separation and obstacle clearance hold when the value less its rounding bound clears eps (0);
    limits and regions keep the relative tolerance of 1e-12 (a box edge or limit met exactly holds).
    """
    scale = _constants(problem).position_scale
    m = max(len(problem.obstacles), 1)
    oq = obstacle.index
    holds = (
        sep.value - sep.bound >= problem.eps
        and (problem.v_max is None or speed.value <= problem.v_max * (1.0 + 1e-12))
        and (problem.a_max is None or accel.value <= problem.a_max * (1.0 + 1e-12))
        and region.value <= 1e-12 * scale
        and obstacle.value - obstacle.bound >= 0.0
        and boundary_error <= 1e-8
    )
    return Certificate(
        min_separation=sep.value,
        pair=sep.index,
        time=sep.time,
        max_speed=speed.value,
        speed_vehicle=speed.index,
        speed_time=speed.time,
        max_accel=accel.value,
        accel_vehicle=accel.index,
        accel_time=accel.time,
        region_violation=region.value,
        region_vehicle=region.index,
        region_time=region.time,
        boundary_error=boundary_error,
        eps=problem.eps,
        v_max=problem.v_max,
        a_max=problem.a_max,
        holds=bool(holds),
        obstacle_clearance=obstacle.value,
        obstacle_vehicle=oq // m if oq >= 0 else -1,
        obstacle_index=oq % m if oq >= 0 else -1,
        obstacle_time=obstacle.time,
        separation_error_bound=sep.bound,
        obstacle_error_bound=obstacle.bound,
    )


def certify(traj: Trajectory, pairs: Array | None = None) -> Certificate:
    """Certify trajectories against their problem's bounds over all of [0, T]: the one way to certify.

    Every pair is covered: exactly where the swept boxes of :mod:`frpqp.plan.culling`
    cannot prove the pair farther apart than the minimum found, by those boxes elsewhere
    (the culling radius is raised to the exact minimum found until that minimum is no
    larger than it, so the reported minimum is the minimum over all pairs). The result is
    ``summarise(problem, check(traj, pairs, prune=True))``, which equals the exhaustive
    ``summarise(problem, check(traj))`` (tests compare the two).

    Parameters
    ----------
    traj : Trajectory
        Trajectories (a solution, a library edge, ...).
    pairs : ndarray of int, shape (P, 2), optional
        Only these pairs: a caller that passes them must have proved the others apart.

    Returns
    -------
    Certificate
    """
    if pairs is not None:
        return summarise(traj.problem, check(traj, pairs, prune=True))
    return _over_all_pairs(traj, lambda p: (None, summarise(traj.problem, check(traj, p, prune=True))))[1]


def check_all(traj: Trajectory, n_local: int = 0) -> tuple[Checks, Certificate]:
    """:func:`certify` over every pair, exhaustively, with the per-row :class:`Checks` it is summarised from.

    Parameters
    ----------
    traj : Trajectory
        The trajectories to certify.
    n_local : int, default 0
        Interior dips kept per pair and obstacle pair (see :func:`pair_minima`).
    """

    def run(pairs: Array) -> tuple[Checks, Certificate]:
        ch = check(traj, pairs, n_local=n_local)
        return ch, summarise(traj.problem, ch)

    return _over_all_pairs(traj, run)


def _over_all_pairs(traj: Trajectory, run: Callable[[Array], tuple[Any, Certificate]]) -> tuple[Any, Certificate]:
    """``run`` on the pairs within the culling radius, widened until the minimum found lies within it."""
    problem = traj.problem
    radius = problem.eps * FIRST_RADIUS
    n = problem.n_vehicles
    sep = separation_series(traj)
    while True:
        pairs = near_pairs_of(sep, radius)
        out = run(pairs)
        cert = out[1]
        if cert.min_separation <= radius or len(pairs) == n * (n - 1) // 2:
            return out
        radius = cert.min_separation * (1.0 + 1e-9) if np.isfinite(cert.min_separation) else 2.0 * radius
