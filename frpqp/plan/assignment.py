"""Goal assignment: which vehicle flies to which final slot (minimum sum of squared distances).

Up to :data:`DENSE_MAX` vehicles the dense cost matrix goes to
``scipy.optimize.linear_sum_assignment``. Beyond, a dense matrix is 8 N^2 bytes (800 MB at
N = 10,000) and the dense solver takes seconds to minutes, so the assignment is solved on a
sparse candidate graph and *proven* optimal for the dense problem, or its gap bounded:

1. Candidates: each start's nearest goals and each goal's nearest starts after both clouds
   are centred and scaled to unit RMS radius (the assignment is the same for any translation of
   one cloud and any scaling of either: the cost differs by terms of one vehicle or one slot
   only), and the pairs of the two clouds sorted along their principal axis (a perfect matching,
   so one always exists).
2. The minimum-cost perfect matching of the candidate graph
   (``scipy.sparse.csgraph.min_weight_full_bipartite_matching``).
3. Its dual: slot potentials v from shortest paths in the residual graph (Bellman-Ford; the
   matching is optimal on the graph, so there is no negative cycle), vehicle potentials
   u_i = min over candidates of c_ij - v_j.
4. Pricing over *all* N^2 pairs without forming them: min_j (c_ij - v_j) is a nearest-neighbour
   query in R^(D+1), ``||(s_i, 0) - (g_j, sqrt(K - v_j))||^2 - K`` with K >= max v (one k-d tree).
   A pair of negative reduced cost joins the candidates and the matching is solved again
   (column generation); when none is left the dual is feasible for the dense problem and the
   matching is optimal.

Whatever round it stops at, ``sum_i min(u_i, min_j (c_ij - v_j)) + sum_j v_j`` is a feasible dual
of the dense problem, a lower bound on its optimum: :class:`Assignment` carries it.

Clouds of different shapes (a sphere to a grid) leave part of one cloud no one's near neighbour
in the other (the candidate graph's coverage, :data:`_COVERED`), or most vehicles with a pair of
negative reduced cost after the first round (:data:`_FAR`): the rounds would not close (or the
first sparse matching alone is slow). Those, and whatever :data:`_ROUNDS` rounds leave
open, are solved coarse to fine (:func:`frpqp.plan.assignment_multiscale.multiscale_assignment`:
groups of neighbours, a primal-dual matching on sparse candidates at each scale, pricing over all
pairs), which stops with no pair priced below its tolerance: a relative gap of order 1e-9 or less,
bounded by its own dual in every case.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

from ..arrays import Array
from ..problem import Configuration, Problem
from .assignment_multiscale import multiscale_assignment, pair_costs, slot_potentials, unique_pairs

__all__ = ["Assignment", "assign_goals", "optimal_assignment", "DENSE_MAX"]

Index = NDArray[np.intp]

DENSE_MAX = 1024
"""Largest N solved with the dense ``linear_sum_assignment`` straight away."""

_NEIGHBOURS = 6
_ROUNDS = 4  # sparse rounds; what they leave open is solved coarse to fine (the rho = 5 protocol closes in 3-4)
_PRICED = 4  # pairs of least reduced cost added per vehicle that has a negative one
_NEAR_DUAL = (
    0.1  # the next matching reduces the costs by the potentials when at most this share of vehicles priced below
)
_FAR = 0.5  # more vehicles than this share priced below after the first round: the rounds will not close
# Candidate graphs whose coverage (the least share of one cloud's points that are some point's near
# neighbour in the other) is below this are solved coarse to fine at once: normalised clouds of
# different shapes (the show shapes in turn: well below it; the rho = 5 protocol: near 1), whose
# sparse rounds do not close, or whose first sparse matching alone is slow.
_COVERED = 0.9


@dataclass(frozen=True)
class Assignment:
    """A goal assignment and what is proven about it.

    Attributes
    ----------
    permutation : ndarray of int, shape (N,)
        Vehicle i goes to goal ``permutation[i]``.
    cost : float
        Its sum of squared start-goal distances.
    lower_bound : float
        A lower bound on the optimum (a feasible dual of the dense problem); ``cost`` for the
        dense solver.
    method : str
        ``"dense"``, ``"sparse"`` or ``"multiscale"``.
    rounds : int
        Matchings solved (sparse and multiscale, at the finest scale; each round adds the pairs of
        negative reduced cost).
    candidates : int
        Pairs in the final candidate graph (N^2 for dense).
    """

    permutation: NDArray[np.intp]
    cost: float
    lower_bound: float
    method: str
    rounds: int = 1
    candidates: int = 0

    @property
    def gap(self) -> float:
        """Relative bound on the distance to the optimum: (cost - lower_bound) / cost, 0 when proven optimal."""
        return max(0.0, (self.cost - self.lower_bound) / self.cost) if self.cost > 0 else 0.0


def _normalised(p: Array) -> Array:
    c = p - p.mean(axis=0)
    rms = float(np.sqrt(np.mean(np.sum(c * c, axis=1))))
    return c / rms if rms > 0 else c


def _candidate_graph(start: Array, goal: Array) -> tuple[Index, Index, float]:
    """Candidate pairs (rows, cols) and their coverage: the least share of goals, or of starts, a point names."""
    from scipy.spatial import cKDTree

    n = len(start)
    k = min(_NEIGHBOURS, n)
    ns, ng = _normalised(start), _normalised(goal)
    _, near_goal = cKDTree(ng).query(ns, k=k)
    _, near_start = cKDTree(ns).query(ng, k=k)
    cover = min(np.unique(near_goal).size, np.unique(near_start).size) / n
    rows = [np.repeat(np.arange(n), k), near_start.reshape(-1)]
    cols = [near_goal.reshape(-1), np.repeat(np.arange(n), k)]
    # the two clouds sorted along their principal axis: a perfect matching of the candidates
    both = np.concatenate([ns, ng])
    axis = np.linalg.svd(both - both.mean(axis=0), full_matrices=False)[2][0]
    rows.append(np.argsort(ns @ axis, kind="stable"))
    cols.append(np.argsort(ng @ axis, kind="stable"))
    return np.concatenate(rows), np.concatenate(cols), cover


def _match(n: int, rows: Index, cols: Index, cost: Array, v: Array | None = None) -> Index:
    """The minimum-cost perfect matching of the candidate graph (vehicle i to slot perm[i]).

    With slot potentials ``v`` (of an earlier round, nearly a dual), the costs are reduced first,
    ``c_ij - v_j - u_i`` with ``u_i`` the least ``c_ij - v_j`` of row i: every perfect matching's
    cost changes by the same constant, so the optimal matchings are the same, and a matcher that
    starts from the zeros of the reduced costs has little left to do (benchmarks/notes/shows.md).
    """
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import min_weight_full_bipartite_matching

    if v is not None:
        cost = cost - v[cols]
        u = np.full(n, np.inf)
        np.minimum.at(u, rows, cost)
        cost = cost - u[rows]
    # explicit zeros would vanish from the sparse matrix: a cost of 0 is stored as the tiniest float
    graph = csr_matrix((np.maximum(cost, np.finfo(float).tiny), (rows, cols)), shape=(n, n))
    r, c = min_weight_full_bipartite_matching(graph)
    perm = np.empty(n, dtype=np.intp)
    perm[r] = c
    return perm


def _price(start: Array, goal: Array, v: Array) -> tuple[Array, NDArray[np.intp]]:
    """The least values of |s_i - g_j|^2 - v_j over j, ascending, and their j (N, 4): one k-d tree in R^(D+1)."""
    from scipy.spatial import cKDTree

    big = float(np.max(v)) + 1.0
    lifted = np.concatenate([goal, np.sqrt(big - v)[:, None]], axis=1)
    query = np.concatenate([start, np.zeros((len(start), 1))], axis=1)
    _, j = cKDTree(lifted).query(query, k=_PRICED)
    j = np.asarray(j, dtype=np.intp).reshape(len(start), -1)
    d = start[:, None, :] - goal[j]
    return np.einsum("ikj,ikj->ik", d, d) - v[j], j


def optimal_assignment(start: Array, goal: Array) -> Assignment:
    """The assignment of goals to starts of least sum of squared distances, with a bound on its gap.

    Parameters
    ----------
    start, goal : ndarray, shape (N, D)

    Returns
    -------
    Assignment
        Dense (N <= :data:`DENSE_MAX`): exact. Sparse: exact (no pair of negative reduced cost is
        left). Multiscale (shapes apart, or what the sparse rounds leave open): within ``gap`` of
        the optimum, ``2 N tau`` when it stops with nothing priced below its tolerance ``tau``
        (:mod:`~frpqp.plan.assignment_multiscale`). ``lower_bound`` is at most the optimum in every
        case.
    """
    start = np.asarray(start, dtype=float)
    goal = np.asarray(goal, dtype=float)
    n = len(start)
    if n <= DENSE_MAX:
        return _dense(start, goal)
    rows, cols, cover = _candidate_graph(start, goal)
    if cover < _COVERED:
        return _multiscale(start, goal)  # shapes apart: the rounds would not close (or match slowly)
    rows, cols = unique_pairs(rows, cols, n)
    v: Array | None = None
    near = False  # the last round's potentials are nearly a dual of the dense problem
    for k in range(1, _ROUNDS + 1):
        cost = pair_costs(start, goal, rows, cols)
        perm = _match(n, rows, cols, cost, v if near else None)
        total = float(np.sum((start - goal[perm]) ** 2))
        v = slot_potentials(n, perm, rows, cols, cost)
        u = np.full(n, np.inf)
        np.minimum.at(u, rows, cost - v[cols])
        priced, best = _price(start, goal, v)
        # reduced costs below rounding: the dual is feasible, the matching optimal
        violated = priced < (u - 1e-12 * (1.0 + np.abs(u)))[:, None]
        if not np.any(violated):
            lower = float(np.sum(np.minimum(u, priced[:, 0])) + np.sum(v))
            return Assignment(perm, total, max(lower, total * (1.0 - 1e-12)), "sparse", k, int(rows.size))
        # Potentials that most pairs keep start the next matching; far from a dual they slow the
        # matcher down by orders of magnitude (measured on shapes apart, where every vehicle has a
        # pair of negative reduced cost), and it starts afresh.
        below = int(np.count_nonzero(violated.any(axis=1)))
        if below > _FAR * n:
            break  # shapes apart: coarse to fine, now
        near = below <= _NEAR_DUAL * n
        new_rows = np.broadcast_to(np.arange(n)[:, None], violated.shape)[violated]
        rows, cols = unique_pairs(np.concatenate([rows, new_rows]), np.concatenate([cols, best[violated]]), n)
    return _multiscale(start, goal)


def _multiscale(start: Array, goal: Array) -> Assignment:
    perm, lower, rounds, pairs = multiscale_assignment(start, goal)
    total = float(np.sum((start - goal[perm]) ** 2))
    return Assignment(perm, total, min(lower, total), "multiscale", rounds, pairs)


def _dense(start: Array, goal: Array) -> Assignment:
    n = len(start)
    cost = np.sum((start[:, None, :] - goal[None, :, :]) ** 2, axis=-1)
    _, perm = linear_sum_assignment(cost)
    total = float(cost[np.arange(n), perm].sum())
    return Assignment(np.asarray(perm, dtype=np.intp), total, total, "dense", 1, n * n)


def assign_goals(problem: Problem) -> tuple[Problem, np.ndarray]:
    """Reassign final slots to minimise the sum of squared start-goal distances (:func:`optimal_assignment`).

    Parameters
    ----------
    problem : Problem
        Its final configuration's slots are reassigned (velocities and accelerations with them).

    Returns
    -------
    problem : Problem
        The same problem with the final configuration permuted.
    permutation : ndarray of int, shape (N,)
        Vehicle i goes to slot ``permutation[i]`` of the original final configuration.
    """
    perm = optimal_assignment(problem.initial.p, problem.final.p).permutation
    fin = problem.final
    final = Configuration(fin.p[perm], fin.v[perm], fin.a[perm])
    return replace(problem, final=final), perm
