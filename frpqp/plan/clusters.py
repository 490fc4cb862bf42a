"""Large groups whose straight paths nearly keep apart: solve only the vehicles that conflict.

With a good goal assignment (:mod:`frpqp.plan.assignment`) the unconstrained optimum of a large
group, every vehicle on its minimum-energy path, keeps most pairs far apart: at N = 4,096 on the
swarm protocol about 15 % of the vehicles meet another one, and the optimum of the whole problem
moves those and leaves the others on their paths (a vehicle without an active row keeps its
unconstrained optimum). Every per-iteration cost of the loop (culling, screening, rows, the QP
step, certificates) grows with the group, so the loop is run on the *sub-problem* of the vehicles
that come near another one (:data:`SEED` eps on the straight paths, with every vehicle they meet
there), the others kept on their paths:

1. seeds: the pairs the exact minima of the straight paths put within ``SEED * eps``;
2. the sub-problem of their vehicles (same T, eps, K, weights, ellipsoid) solved by the loop
   (``inner``, the attempts ``"auto"`` would make for it), its stopping tolerance scaled so that
   it stops where the whole problem's would (the cost of the others is a constant);
3. the whole group, sub-solution embedded, certified over every pair (:func:`certify`): that is
   the answer when it holds; otherwise the vehicles the moved ones now meet (within ``SEED * eps``)
   join, and the sub-problem is solved again, warm-started from the last answer.

The cost is that of the sub-problem plus the constant cost of the paths kept. Nothing is
returned uncertified: the last step is the full certificate.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np

from ..arrays import Array
from ..errors import InfeasibleError, SolverError
from ..problem import Configuration, Problem
from ..solution import Attempt, Iteration, Solution
from ..trajectory import Trajectory
from .certificate import certify, pair_minima, separation_series
from .culling import near_pairs_of
from .variables import Variables

__all__ = ["CLUSTER_MIN", "SEED", "HALO", "solve_clusters", "clustered"]

CLUSTER_MIN = 512
"""Vehicles from which ``method="auto"`` first solves only the conflicting ones."""

SEED = 1.0
"""Pairs closer than this many eps on the straight paths join the sub-problem."""

HALO = 1.05
"""... and the vehicles whose straight paths come this near (in eps) to one of theirs."""

_MAX_SHARE = 0.5  # more vehicles than this share in conflict: the whole problem is solved as it is
_ROUNDS = 4  # sub-problems solved at most (each adds the vehicles the moved ones met)
_MAX_TOL = 0.1  # the scaled tolerance at most

Inner = Callable[[Problem, Any], Solution]


def _restrict(problem: Problem, vehicles: Array) -> Problem:
    """The sub-problem of ``vehicles`` (sorted indices)."""
    ini, fin = problem.initial, problem.final
    return replace(
        problem,
        initial=Configuration(ini.p[vehicles], ini.v[vehicles], ini.a[vehicles]),
        final=Configuration(fin.p[vehicles], fin.v[vehicles], fin.a[vehicles]),
        W=problem.W[vehicles],
    )


def _meeting(series: Array, radius: float, among: Array | None = None) -> tuple[Array, Array]:
    """Pairs (P, 2) whose exact minimum distance is below ``radius``, and those distances (P,).

    With ``among`` (bool (N,)): only the pairs of one vehicle in it and one not.
    """
    pairs = near_pairs_of(series, radius)
    if among is not None:
        pairs = pairs[among[pairs[:, 0]] != among[pairs[:, 1]]]
    if not len(pairs):
        return pairs, np.empty(0)
    dist, _, _ = pair_minima(series, pairs)
    return pairs[dist < radius], dist[dist < radius]


def solve_clusters(problem: Problem, options: Any, inner: Inner) -> tuple[Solution | None, str]:
    """The certified answer from sub-problems of the conflicting vehicles, or None when that does not apply.

    Parameters
    ----------
    problem : Problem
    options : SCPOptions
        The solve's options; ``inner(sub_problem, options)`` solves a sub-problem.
    inner : callable
        The loop for one sub-problem (raises :class:`~frpqp.errors.InfeasibleError` when it fails).

    Returns
    -------
    solution : Solution or None
        Certified over every pair of the whole group; None when too many vehicles conflict (more
        than half), or with a warm start (``options.start``: its topology is the whole group's).
    note : str
        What was done (for the attempt's record).
    """
    n, eps = problem.n_vehicles, problem.eps
    if getattr(options, "start", None) is not None:
        return None, "a warm start: the whole group"
    var = Variables(problem)
    coef = var.coef(np.zeros(var.shape))
    straight = Trajectory(problem, coef)
    radius = SEED * eps
    pairs, dist = _meeting(separation_series(straight), HALO * eps)
    active = np.zeros(n, dtype=bool)
    active[pairs[dist < radius].ravel()] = True
    active[pairs[active[pairs[:, 0]] | active[pairs[:, 1]]].ravel()] = True  # the halo
    if not active.any():
        cert = certify(straight)
        if cert.holds:
            sol = Solution(problem=problem, coef=coef, certificate=cert, iterations=0, status="converged")
            return sol, "the straight paths certify"
        return None, "no pair conflicts, yet the straight paths do not certify"
    if active.sum() > _MAX_SHARE * n:
        return None, f"{int(active.sum())} of {n} vehicles conflict"
    cost_all = var.cost(np.zeros(var.shape))
    start: Array | None = None
    iterations = 0
    history: list[Any] = []
    notes: list[str] = []
    for _ in range(_ROUNDS):
        idx = np.flatnonzero(active)
        sub = _restrict(problem, idx)
        rest = cost_all - Variables(sub).cost(np.zeros((len(idx), *var.shape[1:])))
        tol = min(options.tol * cost_all / max(cost_all - rest, 1e-300), _MAX_TOL)
        callback = options.callback
        if callback is not None:
            callback = _embedded(problem, coef, idx, callback)
        sol = inner(sub, replace(options, solver=replace(options.solver, tol=tol), start=start, callback=callback))
        history += [_shifted(h, iterations, rest) for h in sol.history]
        iterations += sol.iterations
        how = sol.attempts[-1].method if sol.attempts else sol.backend
        notes.append(f"{len(idx)} vehicles, {sol.iterations} iterations: {how}")
        full = coef.copy()
        full[idx] = sol.coef
        traj = Trajectory(problem, full)
        cert = certify(traj)
        if cert.holds:
            out = Solution(
                problem=problem,
                coef=full,
                certificate=cert,
                iterations=iterations,
                history=history,
                status=sol.status,
                backend=sol.backend,
            )
            return out, "; ".join(notes)
        met, _ = _meeting(separation_series(traj), HALO * eps, active)
        if not len(met):
            break
        active[met.ravel()] = True
        start = full[np.flatnonzero(active)]
    c = cert
    raise InfeasibleError(
        f"the conflicting vehicles' sub-problems did not certify the group ({'; '.join(notes)}): pair {c.pair} "
        f"at {c.min_separation:.6g} < eps = {eps:g} at t = {c.time:.6g}",
        kind="separation",
        pair=c.pair,
        time=c.time,
        violation=eps - c.min_separation,
    )


def _shifted(h: Any, iterations: int, rest: float) -> Any:
    """A sub-problem's iteration as the whole group's: numbered after ``iterations``, ``rest`` added to its cost."""
    if isinstance(h, Iteration):
        return replace(h, iteration=h.iteration + iterations, cost=h.cost + rest)
    return {**h, "iteration": h["iteration"] + iterations, "cost": h["cost"] + rest}


def _embedded(problem: Problem, coef: Array, idx: Array, callback: Callable[[int, Trajectory], object]) -> Any:
    """The callback of a sub-problem's iterations, called with the whole group's trajectory."""

    def call(it: int, traj: Trajectory) -> object:
        full = coef.copy()
        full[idx] = traj.coef
        return callback(it, Trajectory(problem, full))

    return call


def clustered(
    problem: Problem, options: Any, reason: str, done: list[Attempt], run: Callable[..., Solution]
) -> tuple[Solution | None, InfeasibleError | SolverError | None]:
    """The clustered attempt of :func:`frpqp.plan.scp.run_scp` (``run``), recorded in ``done`` when it is made.

    Returns the certified answer, or None and the error it failed with (None: it does not apply).

    Parameters
    ----------
    problem : Problem
        The whole problem.
    options : SCPOptions
        The solve's options (the sub-problems' solves take them).
    reason : str
        Why the attempt runs, for its record.
    done : list of Attempt
        The solve's attempts so far; this one is appended.
    run : callable
        :func:`frpqp.plan.scp.run_scp`, which solves the sub-problems.
    """
    t0 = time.perf_counter()

    def record(outcome: str, note: str, iterations: int, backend: str) -> None:
        done.append(
            Attempt(
                method=f"clusters ({note})"[:200] if note else "clusters",
                backend=backend,
                reason=reason,
                seconds=time.perf_counter() - t0,
                iterations=iterations,
                outcome=outcome[:300],
            )
        )

    try:
        sol, note = solve_clusters(problem, options, lambda p, o: run(p, o, clusters=False))
    except (InfeasibleError, SolverError) as exc:
        kind = exc.kind if isinstance(exc, InfeasibleError) else "solver"
        record(f"{kind}: {exc}", "", 0, str(options.backend))
        return None, exc
    if sol is not None:
        record("certified", note, sol.iterations, sol.backend)
    return sol, None
