"""Continuous-time certificates: exact extrema of polynomial trajectories over [0, T].

Samples say nothing between samples. The certificate finds, for every pair, the
minimum over the whole interval of ``||p_i(t) - p_j(t)||^2`` (a polynomial of degree
2K+4) from the real roots of its derivative plus the end points, vectorised over
pairs with batched companion-matrix eigenvalues; likewise the maxima of
``||v_i||`` and ``||a_i||`` and the extrema of each position axis for region bounds.

Roots are taken of polynomials in x = 2 t / T - 1 on [-1, 1] (monomials there are
well-scaled) and joined by a fixed grid of candidate points (2 deg + 1 Chebyshev
points): a root lost to rounding could only make the reported extremum that of the
nearest grid point. Tests compare the certificate against dense sampling.

:func:`certify` roots only what can matter: Bernstein coefficients on 16 parts of
[-1, 1] bound every polynomial from both sides, and a pair (vehicle, region axis)
whose bound cannot beat a value another one attains cannot hold the extremum. The
certificate is the exhaustive one (:func:`check`), which tests compare it with.

With an ellipsoid the pairs are measured in ``||(p_i - p_j) / ellipsoid||`` (positions scaled
axis by axis, :mod:`frpqp.plan.geometry`); obstacles add the clearance ``||mask (p_i - c)|| - r``
of every (vehicle, obstacle) pair, rooted and pruned like the pairs.

Longer than 500 lines: one exact certificate (pairs, limits, regions, obstacles) and its pruned twin.
"""

from __future__ import annotations

import weakref
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..poly import bounds, extrema, horner, real_roots, squared_norm, stacked_squares, to_monomial
from ..problem import Problem
from ..solution import Certificate
from ..trajectory import Trajectory
from .culling import all_pairs, near_pairs_of
from .geometry import geometry, obstacle_differences, scaled_series

__all__ = [
    "Checks",
    "check",
    "check_all",
    "pair_dips",
    "certificate_from",
    "certify",
    "pair_minima",
    "separation_series",
    "obstacle_dips",
]

Array = NDArray[Any]  # float arrays, and int index arrays alike
_CHUNK = 16384  # pairs per batch: bounds memory at (chunk x degree^2) floats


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
        i, j = pairs[sl, 0], pairs[sl, 1]
        diff = mono[i] - mono[j]
        fmin, xmin, _, _, roots, rvals = extrema(squared_norm(diff), keep_roots=True)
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
    order = np.argsort(values, axis=1)[:, :n_local]
    picked = np.take_along_axis(roots, order, axis=1)
    first = np.where(np.isnan(picked[:, :1]), fallback[:, None], picked[:, :1])
    return np.where(np.isnan(picked), first, picked)


def separation_series(traj: Trajectory) -> Array:
    """Legendre series in x (N, D, K+3) of the positions in the separation norm's coordinates (scaled)."""
    return scaled_series(traj.problem, traj.series[0])


def obstacle_dips(traj: Trajectory, index: Array, threshold: float | Array) -> tuple[Array, Array]:
    """Every stationary point of the distance of obstacle pairs ``index`` (q = i M + k) below ``threshold``.

    Returns
    -------
    index : ndarray of int, shape (Q,)
        Position in ``index`` of each dip.
    x : ndarray, shape (Q,)
        Where (in x = 2 t / T - 1).
    """
    m = geometry(traj.problem).n_obstacles
    f = squared_norm(obstacle_differences(traj.problem, to_monomial(traj.series[0]))[index])
    roots = real_roots(f[:, 1:] * np.arange(1, f.shape[1]))
    vals = horner(f[:, None, :], np.nan_to_num(roots))
    radius = geometry(traj.problem).radius[np.asarray(index) % m]
    below = ~np.isnan(roots) & (vals < (np.asarray(threshold) * radius)[:, None] ** 2)
    k, j = np.nonzero(below)
    return k, roots[k, j]


def pair_dips(pos_series: Array, pairs: Array, threshold: float) -> tuple[Array, Array]:
    """Every stationary point of ``||p_i - p_j||`` below ``threshold``, for the given pairs.

    Used for lazy refinement: one new row per dip, not only at each pair's global minimum.

    Returns
    -------
    index : ndarray of int, shape (Q,)
        Row of ``pairs`` of each dip.
    x : ndarray, shape (Q,)
        Where (in x = 2 t / T - 1).
    """
    mono = to_monomial(pos_series)
    f = squared_norm(mono[pairs[:, 0]] - mono[pairs[:, 1]])
    g = f[:, 1:] * np.arange(1, f.shape[1])
    roots = real_roots(g)
    vals = horner(f[:, None, :], np.nan_to_num(roots))
    below = ~np.isnan(roots) & (vals < threshold**2)
    index, k = np.nonzero(below)
    return index, roots[index, k]


