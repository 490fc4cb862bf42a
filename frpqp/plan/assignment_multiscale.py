"""Multiscale goal assignment: coarse to fine, a primal-dual matching on sparse candidates at each scale.

For clouds of different shapes (a sphere to a grid) the nearest-neighbour candidates of
:mod:`frpqp.plan.assignment` miss most of the optimal pairs. Here both clouds are cut into groups
of :data:`_GROUP` neighbours (median splits), recursively, down to :data:`_COARSE_MIN` points,
where the problem of the centroids is solved densely (an exact dual). Going one scale finer:

1. Slot potentials ``v_j = min_I |C_I - g_j|^2 - u_I`` (the c-transform of the coarser vehicle
   potentials, over the coarser candidate pairs).
2. Candidates: every pair of members of a coarser candidate pair, pruned per vehicle to the
   :data:`_KEEP` of least reduced cost ``c_ij - v_j`` within :data:`_WITHIN` squared spacings of
   the least; plus a perfect matching (the k-th member of a group with the k-th of its match).
3. A primal-dual matching on them (the Hungarian method with many augmentations per phase):
   vehicle potentials u_i = min_j (c_ij - v_j); a maximum matching of the tight pairs
   (reduced cost ``c_ij - u_i - v_j <= tau``, scipy's Hopcroft-Karp); if vehicles are left, the
   shortest distances from them in the residual graph (scipy's Dijkstra, one call from all of
   them) raise the potentials (``u_i += D - min(d_i, D)``, ``v_j -= D - min(d_j, D)``, D the
   farthest reachable free slot), which keeps every reduced cost >= 0 and the matched pairs
   tight and makes a shortest path to every reachable free slot tight; repeat.
4. Pricing over *all* N^2 pairs in dense blocks (a matrix product per block, never all at once):
   a vehicle with a pair of reduced cost below ``-tau`` gets its :data:`_PRICED` best pairs, and
   3-4 are repeated, at most :data:`_ROUNDS` times.

**Guarantee.** Whatever round it stops at, ``(min_j (c_ij - v_j), v)`` is a feasible dual of the
dense problem, so ``lower_bound = sum_i min_j (c_ij - v_j) + sum_j v_j`` (less a bound on the
rounding of the blocked products) is at most the optimum, and ``cost - lower_bound`` bounds the
distance to it. When pricing finds nothing below ``-tau`` every matched pair is within ``tau``
of tight and every vehicle within ``tau`` of its least reduced cost, so the gap is at most
``2 N tau`` with ``tau`` :data:`_TIGHT` times the mean candidate cost (relative to the cost: 2e-9
times the mean candidate cost over the mean matched one; the gaps measured on the show shapes are
in benchmarks/notes/shows.md).
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra, maximum_bipartite_matching

from ..arrays import Array

__all__ = ["multiscale_assignment"]

Index = NDArray[np.intp]

_GROUP = 4  # points per group of the coarser problem
_COARSE_MIN = 256  # problems up to this size are solved densely from plain costs (an exact dual)
_KEEP = 24  # candidates kept per vehicle at a finer scale (least reduced costs)
_KEEP_MIN = 4  # ... at least this many
_WITHIN = 8.0  # ... and beyond _KEEP_MIN only those within this many squared spacings of the least
_TIGHT = 1e-9  # a pair is tight when its reduced cost is at most this times the mean candidate cost
_PRICED = 4  # pairs added per vehicle that prices one below its potential
_ROUNDS = 8  # matchings and pricings at one scale
_BLOCK = 128  # rows per block of the dense pricing
_RELAXATIONS = 400  # synchronous relaxations of the slot potentials before Bellman-Ford
_TINY = np.finfo(float).tiny  # an edge of weight 0 is stored as this (explicit zeros vanish from sparse graphs)


def multiscale_assignment(start: Array, goal: Array) -> tuple[Index, float, int, int]:
    """The assignment of least sum of squared distances, coarse to fine, with a dual lower bound.

    Parameters
    ----------
    start, goal : ndarray, shape (N, D)

    Returns
    -------
    permutation : ndarray of int, shape (N,)
        Vehicle i goes to goal ``permutation[i]``.
    lower_bound : float
        A feasible dual's value of the dense problem: at most the optimum.
    rounds : int
        Matchings (each followed by pricing over all pairs) at the finest scale.
    candidates : int
        Pairs in the finest candidate graph.
    """
    start = np.asarray(start, dtype=float)
    goal = np.asarray(goal, dtype=float)
    centre = np.concatenate([start, goal]).mean(axis=0)  # smaller coordinates: less rounding in the blocks
    level = _solve(start - centre, goal - centre)
    return level.perm, level.lower_bound, level.rounds, int(level.rows.size)


class _Level:
    """One scale's answer: matching, potentials, candidate pairs (rows sorted), its bound and rounds."""

    def __init__(self, perm: Index, u: Array, v: Array, rows: Index, cols: Index, lower_bound: float, rounds: int):
        self.perm, self.u, self.v, self.rows, self.cols = perm, u, v, rows, cols
        self.lower_bound, self.rounds = lower_bound, rounds


