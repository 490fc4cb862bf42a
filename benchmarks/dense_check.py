"""An independent dense check of an FRP answer (issue 10, item 1).

It does not use frpqp's certificate, culling, screening or SCP code: it evaluates the
answer through its public evaluation methods only (``position``, ``velocity``,
``acceleration`` of an array of times give (M, N, D)) on a dense uniform grid, then
refines every grid interval that could hold an extremum with a bounded scalar minimisation
(:func:`scipy.optimize.minimize_scalar`, ``method="bounded"``):

- minimum separation over all pairs ``||p_i(t) - p_j(t)||``;
- maximum speed ``||v_i(t)||`` and acceleration ``||a_i(t)||``;
- maximum excess of a boxed vehicle over its region (``max(p - upper, lower - p)``);
- boundary conditions: p, v, a at t = 0 and t = T against the requested ones.

Which intervals are refined: a grid interval [t_k, t_k+1] can hold a value beyond the grid's
best only if the Lipschitz bound ``(g_k + g_k+1 + L dt) / 2`` reaches it, where L bounds the
rate of change (the pair's two largest speeds for a distance, the largest acceleration for
a speed, a finite-difference jerk for an acceleration), taken from the grid with a 25 %
margin. Every sampled local extremum next to such an interval is refined on its two
neighbouring intervals, and every run of such intervals once more as a whole.

Verdicts
--------
``ok``: every bound holds to relative 1e-9 (separation >= eps (1 - 1e-9), speed <= v_max
(1 + 1e-9), ..., boundary mismatch <= 1e-8 relative). ``gross``: the violations beyond
rounding (relative 1e-7; boundary 1e-6). A *false certificate* is an answer whose
``certificate.holds`` is True with a gross violation.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import minimize_scalar

__all__ = ["DenseVerdict", "dense_check", "check_solution", "grid_size", "REL_OK", "REL_GROSS"]

REL_OK = 1e-9  #: relative tolerance of ``ok``
REL_GROSS = 1e-7  #: relative tolerance beyond which a violation is not rounding (false certificate)
BOUNDARY_OK = 1e-8
BOUNDARY_GROSS = 1e-6
SAFETY = 1.25  #: margin on the grid's rate bounds
CHUNK = 2_000_000  #: floats per evaluation chunk (bounds memory)
MAX_BRACKETS = 256  #: local extrema refined per quantity at most (the most promising)


@dataclass
class DenseVerdict:
    """What the dense check found.

    Attributes
    ----------
    ok : bool
        Every bound holds to relative 1e-9.
    violations : list of str
        The bounds that fail at that tolerance, described.
    gross : list of str
        The violations beyond rounding (relative 1e-7, boundary 1e-6).
    min_separation, pair, time : float, (int, int), float
        Minimum distance over [0, T] and all pairs, where and when (inf, (-1, -1) for one vehicle).
    max_speed, speed_vehicle, speed_time, max_accel, accel_vehicle, accel_time
        Maxima of ||v|| and ||a|| and where/when.
    region_excess, region_vehicle, region_time
        Largest excess over a region box (-inf without regions).
    boundary_error : float
        Largest relative mismatch of p, v, a at 0 and T (relative to 1 + the largest
        magnitude of that quantity at that end).
    samples : int
        Grid size.
    refinements : int
        Bounded scalar minimisations run.
    """

    ok: bool
    violations: list[str]
    gross: list[str]
    min_separation: float
    pair: tuple[int, int]
    time: float
    max_speed: float
    speed_vehicle: int
    speed_time: float
    max_accel: float
    accel_vehicle: int
    accel_time: float
    region_excess: float
    region_vehicle: int
    region_time: float
    boundary_error: float
    samples: int
    refinements: int
    eps: float = field(default=math.nan)

    def to_dict(self) -> dict[str, Any]:
        """Plain data (JSON-ready: infinities as strings)."""
        out = asdict(self)
        for k, v in out.items():
            if isinstance(v, float) and not math.isfinite(v):
                out[k] = str(v)
            elif isinstance(v, tuple):
                out[k] = list(v)
        return out


def grid_size(n_vehicles: int, budget: float = 4e6) -> int:
    """Grid points for ``n_vehicles``: about ``budget`` pair-samples, between 2000 and 20000."""
    pairs = max(n_vehicles * (n_vehicles - 1) // 2, 1)
    return int(np.clip(budget // pairs, 2000, 20000))


# ---- evaluation ----------------------------------------------------------------------------------


def _evaluate(fn: Callable[[Any], np.ndarray], t: np.ndarray, n: int, d: int) -> np.ndarray:
    """``fn(t)`` over a long array of times in chunks: (M, N, D)."""
    step = max(1, CHUNK // max(n * d, 1))
    return np.concatenate([np.asarray(fn(t[k : k + step]), dtype=float) for k in range(0, t.size, step)])


def _pair_distances(P: np.ndarray, I: np.ndarray, J: np.ndarray) -> np.ndarray:
    """||P[:, I] - P[:, J]|| for all samples, chunked over time: (M, n_pairs)."""
    m, _, d = P.shape
    out = np.empty((m, I.size))
    step = max(1, CHUNK // max(I.size * d, 1))
    for k in range(0, m, step):
        diff = P[k : k + step, I] - P[k : k + step, J]
        out[k : k + step] = np.sqrt(np.einsum("mpd,mpd->mp", diff, diff))
    return out


# ---- refinement --------------------------------------------------------------------------------


def _refine_max(
    t: np.ndarray,
    g: np.ndarray,
    rate: np.ndarray,
    fn: Callable[[int, float], float],
    xatol: float,
) -> tuple[float, int, float, int]:
    """The maximum over [0, T] of channels g (M, C) sampled at t, refined; (value, channel, time, calls).

    ``rate`` (C,) bounds |dg/dt| of each channel; ``fn(c, t)`` evaluates channel c at a time.
    """
    m, _ = g.shape
    k0, c0 = np.unravel_index(int(np.argmax(g)), g.shape)
    best, best_c, best_t = float(g[k0, c0]), int(c0), float(t[k0])
    if m < 2:
        return best, best_c, best_t, 0
    dt = float(t[1] - t[0])
    ub = 0.5 * (g[:-1] + g[1:] + rate[None, :] * dt)  # (M-1, C): bound on each interval
    cand = ub > best
    cand[max(k0 - 1, 0) : k0 + 1, c0] = True  # the grid's best is always refined
    if not np.any(cand):
        return best, best_c, best_t, 0
    # sampled local maxima next to a candidate interval
    pad = np.full((1, g.shape[1]), -np.inf)
    gp = np.vstack([pad, g, pad])
    loc = (g >= gp[:-2]) & (g >= gp[2:])
    near = np.zeros_like(loc)
    near[:-1] |= cand
    near[1:] |= cand
    ks, cs = np.nonzero(loc & near)
    if ks.size > MAX_BRACKETS:  # the most promising first
        keep = np.argsort(-g[ks, cs], kind="stable")[:MAX_BRACKETS]
        ks, cs = ks[keep], cs[keep]
    brackets = [(max(k - 1, 0), min(k + 1, m - 1), c) for k, c in zip(ks.tolist(), cs.tolist(), strict=True)]
    # every run of candidate intervals, as a whole
    for c in np.nonzero(cand.any(axis=0))[0].tolist():
        col = np.r_[False, cand[:, c], False].astype(np.int8)
        edges = np.diff(col)
        starts, stops = np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0]
        brackets += [(a, b, c) for a, b in zip(starts.tolist(), stops.tolist(), strict=True) if b - a > 2]
        if len(brackets) > 2 * MAX_BRACKETS:
            break
    calls = 0
    for a, b, c in brackets:
        lo, hi = float(t[a]), float(t[b])
        if hi <= lo:
            continue
        res = minimize_scalar(
            lambda x, c=c: -fn(c, x), bounds=(lo, hi), method="bounded", options=dict(xatol=xatol, maxiter=500)
        )
        calls += 1
        val = -float(res.fun)
        if val > best:
            best, best_c, best_t = val, c, float(res.x)
    return best, best_c, best_t, calls


# ---- inputs --------------------------------------------------------------------------------------


def _pva(config: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(p, v, a) of a configuration object or a plain (N, D) array (rest)."""
    p = np.asarray(getattr(config, "p", config), dtype=float)
    v = getattr(config, "v", None)
    a = getattr(config, "a", None)
    v = np.zeros_like(p) if v is None else np.asarray(v, dtype=float)
    a = np.zeros_like(p) if a is None else np.asarray(a, dtype=float)
    return p, v, a