@dataclass(frozen=True)
class _Constants:
    """What the certificate needs of a problem, computed once per problem."""

    ends: Array  # (n_p + n_v + n_a, 6): stacked Legendre series to p, v, a at x = -1 and x = 1
    target: Array  # (N, D, 6): the problem's p, v, a at t = 0 and t = T
    scale: Array  # (6,): 1 + their largest magnitude, per quantity and end
    region_vehicle: Array  # (R,)
    region_lower: Array  # (R * D,)
    region_upper: Array
    position_scale: float  # 1 + the largest end-point coordinate: the region tolerance's scale


_CONSTANTS: weakref.WeakKeyDictionary[Problem, _Constants] = weakref.WeakKeyDictionary()


def _constants(problem: Problem) -> _Constants:
    got = _CONSTANTS.get(problem)
    if got is not None:
        return got
    init, fin = problem.initial, problem.final
    target = np.stack([init.p, fin.p, init.v, fin.v, init.a, fin.a], axis=-1)
    n_p = problem.K + 3
    ends = np.zeros((3 * n_p - 3, 6))
    r0 = 0
    for q, n in enumerate((n_p, n_p - 1, n_p - 2)):  # P_k(-1) = (-1)^k, P_k(1) = 1
        ends[r0 : r0 + n, 2 * q] = (-1.0) ** np.arange(n)
        ends[r0 : r0 + n, 2 * q + 1] = 1.0
        r0 += n
    regions = problem.regions
    lower = np.array([r.lower for r in regions], dtype=float).ravel()
    upper = np.array([r.upper for r in regions], dtype=float).ravel()
    out = _Constants(
        ends=ends,
        target=target,
        scale=1.0 + np.max(np.abs(target), axis=(0, 1)),
        region_vehicle=np.array([r.vehicle for r in regions], dtype=np.int64),
        region_lower=lower,
        region_upper=upper,
        position_scale=1.0 + max(float(np.max(np.abs(init.p))), float(np.max(np.abs(fin.p)))),
    )
    for a in (out.ends, out.target, out.scale, out.region_vehicle, out.region_lower, out.region_upper):
        a.setflags(write=False)
    _CONSTANTS[problem] = out
    return out


def _boundary_error(problem: Problem, series: tuple[Array, Array, Array]) -> float:
    """Largest relative mismatch of p, v, a at t = 0 and T with the problem's."""
    c = _constants(problem)
    got = np.concatenate(series, axis=-1) @ c.ends  # (N, D, 6)
    return float(np.max(np.abs(got - c.target) / c.scale))


def _region_excess(problem: Problem, fmin: Array, xmin: Array, fmax: Array, xmax: Array) -> tuple[Array, Array]:
    """Per region, from the axis extrema (R * D,) of its vehicle: the largest excess and its x."""
    c = _constants(problem)
    d = problem.dim
    below, above = c.region_lower - fmin, fmax - c.region_upper
    exc = np.maximum(below, above).reshape(-1, d)
    xs = np.where(below >= above, xmin, xmax).reshape(-1, d)
    k = np.argmax(exc, axis=1)
    rows = np.arange(exc.shape[0])
    return exc[rows, k], xs[rows, k]


@dataclass(frozen=True)
class Checks:
    """Per-pair and per-vehicle extrema over [0, T], from which a certificate is built.

    Attributes
    ----------
    pairs : ndarray of int, shape (P, 2)
    pair_dist, pair_time : ndarray, shape (P,)
        Minimum distance of each pair and when (s).
    speed, speed_time, accel, accel_time : ndarray, shape (N,)
        Maximum speed and acceleration norm of each vehicle and when.
    region_excess, region_time : ndarray, shape (R,)
        Largest excess of each region's vehicle over its box (<= 0 holds) and when.
    region_vehicle : ndarray of int, shape (R,)
    boundary_error : float
    pair_local : ndarray, shape (P, n_local)
        Times (s) of each pair's lowest interior dips (see :func:`pair_minima`).
    obstacle_clearance, obstacle_time : ndarray, shape (N * M,)
        Minimum of distance - radius of every (vehicle i, obstacle k) pair q = i M + k, and when (s).
    obstacle_local : ndarray, shape (N * M, n_local)
        Times (s) of each obstacle pair's lowest interior dips.
    """

    pairs: Array
    pair_dist: Array
    pair_time: Array
    speed: Array
    speed_time: Array
    accel: Array
    accel_time: Array
    region_excess: Array
    region_time: Array
    region_vehicle: Array
    boundary_error: float
    pair_local: Array
    obstacle_clearance: Array = field(default_factory=lambda: np.empty(0))
    obstacle_time: Array = field(default_factory=lambda: np.empty(0))
    obstacle_local: Array = field(default_factory=lambda: np.empty((0, 0)))


