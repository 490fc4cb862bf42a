"""An adversarial, seeded corpus of FRP instances (issue 10, item 1).

Every instance is a small record: a name, a category and the keyword arguments of
:func:`frpqp.solve` (``initial``, ``final``, ``T``, ``eps``, ``K`` and optionally ``W``,
``a_max``, ``v_max``, ``regions``). The generator draws only from
``np.random.default_rng([seed, category])``, so a category's instances do not change when
another category changes, and the same seed always gives the same corpus. Each instance is
valid input: ``frpqp.Problem(**kwargs)`` constructs without error (candidates that raise
:class:`frpqp.InputError` are drawn again).

Categories
----------
``random2d``, ``random3d``
    Random groups of 2 to 30 vehicles: fresh goals, permuted starts or shifted starts.
``near_feasible``
    eps up to ``1 - 1e-9`` of the closest end-point distance.
``antipodal2d``, ``antipodal3d``
    Circle swaps (vehicle i to the opposite point), N <= 30, K 4..12, eps 0.3 to 0.95 of the
    neighbour spacing; 3-D circles lie in z = 0, in a tilted plane or off the origin.
``rotation``
    A formation (circle, line, grid, wedge, random) rotated about its centroid.
``cube``
    8 vehicles on the vertices of a cube, goals permuted (antipodal, cyclic, random).
``collinear``
    Vehicles on a line in 2-D or 3-D, goal the reversed order.
``grid_transpose``
    Grids whose goal is the transposed grid (axes permuted in 3-D).
``boundary_va``
    Nonzero boundary velocities and accelerations.
``weights``
    Scalar, per-vehicle and per-axis weights W from 1e-2 to 1e2.
``limits``
    v_max and/or a_max at 1.5 to 3 times the unconstrained solution's peaks.
``regions``
    Boxes around a vehicle's start and goal (some as tight as eps / 2 to the side).
``oned``
    D = 1: order kept (feasible), order changed (provably infeasible, ``expect="infeasible"``),
    boundary velocities.
``extremes``
    T from 1 to 1000, eps from 1e-3 to 100, K 4 to 12, positions scaled with eps.
``reproducers``
    The two instances of the issue, verbatim.

Held out (:func:`held_out`, not in :func:`corpus`, so that its instances stay comparable):

``tilted``
    Antipodal swaps of 20 to 30 vehicles with K 10 to 12 in a random tilted plane (some with the
    1e-6 jitter), the kind of ``antipodal3d-04`` and ``-13``: to hold a fix made on those two
    against instances it was not tuned on.

Usage
-----
>>> from corpus import corpus, get
>>> insts = corpus()                    # doctest: +SKIP
>>> sol = frpqp.solve(**get("cube-03").kwargs, backend="auto")   # doctest: +SKIP
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np

import frpqp
from frpqp.instances import random_points

__all__ = ["Instance", "CATEGORIES", "corpus", "held_out", "get", "quick_subset", "unconstrained", "lower_bound"]

Array = np.ndarray
Rng = np.random.Generator


@dataclass(frozen=True, eq=False)
class Instance:
    """One benchmark instance.

    Attributes
    ----------
    name : str
        Unique, stable name (``"<category>-<index>"``).
    category : str
        One of :data:`CATEGORIES`.
    kwargs : dict
        Keyword arguments of :func:`frpqp.solve` (no ``backend``).
    note : str
        What the instance is, for people.
    expect : str
        ``"infeasible"`` where no solution exists (1-D order changes), else ``""``.
    tags : tuple of str
        Extra labels (``"antipodal"`` marks every antipodal swap, reproducers included).
    """

    name: str
    category: str
    kwargs: dict[str, Any] = field(repr=False)
    note: str = ""
    expect: str = ""
    tags: tuple[str, ...] = ()

    def problem(self) -> frpqp.Problem:
        """The validated :class:`frpqp.Problem` of the instance."""
        return frpqp.Problem(**self.kwargs)

    def summary(self) -> dict[str, Any]:
        """Plain-data description (N, D, K, T, eps and which options are set)."""
        kw = self.kwargs
        p = np.asarray(getattr(kw["initial"], "p", kw["initial"]))
        return dict(
            name=self.name,
            category=self.category,
            note=self.note,
            expect=self.expect,
            tags=list(self.tags),
            N=int(p.shape[0]),
            D=int(p.shape[1]),
            K=int(kw.get("K", 4)),
            T=float(kw["T"]),
            eps=float(kw["eps"]),
            W=kw.get("W") is not None,
            v_max=kw.get("v_max"),
            a_max=kw.get("a_max"),
            regions=len(kw.get("regions") or ()),
            boundary_va=isinstance(kw["initial"], frpqp.Configuration) or isinstance(kw["final"], frpqp.Configuration),
        )

    def snippet(self, backend: str = "auto") -> str:
        """Python that reproduces a solve of this instance (run from the repository root)."""
        return (
            "import sys; sys.path.insert(0, 'benchmarks')\n"
            "import frpqp\n"
            "from corpus import get\n"
            f"inst = get({self.name!r})   # {self.note}\n"
            f"sol = frpqp.solve(**inst.kwargs, backend={backend!r})\n"
        )


# ---- geometry helpers --------------------------------------------------------------------------


def min_distance(*configs: Array) -> float:
    """Smallest distance between two vehicles within any of the given (N, D) configurations."""
    best = math.inf
    for p in configs:
        p = np.asarray(p, dtype=float)
        if p.shape[0] < 2:
            continue
        d2 = np.sum((p[:, None, :] - p[None, :, :]) ** 2, axis=-1)
        d2[np.diag_indices(p.shape[0])] = np.inf
        best = min(best, float(np.sqrt(d2.min())))
    return best


def scatter(rng: Rng, n: int, d: int, side: float, gap: float) -> Array:
    """``n`` uniform points in ``[0, side]^d``, none closer than ``gap``: :func:`frpqp.instances.random_points`.

    Candidates come 4 n at a time, and the box widens by 10 % after every batch that leaves
    points missing (200 batches at most), so a crowded draw still succeeds.
    """
    return random_points(rng, n, side, gap, dim=d, max_draws=800 * n, batch=4 * n, widen=1.1)


def rotation_matrix(rng: Rng, d: int, angle: float | None = None) -> Array:
    """A rotation of R^d: in 2-D by ``angle`` (random if None), in 3-D about a random axis."""
    if angle is None:
        angle = float(rng.uniform(0.0, 2.0 * np.pi))
    c, s = math.cos(angle), math.sin(angle)
    if d == 1:
        return np.eye(1)
    if d == 2:
        return np.array([[c, -s], [s, c]])
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    x = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + s * x + (1 - c) * x @ x


def random_orthonormal(rng: Rng, d: int) -> Array:
    """A random orthogonal matrix (QR of a Gaussian matrix, signs fixed)."""
    q, r = np.linalg.qr(rng.normal(size=(d, d)))
    return q * np.sign(np.diag(r))


def circle(n: int, radius: float, phase: float = 0.0) -> Array:
    """``n`` points evenly on a circle in the plane, shape (n, 2)."""
    a = phase + 2.0 * np.pi * np.arange(n) / n
    return radius * np.c_[np.cos(a), np.sin(a)]


def formation(rng: Rng, kind: str, n: int, spacing: float, d: int) -> Array:
    """A formation of ``n`` vehicles with neighbour spacing about ``spacing``, centred at 0."""
    if kind == "circle":
        pts = circle(n, spacing / (2 * math.sin(math.pi / max(n, 2))))
    elif kind == "line":
        pts = np.c_[spacing * (np.arange(n) - (n - 1) / 2), np.zeros(n)]
    elif kind == "grid":
        c = math.ceil(math.sqrt(n))
        ij = np.array([(k % c, k // c) for k in range(n)], dtype=float)
        pts = spacing * ij
    elif kind == "wedge":
        k = np.arange(n)
        side = np.where(k % 2 == 0, 1.0, -1.0) * ((k + 1) // 2)
        pts = spacing * np.c_[-np.abs(side) * 0.8, side * 0.7]
    else:  # random
        pts = scatter(rng, n, 2, spacing * math.sqrt(n) * 1.5, spacing)
    pts = pts - pts.mean(axis=0)
    if d == 3:
        pts = np.c_[pts, np.zeros(n)]
        if kind == "random":
            pts[:, 2] = rng.uniform(-spacing, spacing, n)
    return pts


def log_uniform(rng: Rng, lo: float, hi: float) -> float:
    """A log-uniform draw from [lo, hi]."""
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


# ---- the unconstrained solution (the LB) ------------------------------------------------------


def _lazy_unconstrained() -> tuple[Callable[..., Any], type]:
    """``basis`` and ``Trajectory`` (fixed places: frpqp.basis, frpqp.trajectory)."""
    try:
        from frpqp.basis import basis
        from frpqp.trajectory import Trajectory
    except ImportError:  # modules being moved around: look in the new layout
        from frpqp.poly.basis import basis  # type: ignore[no-redef]
        from frpqp.problem.trajectory import Trajectory  # type: ignore[no-redef]
    return basis, Trajectory


def unconstrained(problem: frpqp.Problem) -> Any:
    """The unconstrained minimum-energy trajectories of ``problem`` (same boundary data)."""
    basis, Trajectory = _lazy_unconstrained()
    b = basis(problem.K, problem.T)
    i, f = problem.initial, problem.final
    r = b.boundary_data(i.p, i.v, i.a, f.p, f.v, f.a)
    return Trajectory(problem, r @ b.particular.T)


def lower_bound(kwargs: dict[str, Any]) -> float:
    """LB: the cost of the unconstrained minimum-energy trajectories (no separation, no limits)."""
    kw = {k: kwargs[k] for k in ("initial", "final", "T", "eps", "K", "W") if k in kwargs}
    return float(unconstrained(frpqp.Problem(**kw)).cost)


def unconstrained_peaks(kwargs: dict[str, Any], samples: int = 2001) -> tuple[float, float]:
    """Max speed and max acceleration of the unconstrained solution, on a grid."""
    kw = {k: kwargs[k] for k in ("initial", "final", "T", "eps", "K", "W") if k in kwargs}
    traj = unconstrained(frpqp.Problem(**kw))
    t = np.linspace(0.0, float(kw["T"]), samples)
    v = float(np.max(np.linalg.norm(traj.velocity(t), axis=-1)))
    a = float(np.max(np.linalg.norm(traj.acceleration(t), axis=-1)))
    return v, a


# ---- categories --------------------------------------------------------------------------------


def _eps_of(rng: Rng, *configs: Array, lo: float = 0.2, hi: float = 0.9) -> float:
    return float(rng.uniform(lo, hi)) * min_distance(*configs)


def _random_group(rng: Rng, d: int, k: int) -> tuple[dict[str, Any], str]:
    n = int(rng.integers(2, 31)) if k >= 3 else (2, 30, 15)[k]
    side = 10.0 * n ** (1.0 / d)
    gap = 0.1 * side / n ** (1.0 / d)
    start = scatter(rng, n, d, side, gap)
    mode = ("fresh", "permuted", "shifted")[k % 3]
    if mode == "fresh":
        goal = scatter(rng, n, d, side, gap)
    elif mode == "permuted":
        goal = start[rng.permutation(n)]
    else:
        goal = start + rng.uniform(-0.5, 0.5, size=d) * side
    K = int(rng.integers(4, 9))
    T = float(rng.uniform(5.0, 50.0))
    eps = _eps_of(rng, start, goal)
    return dict(initial=start, final=goal, T=T, eps=eps, K=K), f"N={n} {mode} goals, K={K}"


def _near_feasible(rng: Rng, k: int) -> tuple[dict[str, Any], str]:
    deltas = (1e-9, 1e-7, 1e-5, 1e-3, 1e-2)
    delta = deltas[k % len(deltas)]
    d = 2 + (k // len(deltas)) % 2
    n = int(rng.integers(2, 13))
    side = 8.0 * n ** (1.0 / d)
    start = scatter(rng, n, d, side, 1.0)
    mode = ("permuted", "fresh", "pair-swap")[k % 3]
    if mode == "fresh":
        goal = scatter(rng, n, d, side, 1.0)
    elif mode == "permuted":
        goal = start[rng.permutation(n)]
    else:  # the closest pair of the start swaps places, the others stay
        d2 = np.sum((start[:, None] - start[None]) ** 2, axis=-1) + np.diag(np.full(n, np.inf))
        i, j = np.unravel_index(np.argmin(d2), d2.shape)
        goal = start.copy()
        goal[[i, j]] = start[[j, i]]
    eps = (1.0 - delta) * min_distance(start, goal)
    K = int(rng.integers(4, 10))
    T = float(rng.uniform(5.0, 40.0))
    return dict(initial=start, final=goal, T=T, eps=eps, K=K), f"N={n} D={d} {mode}, eps = (1 - {delta:g}) d_min"


def _antipodal(rng: Rng, k: int, d: int) -> tuple[dict[str, Any], str]:
    fracs = (0.3, 0.95, 0.5, 0.8)
    n = int(rng.integers(2, 31)) if k >= 4 else (30, 30, 2, 3)[k]
    K = int(rng.integers(4, 13)) if k >= 4 else (12, 4, 12, 8)[k]
    f = float(rng.uniform(0.3, 0.95)) if k >= 4 else fracs[k]
    eps = log_uniform(rng, 0.01, 10.0)
    R = eps / f / (2 * math.sin(math.pi / n))
    T = log_uniform(rng, 1.0, 100.0)
    p = circle(n, R, phase=float(rng.uniform(0, 2 * np.pi)) if k % 5 == 4 else 0.0)
    how = "plane"
    if d == 3:
        p = np.c_[p, np.zeros(n)]
        style = k % 3
        if style == 1:
            p = p @ random_orthonormal(rng, 3).T
            how = "tilted"
        elif style == 2:
            p = p + np.array([0.0, 0.0, R * rng.uniform(0.5, 2.0)])
            how = "z-offset"
    centre = p.mean(axis=0)
    goal = 2 * centre - p
    if k % 7 == 6:  # a tiny asymmetry: the exact tie broken by noise instead
        goal = goal + rng.normal(scale=1e-6 * R, size=goal.shape)
        how += "+jitter"
    note = f"N={n} K={K} eps/spacing={f:.3g} {how}"
    return dict(initial=p, final=goal, T=T, eps=eps, K=K), note, "antipodal"  # type: ignore[return-value]


def _rotation(rng: Rng, k: int) -> tuple[dict[str, Any], str]:
    kinds = ("circle", "line", "grid", "wedge", "random")
    kind = kinds[k % 5]
    d = 2 if k % 2 == 0 else 3
    n = int(rng.integers(3, 21))
    spacing = log_uniform(rng, 0.5, 20.0)
    base = formation(rng, kind, n, spacing, d)
    angles = (math.pi / 2, math.pi, 2 * math.pi / 3, None)
    angle = angles[(k // 5) % 4]
    Rm = rotation_matrix(rng, d, angle)
    offset = rng.uniform(-5, 5, size=d) * spacing
    start = base + offset
    goal = base @ Rm.T + offset
    K = int(rng.integers(4, 11))
    T = log_uniform(rng, 2.0, 60.0)
    eps = _eps_of(rng, start, goal, lo=0.3, hi=0.95)
    ang = "random" if angle is None else f"{math.degrees(angle):.0f} deg"
    return dict(initial=start, final=goal, T=T, eps=eps, K=K), f"{kind} N={n} D={d} rotated {ang}"


def _cube(rng: Rng, k: int) -> tuple[dict[str, Any], str]:
    v = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=float)
    side = log_uniform(rng, 0.5, 50.0)
    modes = ("antipodal", "cyclic", "mirror-x", "random", "derangement")
    mode = modes[k % 5]
    if mode == "antipodal":
        perm = np.array([7 - i for i in range(8)])
    elif mode == "cyclic":
        perm = np.roll(np.arange(8), int(rng.integers(1, 8)))
    elif mode == "mirror-x":
        perm = np.array([i ^ 4 for i in range(8)])
    else:
        while True:
            perm = rng.permutation(8)
            if mode == "random" and np.any(perm != np.arange(8)):
                break
            if mode == "derangement" and np.all(perm != np.arange(8)):
                break
    start = side * (v - 0.5) + rng.uniform(-3, 3, size=3) * side
    goal = start[perm]
    f = float(rng.uniform(0.3, 0.95))
    K = int(rng.integers(4, 13))
    T = log_uniform(rng, 1.0, 100.0)
    return (
        dict(initial=start, final=goal, T=T, eps=f * side, K=K),
        f"{mode} perm {''.join(map(str, perm))}, eps/side={f:.2f}, K={K}",
    )


def _collinear(rng: Rng, k: int) -> tuple[dict[str, Any], str]:
    n = int(rng.integers(2, 13)) if k >= 2 else (8, 12)[k]
    d = 2 if k % 2 == 0 else 3
    s = log_uniform(rng, 0.5, 50.0)
    u = rng.normal(size=d)
    u /= np.linalg.norm(u)
    if k % 4 == 0:
        u = np.eye(d)[0]  # along an axis: the lateral axes start exactly at zero
    start = s * np.arange(n)[:, None] * u[None, :] + rng.uniform(-2, 2, size=d) * s
    goal = start[::-1].copy()
    f = float(rng.uniform(0.3, 0.95))
    K = int(rng.integers(4, 13))
    T = log_uniform(rng, 1.0, 100.0)
    return dict(initial=start, final=goal, T=T, eps=f * s, K=K), f"N={n} D={d} eps/spacing={f:.2f} K={K}"


def _grid_transpose(rng: Rng, k: int) -> tuple[dict[str, Any], str]:
    s = log_uniform(rng, 0.5, 20.0)
    if k % 3 != 2:
        r = int(rng.integers(2, 6))
        c = r if k % 3 == 0 else int(rng.integers(2, 6))
        ij = np.array([(i, j) for i in range(r) for j in range(c)], dtype=float)
        start, goal = s * ij, s * ij[:, ::-1]
        shape = f"{r}x{c}"
    else:
        a, b, c = (int(x) for x in rng.integers(2, 4, size=3))
        ijk = np.array([(i, j, m) for i in range(a) for j in range(b) for m in range(c)], dtype=float)
        start, goal = s * ijk, s * ijk[:, [1, 2, 0]]
        shape = f"{a}x{b}x{c}"
    f = float(rng.uniform(0.3, 0.95))
    K = int(rng.integers(4, 11))
    T = log_uniform(rng, 1.0, 60.0)
    eps = f * min_distance(start, goal)
    return dict(initial=start, final=goal, T=T, eps=eps, K=K), f"{shape} grid, eps/spacing={f:.2f} K={K}"


def _boundary_va(rng: Rng, k: int) -> tuple[dict[str, Any], str]:
    d = 2 + k % 2
    n = int(rng.integers(2, 11))
    T = log_uniform(rng, 2.0, 50.0)
    side = 10.0 * n ** (1.0 / d)
    if k % 5 == 4:  # head-on pair, moving towards each other at both ends
        start = np.array([[0.0] * d, [side] + [0.0] * (d - 1)])
        goal = start[::-1].copy()
        n = 2
    else:
        start = scatter(rng, n, d, side, 1.0)
        goal = start[rng.permutation(n)] if k % 2 else scatter(rng, n, d, side, 1.0)
    vs, as_ = side / T, side / T**2
    which = ("both", "initial", "final")[k % 3]
    v0 = rng.normal(scale=vs, size=(n, d))
    a0 = rng.normal(scale=as_, size=(n, d))
    vT = rng.normal(scale=vs, size=(n, d))
    aT = rng.normal(scale=as_, size=(n, d))
    if k % 5 == 4:
        v0 = np.array([[vs] + [0.0] * (d - 1), [-vs] + [0.0] * (d - 1)])
        vT = v0.copy()
    init = frpqp.Configuration(start, v0, a0) if which != "final" else frpqp.Configuration(start)
    fin = frpqp.Configuration(goal, vT, aT) if which != "initial" else frpqp.Configuration(goal)
    K = int(rng.integers(4, 11))
    eps = _eps_of(rng, start, goal)
    head = "head-on " if k % 5 == 4 else ""
    return dict(initial=init, final=fin, T=T, eps=eps, K=K), f"{head}N={n} D={d} v,a at {which} K={K}"


def _weights(rng: Rng, k: int) -> tuple[dict[str, Any], str, str]:
    tag = ""
    if k % 2 == 0:
        kw, note = _random_group(rng, 2 + (k // 2) % 2, k + 3)
    else:
        kw, note, tag = _antipodal(rng, 4 + k, 2 + (k // 2) % 2)  # type: ignore[misc]
    n, d = np.asarray(kw["initial"]).shape
    form = ("scalar", "per-vehicle", "per-axis")[k % 3]
    if form == "scalar":
        W: Any = log_uniform(rng, 1e-2, 1e2)
    elif form == "per-vehicle":
        W = np.exp(rng.uniform(math.log(1e-2), math.log(1e2), size=n))
    else:
        W = np.exp(rng.uniform(math.log(1e-2), math.log(1e2), size=(n, d)))
    kw["W"] = W
    return kw, f"{form} W; {note}", tag


def _limits(rng: Rng, k: int) -> tuple[dict[str, Any], str, str]:
    tag = ""
    if k % 3 == 2:
        kw, note, tag = _antipodal(rng, 4 + k, 2 + k % 2)  # type: ignore[misc]
        kw["K"] = int(min(kw["K"], 8))
    else:
        kw, note = _random_group(rng, 2 + k % 2, k + 3)
    v_peak, a_peak = unconstrained_peaks(kw)
    which = ("both", "v_max", "a_max")[k % 3]
    fv, fa = float(rng.uniform(1.5, 3.0)), float(rng.uniform(1.5, 3.0))
    parts = []
    if which in ("both", "v_max"):
        kw["v_max"] = fv * v_peak
        parts.append(f"v_max={fv:.2f}x")
    if which in ("both", "a_max"):
        kw["a_max"] = fa * a_peak
        parts.append(f"a_max={fa:.2f}x")
    return kw, f"{' '.join(parts)} unconstrained peak; {note}", tag


def _regions(rng: Rng, k: int) -> tuple[dict[str, Any], str]:
    if k % 4 == 3:  # two vehicles head-on, each boxed around its own segment
        d = 2 + k % 2
        L = log_uniform(rng, 5.0, 50.0)
        start = np.zeros((2, d))
        start[1, 0] = L
        goal = start[::-1].copy()
        eps = float(rng.uniform(0.1, 0.5)) * L
        kw: dict[str, Any] = dict(
            initial=start, final=goal, T=log_uniform(rng, 2.0, 50.0), eps=eps, K=int(rng.integers(4, 11))
        )
        note = f"head-on pair, D={d}"
    else:
        kw, note = _random_group(rng, 2 + k % 2, k + 3)
    start, goal, eps = np.asarray(kw["initial"]), np.asarray(kw["final"]), float(kw["eps"])
    n, d = start.shape
    m = int(rng.integers(1, n + 1))
    who = np.sort(rng.choice(n, size=m, replace=False))
    lo = np.minimum(start[who], goal[who])
    hi = np.maximum(start[who], goal[who])
    margin = rng.uniform(0.5, 3.0, size=(m, d)) * eps
    regs = [frpqp.Region(int(i), lo[r] - margin[r], hi[r] + margin[r]) for r, i in enumerate(who)]
    kw["regions"] = regs
    return kw, f"{m} boxed vehicles (margin {margin.min() / eps:.2f}..{margin.max() / eps:.2f} eps); {note}"


def _oned(rng: Rng, k: int) -> tuple[dict[str, Any], str, str] | tuple[dict[str, Any], str]:
    n = int(rng.integers(2, 11))
    gaps = rng.uniform(1.0, 5.0, size=n - 1)
    start = np.r_[0.0, np.cumsum(gaps)][:, None]
    K = int(rng.integers(4, 13))
    T = log_uniform(rng, 1.0, 100.0)
    mode = ("kept", "reversed", "swap-one", "kept-va", "stretched")[k % 5]
    if mode in ("kept", "kept-va"):
        g2 = rng.uniform(1.0, 5.0, size=n - 1)
        goal = np.r_[0.0, np.cumsum(g2)][:, None] + rng.uniform(-10, 10)
    elif mode == "stretched":
        goal = start * rng.uniform(0.3, 3.0) + rng.uniform(-10, 10)
    elif mode == "reversed":
        goal = start[::-1].copy()
    else:
        goal = start.copy()
        i = int(rng.integers(0, n - 1)) if n > 2 else 0
        goal[[i, i + 1]] = start[[i + 1, i]]
    eps = _eps_of(rng, start, goal, lo=0.3, hi=0.95)
    kw: dict[str, Any] = dict(initial=start, final=goal, T=T, eps=eps, K=K)
    if mode == "kept-va":
        kw["initial"] = frpqp.Configuration(start, rng.normal(scale=5.0 / T, size=(n, 1)))
        kw["final"] = frpqp.Configuration(
            goal, rng.normal(scale=5.0 / T, size=(n, 1)), rng.normal(scale=5.0 / T**2, size=(n, 1))
        )
    note = f"N={n} order {mode}, K={K}"
    if mode in ("reversed", "swap-one"):
        return kw, note + " (no solution: vehicles cannot pass on a line)", "infeasible"
    return kw, note


def _extremes(rng: Rng, k: int) -> tuple[dict[str, Any], str]:
    Ts = (1.0, 1000.0)
    epss = (1e-3, 100.0)
    T = Ts[k % 2] if k < 8 else log_uniform(rng, 1.0, 1000.0)
    eps = epss[(k // 2) % 2] if k < 8 else log_uniform(rng, 1e-3, 100.0)
    K = (4, 12)[(k // 4) % 2] if k < 8 else int(rng.integers(4, 13))
    shape = ("swap2", "circle", "random", "collinear", "random-va")[k % 5]
    d = 2 + (k // 5) % 2
    f = float(rng.uniform(0.3, 0.9))
    s = eps / f  # neighbour spacing
    if shape == "swap2":
        start = np.zeros((2, d))
        start[1, 0] = s
        goal = start[::-1].copy()
    elif shape == "circle":
        n = int(rng.integers(3, 13))
        start = np.c_[circle(n, s / (2 * math.sin(math.pi / n))), np.zeros((n, d - 2))]
        goal = -start
    elif shape == "collinear":
        n = int(rng.integers(3, 9))
        start = np.zeros((n, d))
        start[:, 0] = s * np.arange(n)
        goal = start[::-1].copy()
    else:
        n = int(rng.integers(3, 13))
        start = scatter(rng, n, d, 3 * s * n ** (1.0 / d), s)
        goal = start[rng.permutation(n)]
    offset = (rng.uniform(-100, 100, size=d) * s) if k % 3 == 0 else np.zeros(d)
    start, goal = start + offset, goal + offset
    kw: dict[str, Any] = dict(initial=start, final=goal, T=T, eps=eps, K=K)
    if shape == "random-va":
        n = start.shape[0]
        kw["initial"] = frpqp.Configuration(start, rng.normal(scale=s / T, size=(n, d)))
        kw["final"] = frpqp.Configuration(
            goal, rng.normal(scale=s / T, size=(n, d)), rng.normal(scale=s / T**2, size=(n, d))
        )
    off = " offset" if k % 3 == 0 else ""
    return kw, f"{shape} D={d} T={T:.4g} eps={eps:.3g} K={K}{off}"


def _reproducers(rng: Rng, k: int) -> tuple[dict[str, Any], str, str]:
    if k == 0:
        N = 30
        a = 2 * np.pi * np.arange(N) / N
        eps = 0.0515
        R = eps / 0.3 / (2 * np.sin(np.pi / N))
        p = R * np.c_[np.cos(a), np.sin(a), np.zeros(N)]
        return dict(initial=p, final=-p, T=76.96, eps=eps, K=12), "issue 10: N=30 3-D antipodal, K=12", "antipodal"
    x = 67.65834272742761 * np.arange(8)
    q = np.c_[x, np.zeros(8)]
    kw = dict(initial=q, final=q[::-1], T=1.8347441061199306, eps=26.985430853423182, K=7)
    return kw, "issue 10: 8 collinear reversed, K=7", ""


#: (category, count, draw(rng, index)); draw returns (kwargs, note[, expect-or-tag]).
CATEGORY_TABLE: list[tuple[str, int, Callable[[Rng, int], Any]]] = [
    ("random2d", 30, lambda r, k: _random_group(r, 2, k)),
    ("random3d", 30, lambda r, k: _random_group(r, 3, k)),
    ("near_feasible", 25, _near_feasible),
    ("antipodal2d", 30, lambda r, k: _antipodal(r, k, 2)),
    ("antipodal3d", 30, lambda r, k: _antipodal(r, k, 3)),
    ("rotation", 25, _rotation),
    ("cube", 20, _cube),
    ("collinear", 20, _collinear),
    ("grid_transpose", 20, _grid_transpose),
    ("boundary_va", 25, _boundary_va),
    ("weights", 20, _weights),
    ("limits", 25, _limits),
    ("regions", 20, _regions),
    ("oned", 20, _oned),
    ("extremes", 30, _extremes),
    ("reproducers", 2, _reproducers),
]
CATEGORIES: tuple[str, ...] = tuple(c for c, _, _ in CATEGORY_TABLE)


def _valid(kwargs: dict[str, Any]) -> bool:
    try:
        frpqp.Problem(**kwargs)
    except frpqp.InputError:
        return False
    return True


def _instances(seed: int) -> Iterator[Instance]:
    for ci, (cat, count, draw) in enumerate(CATEGORY_TABLE):
        rng = np.random.default_rng([seed, ci])
        for k in range(count):
            for _attempt in range(50):
                out = draw(rng, k)
                kw, note = out[0], out[1]
                extra = out[2] if len(out) > 2 else ""
                if cat == "reproducers" or _valid(kw):
                    break
            else:  # pragma: no cover - the draws above are valid by construction
                raise RuntimeError(f"{cat}-{k:02d}: no valid draw in 50 attempts")
            expect = extra if extra == "infeasible" else ""
            tags = (extra,) if extra and extra != "infeasible" else ()
            if cat.startswith("antipodal"):
                tags = ("antipodal",)
            yield Instance(f"{cat}-{k:02d}", cat, kw, note, expect, tags)


@lru_cache(maxsize=4)
def _cached(seed: int) -> tuple[Instance, ...]:
    return tuple(_instances(seed))


def corpus(seed: int = 0) -> list[Instance]:
    """All instances of the corpus for ``seed`` (deterministic; cached per seed).

    Parameters
    ----------
    seed : int, default 0
        Seed of ``np.random.default_rng([seed, category_index])``.

    Returns
    -------
    list of Instance
        In category order (:data:`CATEGORIES`), then by index.
    """
    return list(_cached(seed))


def _tilted(rng: Rng, k: int) -> tuple[dict[str, Any], str]:
    n = int(rng.integers(20, 31))
    K = int(rng.integers(10, 13))
    f = float(rng.uniform(0.3, 0.95))
    eps = log_uniform(rng, 0.01, 10.0)
    R = eps / f / (2 * math.sin(math.pi / n))
    T = log_uniform(rng, 1.0, 100.0)
    p = np.c_[circle(n, R, phase=float(rng.uniform(0, 2 * np.pi))), np.zeros(n)] @ random_orthonormal(rng, 3).T
    goal = -p
    how = "tilted"
    if k % 3 == 2:
        goal = goal + rng.normal(scale=1e-6 * R, size=goal.shape)
        how += "+jitter"
    return dict(initial=p, final=goal, T=T, eps=eps, K=K), f"N={n} K={K} eps/spacing={f:.3g} {how}"


@lru_cache(maxsize=4)
def held_out(seed: int = 0, count: int = 12) -> tuple[Instance, ...]:
    """The held-out ``tilted`` instances (not in :func:`corpus`): tilted K = 10-12 antipodal swaps.

    Drawn from ``np.random.default_rng([seed, 1000])``, apart from every category's stream.

    Parameters
    ----------
    seed : int, default 0
        The seed.
    count : int, default 12
        How many.
    """
    rng = np.random.default_rng([seed, 1000])
    out = []
    for k in range(count):
        kw, note = _tilted(rng, k)
        out.append(Instance(f"tilted-{k:02d}", "tilted", kw, note, "", ("antipodal",)))
    return tuple(out)


def get(name: str, seed: int = 0) -> Instance:
    """The instance called ``name`` (of the corpus, or held out)."""
    for inst in (*_cached(seed), *held_out(seed)):
        if inst.name == name:
            return inst
    raise KeyError(f"no instance {name!r} in the corpus (seed {seed})")


def quick_subset(instances: list[Instance], size: int = 40) -> list[Instance]:
    """A deterministic subset of about ``size`` instances spread over every category.

    Both reproducers are always in; the rest is taken round-robin over the categories,
    evenly spaced within each.
    """
    by: dict[str, list[Instance]] = {}
    for inst in instances:
        by.setdefault(inst.category, []).append(inst)
    chosen: list[Instance] = list(by.pop("reproducers", []))
    fractions = (0.0, 0.5, 1.0, 0.25, 0.75, 0.125, 0.375, 0.625, 0.875)
    for frac in fractions:
        for insts in by.values():
            if len(chosen) >= size:
                break
            pick = insts[round(frac * (len(insts) - 1))]
            if pick not in chosen:
                chosen.append(pick)
    order = {inst.name: k for k, inst in enumerate(instances)}
    return sorted(chosen, key=lambda i: order[i.name])


if __name__ == "__main__":
    insts = corpus()
    counts: dict[str, int] = {}
    for inst in insts:
        counts[inst.category] = counts.get(inst.category, 0) + 1
    print(f"{len(insts)} instances")
    for cat, cnt in counts.items():
        print(f"  {cat:16s} {cnt}")
