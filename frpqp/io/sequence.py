"""Whole sequences of a reconfiguration library as one trajectory per vehicle, with hovering holds."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError
from ..hybrid.graph import FormationGraph, UnreachableError
from ..numbers import positive_scalar
from .pieces import (
    _MAX_FLIGHT,
    _REST_TOL,
    _TIME_QUANTUM,
    DEGREE,
    MAX_PIECES,
    MIN_PIECES,
    Array,
    CrazyswarmPieces,
    CrazyswarmSegment,
    ExportError,
    _fit_segment,
    _frame,
    _vector,
    _with_yaw,
    flown_tau,
)

__all__ = ["crazyswarm_sequence_pieces", "sequence_edges", "flown_center"]


def sequence_edges(library: Any, sequence: Sequence[str]) -> list[tuple[str, str]]:
    """The edges to fly for ``sequence``: direct certified edges, else the graph's cheapest path.

    The one reading of a sequence of formation names (the exports and the viewer share it).

    Parameters
    ----------
    library : Library
        The library flown.
    sequence : sequence of str
        Formation names, in flight order.
    """
    if isinstance(sequence, str) or not isinstance(sequence, Sequence):
        raise InputError(f"sequence: expected a list of formation names, got {sequence!r}")
    names = list(sequence)
    known = list(library.formations)
    for k, name in enumerate(names):
        if name not in library.formations:
            raise InputError(f"sequence[{k}]: unknown formation {name!r}; the library has {known}")
    if len(names) < 2:
        raise InputError(f"sequence: expected at least two formations (a start and a goal), got {names}")
    for k in range(1, len(names)):
        if names[k] == names[k - 1]:
            raise InputError(
                f"sequence[{k}]: {names[k]!r} repeats the formation before it; "
                "give each step once (hold sets the hovering time between steps)"
            )
    graph: FormationGraph | None = None
    edges: list[tuple[str, str]] = []
    for a, b in zip(names[:-1], names[1:], strict=True):
        rec = library.entries.get((a, b))
        if rec is not None and rec.certificate.holds:
            edges.append((a, b))
            continue
        graph = FormationGraph(library) if graph is None else graph
        try:
            path, _ = graph.shortest_path(a, b)
        except UnreachableError as exc:
            raise InputError(f"sequence: {a!r} -> {b!r} is not an edge of the library and {exc}") from None
        edges.extend(zip(path[:-1], path[1:], strict=True))
    return edges


def flown_center(library: Any, center: ArrayLike | None, dim: int) -> Array:
    """The group center a sequence is flown around: ``center``, else the library's.

    The library's obstacles are absolute, certified around the library's center: a flight around
    another center would move the vehicles relative to them while the exports still claimed the
    certified clearance, so that is refused. (Regions are not claimed by the exports: a lab flight
    around another center, e.g. the origin at a smaller scale, stays possible.)

    Parameters
    ----------
    library : Library
        The library flown.
    center : array_like, shape (D,), optional
        The center asked for (None: the library's).
    dim : int
        The library's dimension D.
    """
    own = library.params.get("center")
    c = _vector(own if center is None else center, dim, "center")
    base = np.zeros(dim) if own is None else np.asarray(own, dtype=float)
    if library.params.get("obstacles") and not np.allclose(
        c, base, rtol=0.0, atol=1e-9 * (1.0 + float(np.max(np.abs(base))))
    ):
        raise InputError(
            f"center: the library's obstacles are absolute, certified around center {base.tolist()}; "
            f"flying it around {c.tolist()} would move the vehicles relative to them: build the library at that "
            "center (or give no --center)"
        )
    return c


def crazyswarm_sequence_pieces(
    library: Any,
    sequence: Sequence[str],
    *,
    hold: float = 2.0,
    tau: float = 1.0,
    tol: float = 1e-3,
    center: ArrayLike | None = None,
    altitude: float | None = None,
    scale: float = 1.0,
    offset: ArrayLike | None = None,
) -> tuple[CrazyswarmPieces, list[str]]:
    """Pieces of every vehicle for a whole sequence of formations of a library.

    Parameters
    ----------
    library : Library
        A reconfiguration library (:func:`frpqp.io.load_library`).
    sequence : sequence of str
        Formations in turn, at least two; a step that is not a certified edge is
        planned through the library's formation graph.
    hold : float
        Hovering time (s of flight, not scaled by ``tau``) after every
        reconfiguration but the last; 0 for none.
    tau : float
        Time scale of the reconfigurations: edge time t is flown at t / tau.
    tol : float
        Largest position error (m) of the refit pieces.
    center : array_like, shape (D,), optional
        Group center added to the edges' relative positions; default the
        library's ``params["center"]`` (the origin if it has none).
    altitude : float, optional
        Constant z (m) of a 2-D library (default 1 m).
    scale : float
        Spatial scale of the positions (center included).
    offset : array_like, shape (D,), optional
        Added to the scaled positions: flown q = offset + scale * (center + p).

    Returns
    -------
    pieces : CrazyswarmPieces
        With one segment per reconfiguration and per hold.
    formations : list of str
        The formations flown in turn (graph steps included).

    Raises
    ------
    ExportError
        An edge needs more than 31 pieces for ``tol``.
    InputError
        An unknown or repeated formation, an unreachable step, a bad argument.
    """
    tau = positive_scalar(tau, "tau")
    tol = positive_scalar(tol, "tol")
    try:
        hold_s = float(hold)
    except (TypeError, ValueError):
        raise InputError(f"hold: expected a number of seconds, got {hold!r}") from None
    if isinstance(hold, bool) or not math.isfinite(hold_s) or not 0.0 <= hold_s <= _MAX_FLIGHT:
        raise InputError(f"hold: expected a number of seconds in [0, {_MAX_FLIGHT:g}], got {hold!r}")
    hold_s = round(hold_s / _TIME_QUANTUM) * _TIME_QUANTUM
    some = next(iter(library.formations.values()))
    n, dim = some.offsets.shape
    scale, off, z = _frame(dim, scale, offset, altitude, want3=True, what="library")
    c = flown_center(library, center, dim)
    base = off + scale * c  # flown position of the group center
    edges = sequence_edges(library, sequence)
    for a, b in edges:
        flown_tau(tau, library.entries[(a, b)].T, f"edge {a} -> {b}")

    def at_rest(name: str) -> Array:
        q = base + scale * np.asarray(library.formations[name].offsets, dtype=float)
        return q if z is None else np.concatenate([q, np.full((n, 1), z)], axis=1)

    parts: list[tuple[Array, Array, Array, Array]] = []
    segments: list[CrazyswarmSegment] = []
    start, first = 0.0, 0
    for k, (a, b) in enumerate(edges):
        rec = library.entries[(a, b)]
        pin = (at_rest(a), at_rest(b))
        _check_rest(rec, pin, base, scale, z)
        coeffs, durations, err, err32 = _fit_segment(
            rec,
            tau,
            tol,
            scale,
            base,
            z,
            min_pieces=MIN_PIECES if len(edges) == 1 else 1,
            max_pieces=MAX_PIECES,
            pin=pin,
            what=f"edge {a}->{b}",
        )
        parts.append((coeffs, durations, err, err32))
        segments.append(
            CrazyswarmSegment(
                "edge", f"{a}->{b}", start, float(durations.sum()), first, int(durations.size), float(np.max(err))
            )
        )
        start += float(durations.sum())
        first += int(durations.size)
        if hold_s > 0.0 and k < len(edges) - 1:
            q = pin[1]
            coeffs = np.zeros((n, 1, 3, DEGREE + 1))
            coeffs[:, 0, :, 0] = q
            durations = np.array([hold_s])
            err32 = np.max(np.abs(q.astype(np.float32).astype(float) - q), axis=1)
            parts.append((coeffs, durations, np.zeros(n), err32))
            segments.append(CrazyswarmSegment("hold", b, start, hold_s, first, 1, 0.0))
            start += hold_s
            first += 1
    coeffs = np.concatenate([p[0] for p in parts], axis=1)
    durations = np.concatenate([p[1] for p in parts])
    if durations.sum() > _MAX_FLIGHT:
        raise InputError(f"sequence: a flight of {durations.sum():g} s; expected at most {_MAX_FLIGHT:g} s")
    err = np.max([p[2] for p in parts], axis=0)
    err32 = np.max([p[3] for p in parts], axis=0)
    formations = [edges[0][0]] + [b for _, b in edges]
    return CrazyswarmPieces(_with_yaw(coeffs), durations, err, err32, tau, tol, tuple(segments)), formations


def _check_rest(rec: Any, pin: tuple[Array, Array], base: Array, scale: float, z: float | None) -> None:
    """An edge must start and end at rest in its formations (the joins are C2 only then)."""
    for t, want, where in ((0.0, pin[0], "start"), (rec.T, pin[1], "end")):
        p = base + scale * np.asarray(rec.position(t))
        got = p if z is None else np.concatenate([p, np.full((p.shape[0], 1), z)], axis=1)
        off = float(np.max(np.abs(got - want))) / max(scale, 1e-300)
        moving = float(max(np.max(np.abs(rec.velocity(t))), np.max(np.abs(rec.acceleration(t)))))
        if off > _REST_TOL * (1.0 + float(np.max(np.abs(want)))) or moving > _REST_TOL:
            raise ExportError(
                f"edge {rec.start}->{rec.goal}: does not {where} at rest in formation "
                f"{rec.start if where == 'start' else rec.goal!r} (position off by {off:.3g} m, "
                f"speed or acceleration {moving:.3g}); a sequence joins rest-to-rest edges only",
                pieces=0,
                max_error=off,
            )