def _squared_norms(vectors: list[Array]) -> list[Array]:
    """:func:`~frpqp.poly.stacked_squares`, batch by batch: (B_k, 2 n_k - 1) each."""
    if not vectors:
        return []
    f = stacked_squares(vectors)
    out, r0 = [], 0
    for v in vectors:
        out.append(f[r0 : r0 + v.shape[0], : 2 * v.shape[2] - 1])
        r0 += v.shape[0]
    return out


def _stacked_extrema(polys: list[Array], keep_roots: bool = False) -> list[tuple[Array, ...]]:
    """:func:`~frpqp.poly.extrema` of several batches of polynomials in one vectorised pass."""
    m = max(p.shape[1] for p in polys)
    f = np.zeros((sum(p.shape[0] for p in polys), m))
    r0 = 0
    for p in polys:
        f[r0 : r0 + p.shape[0], : p.shape[1]] = p
        r0 += p.shape[0]
    out = extrema(f, keep_roots=keep_roots)
    ends = np.cumsum([p.shape[0] for p in polys])
    return [tuple(o[e - p.shape[0] : e] for o in out) for p, e in zip(polys, ends, strict=True)]


def _pair_array(pairs: Array | None, n: int) -> Array:
    """(P, 2) int64 pairs; None gives all i < j."""
    if pairs is None:
        return all_pairs(n)
    return np.asarray(pairs, dtype=np.int64).reshape(-1, 2)


def check(traj: Trajectory, pairs: Array | None = None, full: bool = True, n_local: int = 0) -> Checks:
    """Exact extrema over [0, T] for the given pairs (default all) and every vehicle.

    With ``full=False``, the cheaper check used between iterations, the speed and
    acceleration maxima are computed only where the problem bounds them (NaN
    otherwise) and the boundary conditions, which hold by construction, are not
    re-evaluated (``boundary_error`` 0).
    """
    problem = traj.problem
    T = problem.T
    n = problem.n_vehicles
    series = traj.series
    pairs = _pair_array(pairs, n)
    mono_p = to_monomial(series[0])
    mono_s = scaled_series(problem, mono_p)
    geo = geometry(problem)
    # Speed, acceleration, region axes, obstacle pairs (and the pairs, when few) share one root-finding pass.
    want_v = full or problem.v_max is not None
    want_a = full or problem.a_max is not None
    few = 0 < len(pairs) <= _CHUNK
    n_obs = geo.n_obstacles
    vectors = [to_monomial(series[1])] if want_v else []
    if want_a:
        vectors.append(to_monomial(series[2]))
    if n_obs:
        odiff = obstacle_differences(problem, mono_p)
        vectors.append(odiff)
    if few:
        diff = mono_s[pairs[:, 0]] - mono_s[pairs[:, 1]]
        vectors.append(diff)
    squares = _squared_norms(vectors)
    polys = squares[: int(want_v) + int(want_a)]
    veh = np.array([r.vehicle for r in problem.regions], dtype=np.int64)
    if veh.size:
        polys.append(mono_p[veh].reshape(veh.size * problem.dim, -1))
    if n_obs:
        polys.append(squares[int(want_v) + int(want_a)])
    if few:
        polys.append(squares[-1])
    results = _stacked_extrema(polys, keep_roots=(few or n_obs > 0) and n_local > 0) if polys else []
    nan = np.full(n, np.nan)
    k = 0
    speed = xv = accel = xa = nan
    if want_v:
        speed, xv = np.sqrt(np.maximum(results[k][2], 0.0)), results[k][3]
        k += 1
    if want_a:
        accel, xa = np.sqrt(np.maximum(results[k][2], 0.0)), results[k][3]
        k += 1
    if veh.size:
        exc, xr = _region_excess(problem, *results[k][:4])
        k += 1
    else:
        exc, xr = np.empty(0), np.empty(0)
    if n_obs:
        res = results[k]
        k += 1
        clear = _distance_at(odiff, res[1]) - np.tile(geo.radius, n)
        xo, olocal = res[1], (_lowest(res[4], res[5], res[1], n_local) if n_local else np.empty((len(odiff), 0)))
    else:
        clear, xo, olocal = np.empty(0), np.empty(0), np.empty((0, n_local))
    if few:
        res = results[k]
        xs = res[1]
        dist = _distance_at(diff, xs)
        local = _lowest(res[4], res[5], xs, n_local) if n_local else np.empty((len(pairs), 0))
    elif len(pairs):
        dist, xs, local = pair_minima(scaled_series(problem, series[0]), pairs, n_local)
    else:
        dist, xs, local = np.empty(0), np.empty(0), np.empty((0, n_local))
    to_t = lambda x: (np.asarray(x) + 1.0) * (T / 2.0)  # noqa: E731
    return Checks(
        pairs=pairs,
        pair_dist=dist,
        pair_time=to_t(xs),
        speed=speed,
        speed_time=to_t(xv),
        accel=accel,
        accel_time=to_t(xa),
        region_excess=exc,
        region_time=to_t(xr),
        region_vehicle=veh,
        boundary_error=_boundary_error(problem, series) if full else 0.0,
        pair_local=to_t(local),
        obstacle_clearance=clear,
        obstacle_time=to_t(xo),
        obstacle_local=to_t(olocal),
    )