def _regions(regions: Any) -> list[tuple[int, np.ndarray, np.ndarray]]:
    if regions is None:
        return []
    if isinstance(regions, dict) or hasattr(regions, "vehicle"):
        regions = [regions]
    out = []
    for r in regions:
        if isinstance(r, dict):
            out.append((int(r["vehicle"]), np.asarray(r["lower"], float), np.asarray(r["upper"], float)))
        elif hasattr(r, "vehicle"):
            out.append((int(r.vehicle), np.asarray(r.lower, float), np.asarray(r.upper, float)))
        else:
            v, lo, hi = r
            out.append((int(v), np.asarray(lo, float), np.asarray(hi, float)))
    return out


# ---- the check ---------------------------------------------------------------------------------


def dense_check(
    traj: Any,
    initial: Any,
    final: Any,
    T: float,
    eps: float,
    *,
    a_max: float | None = None,
    v_max: float | None = None,
    regions: Sequence[Any] | None = None,
    samples: int | None = None,
    **_ignored: Any,
) -> DenseVerdict:
    """Check trajectories against the bounds of an FRP instance on a dense, refined grid.

    Parameters
    ----------
    traj : object
        Anything with ``position(t)``, ``velocity(t)`` and ``acceleration(t)`` that map a
        float to (N, D) and an array of M times to (M, N, D) (a :class:`frpqp.Solution`).
    initial, final : Configuration or array_like (N, D)
        The requested boundary states (an array means rest).
    T, eps : float
        Duration and minimum separation.
    a_max, v_max : float, optional
        Limits on ||a|| and ||v||.
    regions : sequence of Region, dict or (vehicle, lower, upper), optional
        Boxes.
    samples : int, optional
        Grid size (default :func:`grid_size`). The solver's own ``samples`` keyword is *not*
        this; pass the instance's keyword arguments with ``**kwargs`` and it is ignored.
    **_ignored
        Other keywords of :func:`frpqp.solve` (``K``, ``W``, ...), ignored.

    Returns
    -------
    DenseVerdict
    """
    T, eps = float(T), float(eps)
    p0, v0, a0 = _pva(initial)
    pT, vT, aT = _pva(final)
    n, d = p0.shape
    m = int(samples) if samples else grid_size(n)
    t = np.linspace(0.0, T, m)
    xatol = 1e-12 * max(T, 1e-300)
    P = _evaluate(traj.position, t, n, d)
    V = _evaluate(traj.velocity, t, n, d)
    A = _evaluate(traj.acceleration, t, n, d)
    dt = T / (m - 1)
    calls = 0

    # speed and acceleration (needed as rate bounds below)
    speed = np.sqrt(np.einsum("mnd,mnd->mn", V, V))
    accel = np.sqrt(np.einsum("mnd,mnd->mn", A, A))
    jerk = np.max(np.linalg.norm(np.diff(A, axis=0), axis=-1), axis=0) / dt  # (N,)
    acc_rate = SAFETY * accel.max(axis=0)
    jerk_rate = SAFETY * 2.0 * jerk + 1e-300

    def speed_at(c: int, x: float) -> float:
        return float(np.linalg.norm(np.asarray(traj.velocity(x))[c]))

    def accel_at(c: int, x: float) -> float:
        return float(np.linalg.norm(np.asarray(traj.acceleration(x))[c]))

    vmax, iv, tv, k = _refine_max(t, speed, acc_rate, speed_at, xatol)
    calls += k
    amax, ia, ta, k = _refine_max(t, accel, jerk_rate, accel_at, xatol)
    calls += k

    # separation
    if n >= 2:
        I, J = np.triu_indices(n, 1)
        dist = _pair_distances(P, I, J)
        smax = speed.max(axis=0)
        rate = SAFETY * (smax[I] + smax[J])

        def neg_dist(c: int, x: float) -> float:
            q = np.asarray(traj.position(x))
            return -float(np.linalg.norm(q[I[c]] - q[J[c]]))

        val, c, ts, k = _refine_max(t, -dist, rate, neg_dist, xatol)
        calls += k
        dmin, pair, tsep = -val, (int(I[c]), int(J[c])), ts
        del dist
    else:
        dmin, pair, tsep = math.inf, (-1, -1), math.nan

    # regions
    regs = _regions(regions)
    if regs:
        veh = np.array([r[0] for r in regs])
        lo = np.array([r[1] for r in regs])  # (R, D)
        hi = np.array([r[2] for r in regs])
        Q = P[:, veh, :]  # (M, R, D)
        exc = np.maximum(Q - hi[None], lo[None] - Q).max(axis=-1)  # (M, R)
        smax = speed.max(axis=0)
        rrate = SAFETY * smax[veh]

        def excess_at(c: int, x: float) -> float:
            q = np.asarray(traj.position(x))[veh[c]]
            return float(np.max(np.maximum(q - hi[c], lo[c] - q)))

        rex, rc, tr, k = _refine_max(t, exc, rrate, excess_at, xatol)
        calls += k
        rveh = int(veh[rc])
    else:
        rex, rveh, tr = -math.inf, -1, math.nan

    # boundary conditions
    berr = 0.0
    for when, (pp, vv, aa) in ((0.0, (p0, v0, a0)), (T, (pT, vT, aT))):
        got = (traj.position(when), traj.velocity(when), traj.acceleration(when))
        for g, want in zip(got, (pp, vv, aa), strict=True):
            scale = 1.0 + float(np.max(np.abs(want)))
            berr = max(berr, float(np.max(np.abs(np.asarray(g, float) - want))) / scale)

    pos_scale = 1.0 + max(float(np.max(np.abs(p0))), float(np.max(np.abs(pT))))
    violations: list[str] = []
    gross: list[str] = []

    def judge(bad_ok: bool, bad_gross: bool, text: str) -> None:
        if bad_ok:
            violations.append(text)
        if bad_gross:
            gross.append(text)

    judge(
        dmin < eps * (1 - REL_OK),
        dmin < eps * (1 - REL_GROSS),
        f"separation {dmin:.12g} < eps {eps:.12g} (pair {pair}, t = {tsep:.6g})",
    )
    if v_max is not None:
        judge(
            vmax > v_max * (1 + REL_OK),
            vmax > v_max * (1 + REL_GROSS),
            f"speed {vmax:.12g} > v_max {v_max:.12g} (vehicle {iv}, t = {tv:.6g})",
        )
    if a_max is not None:
        judge(
            amax > a_max * (1 + REL_OK),
            amax > a_max * (1 + REL_GROSS),
            f"accel {amax:.12g} > a_max {a_max:.12g} (vehicle {ia}, t = {ta:.6g})",
        )
    if regs:
        judge(
            rex > REL_OK * pos_scale,
            rex > REL_GROSS * pos_scale,
            f"region excess {rex:.6g} (vehicle {rveh}, t = {tr:.6g})",
        )
    judge(berr > BOUNDARY_OK, berr > BOUNDARY_GROSS, f"boundary mismatch {berr:.3g} (relative)")
    return DenseVerdict(
        ok=not violations,
        violations=violations,
        gross=gross,
        min_separation=float(dmin),
        pair=pair,
        time=float(tsep),
        max_speed=float(vmax),
        speed_vehicle=int(iv),
        speed_time=float(tv),
        max_accel=float(amax),
        accel_vehicle=int(ia),
        accel_time=float(ta),
        region_excess=float(rex),
        region_vehicle=rveh,
        region_time=float(tr),
        boundary_error=berr,
        samples=m,
        refinements=calls,
        eps=eps,
    )