def _solve(start: Array, goal: Array) -> _Level:
    n = len(start)
    spacing2 = _spacing2(goal)
    if n <= _COARSE_MIN:
        return _dense_level(start, goal, spacing2)
    ms, cs = _groups(start, _GROUP)
    mg, cg = _groups(goal, _GROUP)
    coarse = _solve(cs, cg)
    v = _c_transform(goal, cs, coarse, mg)
    rows, cols = _refined(start, goal, v, coarse, ms, mg, spacing2)
    return _priced(start, goal, rows, cols, v)


def _spacing2(p: Array) -> float:
    """Mean squared distance of a point to its nearest neighbour (the scale of reduced costs at this level)."""
    from scipy.spatial import cKDTree

    if len(p) < 2:
        return 1.0
    d, _ = cKDTree(p).query(p, k=2)
    s2 = float(np.mean(d[:, 1] ** 2))
    return s2 if s2 > 0 else 1.0


def _dense_level(start: Array, goal: Array, spacing2: float) -> _Level:
    n = len(start)
    cost = np.sum((start[:, None, :] - goal[None, :, :]) ** 2, axis=-1)
    u, v, perm = _dense_duals(cost)
    slack = cost - u[:, None] - v[None, :]
    order = np.argsort(slack, axis=1, kind="stable")[:, :_KEEP]
    kept = np.take_along_axis(slack, order, axis=1)
    keep = (np.arange(order.shape[1]) < _KEEP_MIN)[None, :] | (kept <= _WITHIN * spacing2)
    rows = np.broadcast_to(np.arange(n)[:, None], order.shape)[keep]
    rows, cols = unique_pairs(np.concatenate([rows, np.arange(n)]), np.concatenate([order[keep], perm]), n)
    total = float(cost[np.arange(n), perm].sum())
    return _Level(perm, u, v, rows, cols, total, 1)


def _dense_duals(cost: Array) -> tuple[Array, Array, Index]:
    """An optimal dual (u, v) and matching of a small dense assignment (:func:`slot_potentials` on every pair)."""
    n = len(cost)
    _, perm = linear_sum_assignment(cost)
    perm = np.asarray(perm, dtype=np.intp)
    rows, cols = np.divmod(np.arange(n * n, dtype=np.intp), n)
    v = slot_potentials(n, perm, rows, cols, cost.ravel())
    return cost[np.arange(n), perm] - v[perm], v, perm