def certificate_from(problem: Problem, ch: Checks) -> Certificate:
    """Summarise :class:`Checks` into a :class:`Certificate` for ``problem``'s bounds."""
    if ch.pair_dist.size:
        k = int(np.argmin(ch.pair_dist))
        min_sep, pair, t_sep = float(ch.pair_dist[k]), (int(ch.pairs[k, 0]), int(ch.pairs[k, 1])), ch.pair_time[k]
    else:
        min_sep, pair, t_sep = float("inf"), (-1, -1), 0.0
    iv = int(np.argmax(ch.speed)) if not np.isnan(ch.speed).all() else 0
    ia = int(np.argmax(ch.accel)) if not np.isnan(ch.accel).all() else 0
    if ch.region_excess.size:
        r = int(np.argmax(ch.region_excess))
        region_violation, region_vehicle, region_time = (
            float(ch.region_excess[r]),
            int(ch.region_vehicle[r]),
            float(ch.region_time[r]),
        )
    else:
        region_violation, region_vehicle, region_time = float("-inf"), -1, 0.0
    obstacle = _obstacle_min(ch.obstacle_clearance, ch.obstacle_time, problem)
    return _certificate(
        problem,
        min_sep,
        pair,
        float(t_sep),
        float(ch.speed[iv]),
        iv,
        float(ch.speed_time[iv]),
        float(ch.accel[ia]),
        ia,
        float(ch.accel_time[ia]),
        region_violation,
        region_vehicle,
        region_time,
        ch.boundary_error,
        obstacle,
    )


_NO_OBSTACLE = (float("inf"), -1, -1, 0.0)


def _obstacle_min(clear: Array, when: Array, problem: Problem) -> tuple[float, int, int, float]:
    """(clearance, vehicle, obstacle, time) of the smallest clearance (q = i M + k), or no obstacle."""
    if not clear.size:
        return _NO_OBSTACLE
    q = int(np.argmin(clear))
    m = len(problem.obstacles)
    return float(clear[q]), q // m, q % m, float(when[q])


