"""Reconfiguration library: FRP solutions between ordered pairs of formations, computed off line.

A library is built once (in parallel through any :class:`concurrent.futures.Executor`),
stored as one versioned JSON document (:mod:`frpqp.io.library`), and read by the group
controller and the formation graph.

Trajectories are stored *relative to the group center*: edge ``a -> b`` solves the FRP
from the offsets of ``a`` to the offsets of ``b``; a region given in absolute
coordinates around ``center`` is shifted into that frame before solving (FRP is
invariant under translation), and the controller adds the (possibly moving) group
center back. Every edge is a :class:`Reconfiguration`, a :class:`~frpqp.Solution` of
that problem with the names of its two formations: it evaluates, certifies and exports
like any solution.

Formations are at rest, so edge ``b -> a`` is edge ``a -> b`` run backwards in time;
by default the build solves one of the two and obtains the other by that reversal,
certified anew (``mirror=False`` solves both).

The build saves the library to its store after every completed edge
(``store=frpqp.io.LibraryFile(path)``: an atomic rewrite of one file), so an
interrupted build leaves a valid library holding what it finished, and building again
with the same arguments and store solves only the rest.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass, field
from functools import partial
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike
from tqdm import tqdm

from ..api import solve_problem
from ..arrays import Array
from ..basis import from_paper
from ..errors import InfeasibleError, InputError, LibraryError
from ..executors import run_as_completed
from ..numbers import positive_scalar
from ..obstacles import Obstacle, coerce_obstacles, obstacle_to_dict
from ..options import SolverOptions
from ..plan.certificate import certify
from ..problem import Problem, Region
from ..solution import Solution
from ..trajectory import Trajectory
from .formations import Formation

__all__ = ["LibraryError", "LibraryStore", "Reconfiguration", "Library", "build_library", "edge_problem"]


@dataclass(frozen=True, eq=False)
class Reconfiguration(Solution):
    """One stored reconfiguration: the solution of edge ``start -> goal``, relative to the group center.

    Parameters
    ----------
    problem, coef, certificate, iterations, history, status, solve_time, backend, permutation, attempts
        A :class:`~frpqp.Solution`'s: ``problem`` holds the offsets of the two formations and the
        library's parameters; ``status`` is the solver's, or ``"time reversal of a->b"``.
    start, goal : str
        Formation names of the edge.
    """

    start: str = ""
    goal: str = ""

    @property
    def name(self) -> str:
        """Edge name ``"start->goal"``."""
        return f"{self.start}->{self.goal}"

    @property
    def solver_status(self) -> str:
        """How the edge was obtained (:attr:`status`: the solver's status, or the time reversal it is)."""
        return self.status

    @classmethod
    def from_solution(cls, sol: Any, start: str, goal: str, problem: Problem | None = None) -> Reconfiguration:
        """The edge ``start -> goal`` of a solution (of ``problem``, default the solution's own)."""
        problem = sol.problem if problem is None else problem
        coef = getattr(sol, "coef", None)
        coef = from_paper(np.asarray(sol.accel_coeffs, dtype=float), problem.T) if coef is None else np.array(coef)
        coef.setflags(write=False)
        return cls(
            problem=problem,
            coef=coef,
            certificate=sol.certificate,
            iterations=int(getattr(sol, "iterations", 0)),
            status=str(getattr(sol, "status", "")),
            solve_time=float(getattr(sol, "solve_time", float("nan"))),
            backend=str(getattr(sol, "backend", "")),
            start=start,
            goal=goal,
        )


class LibraryStore(Protocol):
    """Where a library is kept while it is built (:class:`frpqp.io.LibraryFile` is one)."""

    def load(self) -> Library | None:
        """The library stored so far, or None when there is none."""

    def save(self, library: Library) -> object:
        """Keep ``library`` (every completed edge so far).

        Parameters
        ----------
        library : Library
            The library as built so far.
        """


@dataclass(frozen=True, eq=False)
class Library:
    """Reconfigurations between ordered pairs of formations.

    Attributes
    ----------
    formations : dict of str to Formation
        The formations, in build order.
    params : dict
        The build parameters (see the module docstring).
    entries : dict of (str, str) to Reconfiguration
        Solved edges.
    failures : dict of (str, str) to str
        Edges with no certified solution, and why.
    """

    formations: dict[str, Formation]
    params: dict[str, Any]
    entries: dict[tuple[str, str], Reconfiguration]
    failures: dict[tuple[str, str], str] = field(default_factory=dict)

    def __getitem__(self, pair: tuple[str, str]) -> Reconfiguration:
        try:
            return self.entries[pair]
        except KeyError:
            why = self.failures.get(pair)
            msg = f"no reconfiguration {pair[0]!r} -> {pair[1]!r} in the library"
            raise KeyError(msg + (f" (infeasible: {why})" if why else "")) from None

    def __contains__(self, pair: object) -> bool:
        return pair in self.entries

    def __len__(self) -> int:
        return len(self.entries)

    @property
    def pairs(self) -> list[tuple[str, str]]:
        """Solved edges, in (from, to) formation order."""
        return list(self.entries)


def _weights(W: ArrayLike | None, n: int, dim: int) -> list[list[float]] | None:
    if W is None:
        return None
    w = np.asarray(W, dtype=float)
    if w.ndim == 1 and w.shape == (n,):
        w = w[:, None]
    try:
        return np.broadcast_to(w, (n, dim)).tolist()
    except ValueError:
        raise InputError(f"W: expected a scalar, shape ({n},) or ({n}, {dim}), got {w.shape}") from None


def _center(center: ArrayLike, dim: int) -> list[float]:
    c = np.asarray(center, dtype=float)
    if c.shape != (dim,) or not np.all(np.isfinite(c)):
        raise InputError(f"center: expected {dim} finite numbers, got shape {c.shape}")
    return c.tolist()


def _scales(ellipsoid: Any, dim: int) -> list[Any]:
    scales = list(ellipsoid) if isinstance(ellipsoid, Iterable) and not isinstance(ellipsoid, (str, bytes)) else []
    if len(scales) != dim:
        raise InputError(f"ellipsoid: expected {dim} positive axis scales (one per axis), got {ellipsoid!r}")
    return scales


def _params(
    T: float,
    eps: float,
    K: int,
    W: ArrayLike | None,
    a_max: float | None,
    v_max: float | None,
    center: ArrayLike | None,
    regions: Iterable[Region] | None,
    backend: str,
    tol: float,
    max_iter: int,
    n: int,
    dim: int,
    ellipsoid: Sequence[float] | None = None,
    obstacles: Iterable[Obstacle | Mapping[str, Any]] | None = None,
) -> dict[str, Any]:
    """Normalised, JSON-ready build parameters (the same whether given or loaded)."""
    solver = SolverOptions(backend=str(backend), tol=tol, max_iter=max_iter)
    out: dict[str, Any] = {
        "T": positive_scalar(T, "T"),
        "eps": positive_scalar(eps, "eps"),
        "K": int(K),
        "W": _weights(W, n, dim),
        "a_max": None if a_max is None else positive_scalar(a_max, "a_max"),
        "v_max": None if v_max is None else positive_scalar(v_max, "v_max"),
        "center": None if center is None else _center(center, dim),
        "regions": [],
        "backend": solver.backend,
        "tol": solver.tol,
        "max_iter": solver.max_iter,
        "ellipsoid": None if ellipsoid is None else [positive_scalar(x, "ellipsoid") for x in _scales(ellipsoid, dim)],
        "obstacles": [obstacle_to_dict(o) for o in coerce_obstacles(obstacles, dim)],
    }
    for r in regions or ():
        if not isinstance(r, Region):
            r = Region(r["vehicle"], r["lower"], r["upper"]) if isinstance(r, dict) else Region(*r)
        out["regions"].append({"vehicle": r.vehicle, "lower": r.lower.tolist(), "upper": r.upper.tolist()})
    return out


def edge_problem(params: Mapping[str, Any], initial: Array, final: Array, T: float | None = None) -> Problem:
    """The FRP of one edge from the library parameters: offsets to offsets, regions and obstacles in the center's frame.

    Parameters
    ----------
    params : mapping
        The library's build parameters (:attr:`Library.params`; older ones lack ellipsoid and obstacles).
    initial, final : ndarray, shape (N, D)
        The two formations' offsets from the center.
    T : float, optional
        The duration (default the parameters').
    """
    center = np.zeros(initial.shape[1]) if params["center"] is None else np.asarray(params["center"])
    regions = [
        Region(r["vehicle"], np.asarray(r["lower"]) - center, np.asarray(r["upper"]) - center)
        for r in params["regions"]
    ]
    obstacles = [
        {**o, "center": (np.asarray(o["center"]) - center[: len(o["center"])]).tolist()}
        for o in params.get("obstacles") or ()
    ]
    return Problem(  # Problem coerces the arrays and the obstacle dicts
        initial,  # type: ignore[arg-type]
        final,  # type: ignore[arg-type]
        T=params["T"] if T is None else T,
        eps=params["eps"],
        K=params["K"],
        W=params["W"],
        a_max=params["a_max"],
        v_max=params["v_max"],
        regions=tuple(regions),
        ellipsoid=params.get("ellipsoid"),
        obstacles=obstacles,  # type: ignore[arg-type]
    )


def _solve_edge(
    task: dict[str, Any], solve: Callable[..., Any] | None = None
) -> Reconfiguration | tuple[str, str, str]:
    """Solve one edge (in a worker process too): the edge, or (from, to, why) when it is infeasible."""
    if solve is None:
        solve = solve_problem
    params = task["params"]
    problem = edge_problem(params, np.asarray(task["initial"]), np.asarray(task["final"]))
    try:
        sol = solve(problem, backend=params["backend"], tol=params["tol"], max_iter=params["max_iter"])
    except InfeasibleError as exc:
        return task["from"], task["to"], f"{exc.kind}: {exc}"
    return Reconfiguration.from_solution(sol, task["from"], task["to"], problem)


def _mirror_edge(
    forward: Reconfiguration, params: Mapping[str, Any], initial: Array, final: Array
) -> Reconfiguration | None:
    """The edge from ``initial`` to ``final`` as ``forward`` (``final`` to ``initial``) run backwards in time.

    a(t) -> a(T - t) flips the sign of every odd shifted-Legendre coefficient; positions
    are integrated from the new initial state, and the result is certified anew. None
    when it does not certify (or the durations differ).
    """
    t0 = time.perf_counter()
    problem = edge_problem(params, np.asarray(initial, dtype=float), np.asarray(final, dtype=float))
    if forward.T != problem.T:
        return None
    coef = forward.coef * (-1.0) ** np.arange(forward.coef.shape[-1])
    traj = Trajectory(problem, coef)
    cert = certify(traj)
    if not cert.holds:
        return None
    coef.setflags(write=False)
    return Reconfiguration(
        problem=problem,
        coef=coef,
        certificate=cert,
        iterations=0,
        status=f"time reversal of {forward.start}->{forward.goal}",
        solve_time=time.perf_counter() - t0,
        backend=forward.backend,
        start=forward.goal,
        goal=forward.start,
    )


def _coerce_formations(formations: Mapping[str, Any] | Sequence[Formation]) -> dict[str, Formation]:
    if isinstance(formations, Mapping):
        forms = {k: v if isinstance(v, Formation) else Formation(k, v) for k, v in formations.items()}
    else:
        forms = {}
        for f in formations:
            if not isinstance(f, Formation):
                kind = type(f).__name__
                raise InputError(f"formations: expected Formation objects or a mapping, got {kind}")
            forms[f.name] = f
    if len(forms) < 2:
        raise InputError(f"formations: a library needs at least 2 formations, got {len(forms)}")
    shapes = {f.offsets.shape for f in forms.values()}
    if len(shapes) != 1:
        raise InputError(f"formations: every formation needs the same (N, D), got {sorted(shapes)}")
    return forms


def build_library(
    formations: Mapping[str, Any] | Sequence[Formation],
    pairs: Iterable[tuple[str, str]] | None = None,
    *,
    store: LibraryStore | None = None,
    T: float = 30.0,
    eps: float = 10.0,
    K: int = 4,
    W: ArrayLike | None = None,
    a_max: float | None = None,
    v_max: float | None = None,
    center: ArrayLike | None = None,
    regions: Iterable[Region] | None = None,
    backend: str = SolverOptions.backend,
    tol: float = SolverOptions.tol,
    max_iter: int = SolverOptions.max_iter,
    executor: Executor | None = None,
    workers: int | None = None,
    progress: bool | None = None,
    solve: Callable[..., Any] | None = None,
    mirror: bool = True,
    ellipsoid: Sequence[float] | None = None,
    obstacles: Iterable[Obstacle | Mapping[str, Any]] | None = None,
) -> Library:
    """Solve the FRP of every ordered pair of formations (or of ``pairs``).

    Parameters
    ----------
    formations : mapping of str to Formation or array_like (N, D), or sequence of Formation
        The formations (all with the same N and D).
    pairs : iterable of (str, str), optional
        The edges to solve; default every ordered pair of different formations.
    store : LibraryStore, optional
        Where the library is kept while it is built, e.g. ``frpqp.io.LibraryFile(path)``.
        When it holds a library the build resumes: its finished edges are kept (its
        parameters and formations must match) and only the missing ones are solved. It
        is saved after every completed edge.
    T, eps, K, W, a_max, v_max
        FRP parameters shared by every edge (see :class:`frpqp.Problem`).
    center : array_like, shape (D,), optional
        The group center that ``regions`` (absolute coordinates) refer to.
    regions : iterable of Region, optional
        Boxes, absolute, that given vehicles must not leave (e.g. the paper's safety
        rectangle of UAV1).
    backend, tol, max_iter
        Passed to :func:`frpqp.solve_problem` (default ``"auto"``, as everywhere).
    executor : concurrent.futures.Executor, optional
        Where to solve; it is not shut down here. Default: a process pool of ``workers``
        processes, or inline in this process when ``workers == 1``.
    workers : int, optional
        Size of the default process pool (default ``os.cpu_count()``).
    progress : bool or None
        Progress bar on stderr: ``None`` only on a terminal.
    solve : callable, optional
        ``solve(problem, backend=, tol=, max_iter=) -> solution`` replacing
        :func:`frpqp.solve_problem` (must be picklable for a process pool).
    mirror : bool, default True
        Obtain an edge ``b -> a`` whose reverse ``a -> b`` is solved by time reversal,
        ``p(t) -> p(T - t)``, instead of a second SCP. Formations are at rest, so the
        reversed trajectory meets the boundary conditions of ``b -> a`` and keeps the
        same cost, separation, limits and regions; it is certified anew (continuous
        time, every pair) and solved by the SCP after all should that fail. Its
        ``solver_status`` says ``"time reversal of a->b"``. ``False``: every edge is solved.
    ellipsoid : sequence of D positive floats, optional
        Axis scales of the separation norm of every edge (see :func:`frpqp.solve`).
    obstacles : iterable of frpqp.Sphere, frpqp.Cylinder or dict, optional
        Keep-out zones in absolute coordinates (like ``regions``: shifted by ``center`` into each
        edge's frame), stored in the parameters as ``{"kind", "center", "radius"}`` objects.

    Returns
    -------
    Library
        Edges without a certified solution are in ``failures``, not ``entries``.
    """
    forms = _coerce_formations(formations)
    n, dim = next(iter(forms.values())).offsets.shape
    params = _params(T, eps, K, W, a_max, v_max, center, regions, backend, tol, max_iter, n, dim, ellipsoid, obstacles)
    todo = _edges(forms, pairs)
    lib = Library(forms, params, {}, {})
    old = None if store is None else store.load()
    if old is not None:
        _check_resumable(old, forms, params)
        lib = Library(forms, params, dict(old.entries), dict(old.failures))
    todo = [p for p in todo if p not in lib.entries and p not in lib.failures]
    mirrored = _mirrored(todo, set(lib.entries)) if mirror else []

    def task_of(a: str, b: str) -> dict[str, Any]:
        return {
            "from": a,
            "to": b,
            "initial": forms[a].offsets.tolist(),
            "final": forms[b].offsets.tolist(),
            "params": params,
        }

    fn = partial(_solve_edge, solve=solve)

    def record(result: Reconfiguration | tuple[str, str, str]) -> None:
        if isinstance(result, Reconfiguration):
            lib.entries[(result.start, result.goal)] = result
        else:
            a, b, why = result
            lib.failures[(a, b)] = why
        if store is not None:
            store.save(lib)

    with tqdm(total=len(todo), desc="library", disable=None if progress is None else not progress) as bar:
        tasks = [task_of(a, b) for a, b in todo if (a, b) not in mirrored]
        run_as_completed(fn, tasks, record, bar.update, executor, workers)
        for a, b in mirrored:
            forward = lib.entries.get((b, a))
            rec = None if forward is None else _mirror_edge(forward, params, forms[a].offsets, forms[b].offsets)
            record(rec if rec is not None else fn(task_of(a, b)))
            bar.update()
    if store is not None and not todo:
        store.save(lib)
    return _sorted(lib)


def _edges(forms: dict[str, Formation], pairs: Iterable[tuple[str, str]] | None) -> list[tuple[str, str]]:
    """The edges asked for (default every ordered pair), checked and without repeats."""
    if pairs is None:
        return [(a, b) for a in forms for b in forms if a != b]
    todo: list[tuple[str, str]] = []
    for a, b in pairs:
        for name in (a, b):
            if name not in forms:
                raise InputError(f"pairs: unknown formation {name!r}; known {list(forms)}")
        if a == b:
            raise InputError(f"pairs: an edge needs two different formations, got ({a!r}, {b!r})")
        if (a, b) not in todo:
            todo.append((a, b))
    return todo


def _mirrored(todo: list[tuple[str, str]], solved: set[tuple[str, str]]) -> list[tuple[str, str]]:
    """The edges of ``todo`` obtained by time reversal: those whose reverse is solved here or already."""
    out = []
    for a, b in todo:
        if (b, a) in solved:
            out.append((a, b))
        else:
            solved.add((a, b))
    return out


def _sorted(lib: Library) -> Library:
    order = {name: k for k, name in enumerate(lib.formations)}

    def key(p: tuple[str, str]) -> tuple[int, int]:
        return order[p[0]], order[p[1]]

    return Library(
        lib.formations,
        lib.params,
        {p: lib.entries[p] for p in sorted(lib.entries, key=key)},
        {p: lib.failures[p] for p in sorted(lib.failures, key=key)},
    )


def _check_resumable(old: Library, forms: dict[str, Formation], params: dict[str, Any]) -> None:
    for key, value in params.items():
        if json.dumps(old.params.get(key)) != json.dumps(value):
            raise LibraryError(
                f"params.{key}: the library file was built with {old.params.get(key)!r}, asked {value!r}; "
                "use another path or the same parameters to resume"
            )
    for name, f in forms.items():
        if name in old.formations and not np.array_equal(old.formations[name].offsets, f.offsets):
            raise LibraryError(f"formations.{name}: offsets differ from the library file's; cannot resume")
    extra = [name for name in old.formations if name not in forms]
    if extra:
        raise LibraryError(f"formations.{extra[0]}: in the library file but not asked for; cannot resume")