def _groups(p: Array, size: int) -> tuple[Index, Array]:
    """``p`` cut into groups of ``size`` neighbours by median splits, longest axis first, all splits of a depth at once.

    Returns the members (groups, size), padded with -1 (one group may be smaller), and the centroids.
    """
    n = len(p)
    order = np.arange(n)
    heads = np.zeros(1, dtype=np.intp)
    while True:
        lens = np.diff(np.append(heads, n))
        split = lens > size
        if not split.any():
            break
        q = p[order]
        seg = np.repeat(np.arange(heads.size), lens)
        extent = np.maximum.reduceat(q, heads, axis=0) - np.minimum.reduceat(q, heads, axis=0)
        along = q[np.arange(n), np.argmax(extent, axis=1)[seg]]
        order = order[np.lexsort((np.where(split[seg], along, 0.0), seg))]
        half = np.maximum((lens // size // 2) * size, size)
        heads = np.sort(np.concatenate([heads, (heads + half)[split]]))
    lens = np.diff(np.append(heads, n))
    members = np.full((heads.size, size), -1, dtype=np.intp)
    members[np.repeat(np.arange(heads.size), lens), np.arange(n) - np.repeat(heads, lens)] = order
    centroids = np.add.reduceat(p[order], heads, axis=0) / lens[:, None]
    return members, centroids


def unique_pairs(rows: Index, cols: Index, n: int) -> tuple[Index, Index]:
    """The distinct pairs (i, j) of an n x n assignment, sorted by row then column."""
    key = np.sort(rows.astype(np.int64) * n + cols)
    key = key[np.concatenate([[True], key[1:] != key[:-1]])]
    return key // n, key % n


def pair_costs(start: Array, goal: Array, rows: Index, cols: Index) -> Array:
    """|s_i - g_j|^2 of the pairs (rows[k], cols[k])."""
    d = start[rows] - goal[cols]
    return np.asarray(np.einsum("ij,ij->i", d, d))


def slot_potentials(n: int, perm: Index, rows: Index, cols: Index, cost: Array) -> Array:
    """Potentials v (n,) of the slots: shortest paths in the residual graph of the matching.

    Residual edges: start i -> slot j (cost c_ij) for each unmatched candidate, slot perm[i] ->
    start i (cost -c_i,perm[i]) for each matched one; every node starts at distance 0 (a virtual
    source). Synchronous relaxations over all edges at once while they settle quickly (local
    instances), else scipy's Bellman-Ford; an optimal matching leaves no negative cycle.
    """
    is_matched = perm[rows] == cols
    r, c, w = rows[~is_matched], cols[~is_matched], cost[~is_matched]
    match_cost = np.zeros(n)
    match_cost[rows[is_matched]] = cost[is_matched]
    d_start, d_slot = np.zeros(n), np.zeros(n)
    order = np.argsort(c, kind="stable")  # edges by slot: one segment minimum per slot (reduceat, not minimum.at)
    r, c, w = r[order], c[order], w[order]
    heads = np.flatnonzero(np.r_[True, c[1:] != c[:-1]]) if c.size else np.empty(0, dtype=np.intp)
    slots = c[heads]
    for _ in range(_RELAXATIONS):
        new_start = np.minimum(d_start, d_slot[perm] - match_cost)
        new_slot = d_slot.copy()
        if heads.size:
            new_slot[slots] = np.minimum(new_slot[slots], np.minimum.reduceat(new_start[r] + w, heads))
        if np.array_equal(new_start, d_start) and np.array_equal(new_slot, d_slot):
            return d_slot
        d_start, d_slot = new_start, new_slot
    from scipy.sparse.csgraph import bellman_ford

    # nodes: starts 0..n-1, slots n..2n-1, the source 2n
    src = np.concatenate([r, n + perm, np.full(2 * n, 2 * n)])
    dst = np.concatenate([n + c, np.arange(n), np.arange(2 * n)])
    wt = np.concatenate([w, -match_cost, np.zeros(2 * n)])
    graph = csr_matrix((np.where(wt == 0.0, _TINY, wt), (src, dst)), shape=(2 * n + 1, 2 * n + 1))
    return np.asarray(bellman_ford(graph, directed=True, indices=2 * n)[n : 2 * n])


def _c_transform(goal: Array, cs: Array, coarse: _Level, mg: Index) -> Array:
    """v_j = min over the coarser candidate pairs (I, J(j)) of |C_I - g_j|^2 - u_I."""
    j = mg[coarse.cols]  # (P, size): the members of each pair's coarse slot
    i = np.broadcast_to(coarse.rows[:, None], j.shape)
    ok = j >= 0
    i, j = i[ok], j[ok]
    d = cs[i] - goal[j]
    v = np.full(len(goal), np.inf)
    np.minimum.at(v, j, np.einsum("ij,ij->i", d, d) - coarse.u[i])
    return v


def _refined(
    start: Array, goal: Array, v: Array, coarse: _Level, ms: Index, mg: Index, spacing2: float
) -> tuple[Index, Index]:
    """Candidates at this scale: members of the coarser candidate pairs, pruned by reduced cost; a perfect matching."""
    n, n_c = len(start), len(ms)
    deg = np.bincount(coarse.rows, minlength=n_c)
    heads = np.concatenate([[0], np.cumsum(deg)[:-1]])
    slot = np.full((n_c, int(deg.max())), -1, dtype=np.intp)
    slot[coarse.rows, np.arange(coarse.rows.size) - heads[coarse.rows]] = coarse.cols
    cand = np.where(slot[:, :, None] >= 0, mg[np.maximum(slot, 0)], -1).reshape(n_c, -1)  # (groups, W)
    valid = cand >= 0
    gc = goal[np.maximum(cand, 0)]  # (groups, W, D)
    red = (
        np.einsum("gmd,gwd->gmw", start[np.maximum(ms, 0)], -2.0 * gc)
        + (np.einsum("gwd,gwd->gw", gc, gc) - v[np.maximum(cand, 0)])[:, None, :]
    )  # reduced cost less |s_i|^2, which does not change the order in a row
    red = np.where(valid[:, None, :], red, np.inf)
    keep = min(_KEEP, red.shape[2])
    part = np.argpartition(red, keep - 1, axis=2)[:, :, :keep] if keep < red.shape[2] else np.argsort(red, axis=2)
    best = np.take_along_axis(red, part, axis=2)
    order = np.argsort(best, axis=2, kind="stable")
    part, best = np.take_along_axis(part, order, axis=2), np.take_along_axis(best, order, axis=2)
    rank = np.arange(part.shape[2])[None, None, :]
    ok = np.isfinite(best) & ((rank < _KEEP_MIN) | (best <= best[:, :, :1] + _WITHIN * spacing2))
    ok &= (ms >= 0)[:, :, None]
    rows = np.broadcast_to(ms[:, :, None], part.shape)[ok]
    cols = np.take_along_axis(np.broadcast_to(cand[:, None, :], red.shape), part, axis=2)[ok]
    # a perfect matching: the k-th member of group I with the k-th of its match, the leftovers in order
    a, b = ms, mg[coarse.perm]
    both = (a >= 0) & (b >= 0)
    pr = np.concatenate([a[both], a[(a >= 0) & (b < 0)]])
    pc = np.concatenate([b[both], b[(b >= 0) & (a < 0)]])
    return unique_pairs(np.concatenate([rows, pr]), np.concatenate([cols, pc]), n)


def _priced(start: Array, goal: Array, rows: Index, cols: Index, v: Array) -> _Level:
    """Primal-dual matchings on the candidates, each followed by pricing over all pairs, until none prices below."""
    n = len(start)
    lower, rounds = -np.inf, 0
    tau = 0.0
    perm = np.arange(n)
    u = np.zeros(n)
    for rounds in range(1, _ROUNDS + 1):
        cost = pair_costs(start, goal, rows, cols)
        if rounds == 1:
            tau = _TIGHT * float(np.mean(cost))
        perm, u, v = _primal_dual(n, rows, cols, cost, v, tau)
        least, best = _least_reduced(start, goal, v)
        lower = max(lower, _bound(start, goal, v, least))
        below = np.flatnonzero(least < u - tau)
        if below.size == 0:
            break
        extra = _best_columns(start[below], goal, v, min(_PRICED, n))
        rows, cols = unique_pairs(
            np.concatenate([rows, np.repeat(below, extra.shape[1]), below]),
            np.concatenate([cols, extra.reshape(-1), best[below]]),
            n,
        )
    total = float(np.sum((start - goal[perm]) ** 2))
    return _Level(perm, np.minimum(u, least), v, rows, cols, min(lower, total), rounds)


def _primal_dual(n: int, rows: Index, cols: Index, cost: Array, v: Array, tau: float) -> tuple[Index, Array, Array]:
    """A perfect matching of the candidates whose pairs are all within ``tau`` of tight, and its potentials."""
    v = v.copy()
    heads = np.flatnonzero(np.concatenate([[True], rows[1:] != rows[:-1]]))
    u = np.minimum.reduceat(cost - v[cols], heads)  # every vehicle has candidates: rows has each of 0..n-1
    while True:
        slack = cost - u[rows] - v[cols]
        tight = slack <= tau
        graph = csr_matrix(
            (np.ones(int(np.count_nonzero(tight))), cols[tight], _pointers(rows[tight], n)), shape=(n, n)
        )
        match = np.asarray(maximum_bipartite_matching(graph, perm_type="column"), dtype=np.intp)
        free = np.flatnonzero(match < 0)
        if free.size == 0:
            return match, u, v
        # residual graph: vehicle i -> slot n + j along an unmatched candidate (its slack), slot -> its vehicle (0)
        matched = match[rows] == cols
        owner = np.full(n, -1, dtype=np.intp)
        owner[match[match >= 0]] = np.flatnonzero(match >= 0)
        taken = owner >= 0
        edges = rows.size - int(np.count_nonzero(matched))
        pointers = np.concatenate([_pointers(rows[~matched], n), edges + np.cumsum(taken)])
        indices = np.concatenate([n + cols[~matched], owner[taken]])
        weights = np.concatenate([np.maximum(slack[~matched], 0.0), np.zeros(int(np.count_nonzero(taken)))]) + _TINY
        residual = csr_matrix((weights, indices, pointers), shape=(2 * n, 2 * n))
        dist = np.asarray(dijkstra(residual, directed=True, indices=free, min_only=True))
        reach = dist[n:][~taken]
        reach = reach[np.isfinite(reach)]
        if reach.size == 0:  # pragma: no cover - the candidates hold a perfect matching
            raise RuntimeError("assignment: the candidate graph has no perfect matching")
        far = float(reach.max())
        clipped = np.minimum(dist, far)
        u += far - clipped[:n]
        v -= far - clipped[n:]


def _pointers(sorted_rows: Index, n: int) -> Index:
    return np.concatenate([[0], np.cumsum(np.bincount(sorted_rows, minlength=n))])


def _reduced_blocks(start: Array, goal: Array, v: Array) -> Iterator[tuple[slice, Array]]:
    """(rows, |s_i - g_j|^2 - v_j - |s_i|^2 for those rows and all j), in dense blocks of rows: one product each."""
    w = np.einsum("ij,ij->i", goal, goal) - v
    gt = -2.0 * np.ascontiguousarray(goal.T)
    for b in range(0, len(start), _BLOCK):
        m = start[b : b + _BLOCK] @ gt
        m += w[None, :]
        yield slice(b, b + _BLOCK), m


def _least_reduced(start: Array, goal: Array, v: Array) -> tuple[Array, Index]:
    """min_j (|s_i - g_j|^2 - v_j) over all j and its j."""
    ss = np.einsum("ij,ij->i", start, start)
    least, best = np.empty(len(start)), np.empty(len(start), dtype=np.intp)
    for rows, m in _reduced_blocks(start, goal, v):
        j = np.argmin(m, axis=1)
        best[rows] = j
        least[rows] = m[np.arange(len(j)), j] + ss[rows]
    return least, best


def _bound(start: Array, goal: Array, v: Array, least: Array) -> float:
    """Sum of least plus sum of v, less a bound on the rounding of the blocked products (a few ulps of each term)."""
    scale = float(np.max(np.sum(start**2, axis=1)) + np.max(np.sum(goal**2, axis=1)) + np.max(np.abs(v)))
    scale += 2.0 * float(np.sqrt(np.max(np.sum(start**2, axis=1)) * np.max(np.sum(goal**2, axis=1))))
    return float(np.sum(least) + np.sum(v)) - len(start) * 16.0 * np.finfo(float).eps * scale


def _best_columns(start: Array, goal: Array, v: Array, k: int) -> Index:
    """The k columns of least |s_i - g_j|^2 - v_j for each row of ``start`` (a few rows: dense)."""
    out = np.empty((len(start), k), dtype=np.intp)
    for rows, m in _reduced_blocks(start, goal, v):  # |s_i|^2 is the same for a whole row
        out[rows] = np.argpartition(m, k - 1, axis=1)[:, :k] if k < m.shape[1] else np.argsort(m, axis=1)
    return out