def _certificate(
    problem: Problem,
    min_sep: float,
    pair: tuple[int, int],
    t_sep: float,
    speed: float,
    iv: int,
    t_speed: float,
    accel: float,
    ia: int,
    t_accel: float,
    region_violation: float,
    region_vehicle: int,
    t_region: float,
    boundary_error: float,
    obstacle: tuple[float, int, int, float] = _NO_OBSTACLE,
) -> Certificate:
    """The certificate of these extrema, and whether every bound of ``problem`` holds."""
    scale = _constants(problem).position_scale
    holds = (
        min_sep >= problem.eps * (1.0 - 1e-12)
        and (problem.v_max is None or speed <= problem.v_max * (1.0 + 1e-12))
        and (problem.a_max is None or accel <= problem.a_max * (1.0 + 1e-12))
        and region_violation <= 1e-12 * scale
        and obstacle[0] >= -1e-12 * scale
        and boundary_error <= 1e-8
    )
    return Certificate(
        min_separation=min_sep,
        pair=pair,
        time=t_sep,
        max_speed=speed,
        speed_vehicle=iv,
        speed_time=t_speed,
        max_accel=accel,
        accel_vehicle=ia,
        accel_time=t_accel,
        region_violation=region_violation,
        region_vehicle=region_vehicle,
        region_time=t_region,
        boundary_error=boundary_error,
        eps=problem.eps,
        v_max=problem.v_max,
        a_max=problem.a_max,
        holds=bool(holds),
        obstacle_clearance=obstacle[0],
        obstacle_vehicle=obstacle[1],
        obstacle_index=obstacle[2],
        obstacle_time=obstacle[3],
    )


def _certify_pairs(traj: Trajectory, pairs: Array | None = None) -> Certificate:
    """Certify a trajectory against its problem's bounds over all of [0, T], for the given pairs.

    The certificate of ``certificate_from(problem, check(traj, pairs))``, found with
    less work: pairs and vehicles whose Bernstein bounds show that they cannot attain
    the minimum separation, the maximum speed or the maximum acceleration skip the
    exact root finding (tests compare the two).

    Parameters
    ----------
    traj : Trajectory
        Trajectories (a solution is one).
    pairs : ndarray of int, shape (P, 2), optional
        Pairs to check; default all N (N-1) / 2. A caller that passes fewer must
        have proved the others apart by other means.

    Returns
    -------
    Certificate
    """
    problem = traj.problem
    n, T = problem.n_vehicles, problem.T
    pairs = _pair_array(pairs, n)
    mono_p, mono_v, mono_a = (to_monomial(s) for s in traj.series)
    mono_s = scaled_series(problem, mono_p)
    c = _constants(problem)
    n_reg = c.region_vehicle.size * problem.dim
    geo = geometry(problem)
    n_obs = n * geo.n_obstacles
    odiff = obstacle_differences(problem, mono_p) if n_obs else None
    few = len(pairs) <= _CHUNK
    # One array of polynomials in x: squared speeds, squared accelerations, region axes, squared obstacle
    # distances, then (when few) squared pair distances; each part is kept only where it may attain its extremum.
    sq = stacked_squares(
        [mono_v, mono_a]
        + ([odiff] if odiff is not None else [])
        + ([mono_s[pairs[:, 0]] - mono_s[pairs[:, 1]]] if few else [])
    )
    f = np.zeros((len(sq) + n_reg, sq.shape[1]))
    f[: 2 * n] = sq[: 2 * n]
    if n_reg:
        f[2 * n : 2 * n + n_reg, : mono_p.shape[-1]] = mono_p[c.region_vehicle].reshape(n_reg, -1)
    f[2 * n + n_reg :] = sq[2 * n :]
    lower, upper, end_min, end_max = bounds(f)
    keep = np.empty(len(f), dtype=bool)
    keep[:n] = upper[:n] >= end_max[:n].max()  # may attain the maximum speed
    keep[n : 2 * n] = upper[n : 2 * n] >= end_max[n : 2 * n].max()
    reg = slice(2 * n, 2 * n + n_reg)
    if n_reg:  # an axis whose excess bound stays below an excess that another axis of the region attains
        bound = np.maximum(c.region_lower - lower[reg], upper[reg] - c.region_upper).reshape(-1, problem.dim)
        attained = np.maximum(c.region_lower - end_min[reg], end_max[reg] - c.region_upper).reshape(-1, problem.dim)
        keep[reg] = (bound >= attained.max(axis=1, keepdims=True)).ravel()
    obs = slice(2 * n + n_reg, 2 * n + n_reg + n_obs)
    if n_obs:  # a clearance bound above a clearance that another obstacle pair attains
        radius = np.tile(geo.radius, n)
        attained = np.min(np.sqrt(np.maximum(end_min[obs], 0.0)) - radius)
        keep[obs] = np.sqrt(np.maximum(lower[obs], 0.0)) - radius <= attained
    first = obs.stop
    if few:
        keep[first:] = lower[first:] <= end_min[first:].min(initial=np.inf)
        kept = pairs[keep[first:]]
    else:  # by chunks: bounds for all, then the exact minima of those that may attain it
        low, least = [], np.inf
        for start in range(0, len(pairs), _CHUNK):
            sl = pairs[start : start + _CHUNK]
            lo, _, e_min, _ = bounds(squared_norm(mono_s[sl[:, 0]] - mono_s[sl[:, 1]]))
            low.append(lo)
            least = min(least, float(e_min.min()))
        kept = pairs[np.concatenate(low) <= least]
    rows = np.flatnonzero(keep)
    # Exact extrema of the kept rows; the others get extrema that cannot win (+-inf).
    fmin, xmin, fmax, xmax = np.full(len(f), np.inf), np.zeros(len(f)), np.full(len(f), -np.inf), np.zeros(len(f))
    fmin[rows], xmin[rows], fmax[rows], xmax[rows] = extrema(f[rows])
    to_t = T / 2.0
    if n_reg:
        exc, xr = _region_excess(problem, fmin[reg], xmin[reg], fmax[reg], xmax[reg])
        r = int(exc.argmax())
        region = (float(exc[r]), int(c.region_vehicle[r]), (float(xr[r]) + 1.0) * to_t)
    else:
        region = (float("-inf"), -1, 0.0)
    obstacle = _NO_OBSTACLE
    if odiff is not None:
        q = np.flatnonzero(keep[obs])
        clear = np.full(n_obs, np.inf)
        clear[q] = _distance_at(odiff[q], xmin[obs][q]) - radius[q]
        obstacle = _obstacle_min(clear, (xmin[obs] + 1.0) * to_t, problem)
    if few:
        xs = xmin[first:][keep[first:]]
        dist = _distance_at(mono_s[kept[:, 0]] - mono_s[kept[:, 1]], xs)
    else:
        dist, xs, _ = pair_minima(scaled_series(problem, traj.series[0]), kept)
    if len(kept):
        k = int(dist.argmin())
        sep = (float(dist[k]), (int(kept[k, 0]), int(kept[k, 1])), (float(xs[k]) + 1.0) * to_t)
    else:
        sep = (float("inf"), (-1, -1), 0.0)
    iv, ia = int(fmax[:n].argmax()), n + int(fmax[n : 2 * n].argmax())
    return _certificate(
        problem,
        *sep,
        float(np.sqrt(max(fmax[iv], 0.0))),
        iv,
        (float(xmax[iv]) + 1.0) * to_t,
        float(np.sqrt(max(fmax[ia], 0.0))),
        ia - n,
        (float(xmax[ia]) + 1.0) * to_t,
        *region,
        _boundary_error(problem, traj.series),
        obstacle,
    )