def check_solution(sol: Any, kwargs: dict[str, Any], samples: int | None = None) -> dict[str, Any]:
    """Dense-check a solution of ``frpqp.solve(**kwargs)``; the verdict plus the false-certificate flag.

    Returns
    -------
    dict
        :meth:`DenseVerdict.to_dict` plus ``cert_holds`` (the solution's own claim) and
        ``false_certificate`` (claimed to hold, with a gross violation).
    """
    verdict = dense_check(sol, samples=samples, **{k: v for k, v in kwargs.items() if k != "samples"})
    cert = getattr(sol, "certificate", None)
    holds = bool(getattr(cert, "holds", False))
    out = verdict.to_dict()
    out["cert_holds"] = holds
    out["false_certificate"] = bool(holds and verdict.gross)
    cmin = getattr(cert, "min_separation", None)
    if cmin is not None and math.isfinite(float(cmin)) and math.isfinite(verdict.min_separation):
        out["cert_min_separation"] = float(cmin)
        out["sep_disagreement"] = abs(float(cmin) - verdict.min_separation) / max(float(kwargs["eps"]), 1e-300)
    return out


# ---- self test: deliberately violating trajectories --------------------------------------------


class _Analytic:
    """Two vehicles in 2-D: straight passes with a narrow dip of the distance (for the self test)."""

    def __init__(self, T: float, base: float, dip: float, t_dip: float, width: float) -> None:
        self.T, self.base, self.dip, self.t_dip, self.width = T, base, dip, t_dip, width

    def _sep(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        z = (t - self.t_dip) / self.width
        g = np.exp(-0.5 * z * z)
        s = self.base - self.dip * g
        ds = self.dip * g * z / self.width
        dds = self.dip * g * (1 - z * z) / self.width**2
        return s, ds, dds

    def _eval(self, t: Any, order: int) -> np.ndarray:
        ta = np.atleast_1d(np.asarray(t, float))
        s = self._sep(ta)[order]
        out = np.zeros((ta.size, 2, 2))
        out[:, 1, 1] = s  # vehicle 0 at the origin, vehicle 1 at (0, s(t))
        return out[0] if np.ndim(t) == 0 else out

    def position(self, t: Any) -> np.ndarray:
        return self._eval(t, 0)

    def velocity(self, t: Any) -> np.ndarray:
        return self._eval(t, 1)

    def acceleration(self, t: Any) -> np.ndarray:
        return self._eval(t, 2)


def self_test() -> None:
    """The check finds deliberate violations (a narrow dip between grid points, a head-on pass)."""
    T = 10.0
    # a dip of 1e-3 eps, three times narrower than the grid step, centred between two samples
    m = 2001
    step = T / (m - 1)
    tr = _Analytic(T, base=1.0, dip=1e-3, t_dip=5.0 + 0.37 * step, width=step / 3)
    v = dense_check(tr, np.array([[0.0, 0.0], [0.0, 1.0]]), np.array([[0.0, 0.0], [0.0, 1.0]]), T, 1.0, samples=m)
    assert not v.ok and v.gross, v
    assert abs(v.min_separation - (1.0 - 1e-3)) < 1e-9, v.min_separation
    assert abs(v.time - tr.t_dip) < 1e-6 * T, v.time
    # the same without a dip: holds
    flat = _Analytic(T, base=1.0, dip=0.0, t_dip=5.0, width=1.0)
    v = dense_check(flat, np.array([[0.0, 0.0], [0.0, 1.0]]), np.array([[0.0, 0.0], [0.0, 1.0]]), T, 1.0, samples=m)
    assert v.ok, v
    # a real frpqp trajectory: the unconstrained head-on swap passes through the other vehicle
    from corpus import unconstrained

    import frpqp

    start = np.array([[0.0, 0.0], [10.0, 0.0]])
    pr = frpqp.Problem(start, start[::-1], T=5.0, eps=2.0, K=6)
    v = dense_check(unconstrained(pr), start, start[::-1], 5.0, 2.0)
    assert not v.ok and v.min_separation < 1e-9 and abs(v.time - 2.5) < 1e-6, v
    # a speed limit below the peak and a region that excludes part of the path
    v = dense_check(
        unconstrained(pr), start, start[::-1], 5.0, 1e-12, v_max=1.0, regions=[(0, [-1.0, -1.0], [5.0, 1.0])]
    )
    assert any("speed" in s for s in v.gross) and any("region" in s for s in v.gross), v
    fine = np.linspace(0.0, 5.0, 400001)
    peak = float(np.max(np.linalg.norm(unconstrained(pr).velocity(fine), axis=-1)))
    assert peak - 1e-9 <= v.max_speed <= peak * (1 + 1e-9), (v.max_speed, peak)
    # a certified solution passes
    sol = frpqp.solve(start, start[::-1], T=5.0, eps=2.0, K=6)
    out = check_solution(sol, dict(initial=start, final=start[::-1], T=5.0, eps=2.0, K=6))
    assert out["ok"] and not out["false_certificate"], out
    print("dense_check self test: ok")


if __name__ == "__main__":
    self_test()
