"""Formation graph: formations as nodes, feasible reconfigurations as weighted edges.

A command to a formation that is not adjacent to the current one is planned as the
cheapest path of reconfigurations (Dijkstra; formation sets are small, and a
hand-written search keeps zero-cost edges, which sparse-matrix graph routines would
read as missing).
"""

from __future__ import annotations

import heapq
from collections.abc import Callable
from typing import Any

import numpy as np

from ..errors import InputError, UnreachableError
from .library import Library, Reconfiguration

__all__ = ["UnreachableError", "FormationGraph"]


class FormationGraph:
    """Weighted directed graph of the certified reconfigurations of a library.

    Parameters
    ----------
    library : Library
        Edges are its entries whose certificate holds; infeasible edges are left out.
    weight : {"cost", "duration"} or callable
        Edge weight: the energy J, the duration T, or ``weight(reconfiguration) -> float``
        (e.g. the time-scaled duration ``T / time_scale(r, v_max, a_max)``), >= 0.
    """

    def __init__(self, library: Library, weight: str | Callable[[Reconfiguration], float] = "cost") -> None:
        if weight == "cost":
            fn: Callable[[Reconfiguration], float] = lambda r: r.cost  # noqa: E731
        elif weight == "duration":
            fn = lambda r: r.T  # noqa: E731
        elif callable(weight):
            fn = weight
        else:
            raise InputError(f"weight: expected 'cost', 'duration' or a callable, got {weight!r}")
        self.nodes: tuple[str, ...] = tuple(library.formations)
        self.edges: dict[tuple[str, str], float] = {}
        for pair, rec in library.entries.items():
            if not rec.certificate.holds:
                continue
            w = float(fn(rec))
            if not np.isfinite(w) or w < 0:
                raise InputError(f"weight: edge {pair[0]!r} -> {pair[1]!r} has weight {w}; expected finite and >= 0")
            self.edges[pair] = w
        self._out: dict[str, list[tuple[str, float]]] = {n: [] for n in self.nodes}
        for (a, b), w in self.edges.items():
            self._out[a].append((b, w))

    def neighbours(self, node: str) -> list[str]:
        """List the formations reachable from ``node`` in one reconfiguration.

        Parameters
        ----------
        node : str
            A formation's name.
        """
        self._check(node, "node")
        return [b for b, _ in self._out[node]]

    def _check(self, node: Any, name: str) -> None:
        if node not in self._out:
            raise InputError(f"{name}: unknown formation {node!r}; the graph has {list(self.nodes)}")

    def shortest_path(self, start: str, goal: str) -> tuple[list[str], float]:
        """Cheapest sequence of formations from ``start`` to ``goal`` and its total weight.

        Parameters
        ----------
        start, goal : str
            Formation names.

        Returns
        -------
        path : list of str
            ``[start, ..., goal]`` (just ``[start]`` when they are equal).
        weight : float

        Raises
        ------
        UnreachableError
            When no path exists; the message lists what can be reached.
        """
        self._check(start, "start")
        self._check(goal, "goal")
        dist = {start: 0.0}
        prev: dict[str, str] = {}
        order = {n: k for k, n in enumerate(self.nodes)}
        heap = [(0.0, order[start], start)]
        done: set[str] = set()
        while heap:
            d, _, u = heapq.heappop(heap)
            if u in done:
                continue
            done.add(u)
            if u == goal:
                break
            for v, w in self._out[u]:
                nd = d + w
                if nd < dist.get(v, np.inf):
                    dist[v] = nd
                    prev[v] = u
                    heapq.heappush(heap, (nd, order[v], v))
        if goal not in done:
            reach = sorted(done - {start}, key=order.__getitem__)
            raise UnreachableError(
                f"goal: no sequence of feasible reconfigurations leads from {start!r} to {goal!r}; "
                f"reachable from {start!r}: {reach}"
            )
        path = [goal]
        while path[-1] != start:
            path.append(prev[path[-1]])
        return path[::-1], dist[goal]

    def plan(self, start: str, commands: list[str]) -> list[str]:
        """Expand commanded formations into adjacent steps: the formations to take, in order.

        Parameters
        ----------
        start : str
            Current formation.
        commands : list of str
            Formations commanded in turn (each may be any reachable formation).

        Returns
        -------
        list of str
            Every formation visited after ``start``, each adjacent to the one before.
        """
        out: list[str] = []
        here = start
        for goal in commands:
            path, _ = self.shortest_path(here, goal)
            out.extend(path[1:])
            here = goal
        return out