def certify(traj: Trajectory, pairs: Array | None = None) -> Certificate:
    """Certify trajectories against their problem's bounds over all of [0, T]: the one way to certify.

    Every pair is covered: exactly where the swept boxes of :mod:`frpqp.plan.culling`
    cannot prove the pair farther apart than the minimum found, by those boxes elsewhere
    (the culling radius is raised to the exact minimum found until that minimum is no
    larger than it, so the reported minimum is the minimum over all pairs). Pairs and
    vehicles whose Bernstein bounds show that they cannot attain an extremum skip the
    exact root finding: the result equals ``certificate_from(problem, check(traj))``
    (tests compare the two).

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
        return _certify_pairs(traj, pairs)
    return _over_all_pairs(traj, lambda p: (None, _certify_pairs(traj, p)))[1]


def check_all(traj: Trajectory, n_local: int = 0) -> tuple[Checks, Certificate]:
    """:func:`certify` over every pair, with the per-pair and per-vehicle :class:`Checks` it is built from."""

    def run(pairs: Array) -> tuple[Checks, Certificate]:
        ch = check(traj, pairs, n_local=n_local)
        return ch, certificate_from(traj.problem, ch)

    return _over_all_pairs(traj, run)


def _over_all_pairs(traj: Trajectory, run: Callable[[Array], tuple[Any, Certificate]]) -> tuple[Any, Certificate]:
    """``run`` on the pairs within the culling radius, widened until the minimum found lies within it."""
    problem = traj.problem
    radius = problem.eps
    n = problem.n_vehicles
    sep = separation_series(traj)
    while True:
        pairs = near_pairs_of(sep, radius)
        out = run(pairs)
        cert = out[1]
        if cert.min_separation <= radius or len(pairs) == n * (n - 1) // 2:
            return out
        radius = cert.min_separation * (1.0 + 1e-9) if np.isfinite(cert.min_separation) else 2.0 * radius
