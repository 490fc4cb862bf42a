"""Skybrush compiled shows (``.skyc``): a certified transition, or a sequence of a library, for a drone show.

A ``.skyc`` is a zip holding ``show.json`` (what Skybrush Live and the Skybrush server load), one
drone per vehicle, each ``settings.trajectory`` in Skybrush's trajectory format version 1:
keypoints ``[t, [x, y, z], [c1, ..., c6]]``, between consecutive keypoints the degree-7 Bezier
curve with those six control points (the widest curve Skybrush's binary encoder for the drones
takes), or a constant segment (no control points) for a hold. The segments are the C2 degree-7
fits of :mod:`frpqp.io.pieces` (position, velocity, acceleration matched at both ends, least
squares between), made more numerous until the largest position error on 256 points a segment is
at most ``tol``; coordinates are rounded to 1 um, and the stated error adds sqrt(3) * 0.5 um (a
Bezier curve is a convex combination of its control points).

Skybrush rounds a segment's duration to the millisecond and its encoder stores
``floor(duration * 1000)`` ms, one short for 741 of the 65,535 durations it holds: every keypoint
is on the millisecond grid and every segment lasts a duration it keeps exactly (at most 60 s).
A flight of T / tau seconds lasts that rounded to the millisecond; the metadata gives the time
scale flown, and the error is against the trajectory flown at it.

The show starts in the air at the first formation and ends at the last: take-off and landing are
not in the file (``meta.segments`` has only ``"show"``), nor lights or yaw. ``meta.frpqp`` states
the fit error, the certified separation and what the file and the binary encoding (coordinates
truncated to multiples of a millimetre scale) keep of it. Skybrush Live loads at most 5,000
drones from one show (skybrush.js ``MAX_DRONE_COUNT``): a larger one is written with a warning.
See docs/flying.md, "Skybrush shows".
"""

from __future__ import annotations

import io
import json
import math
import warnings
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError
from ..numbers import positive_scalar
from ..trajectory import TrajectoryLike
from .crazyswarm import _flown, _separation
from .document import VERSION, encode_number, write_bytes_atomic
from .pieces import (
    _ERROR_GRID,
    DEGREE,
    Array,
    ExportError,
    PathLike,
    _degree,
    _dense,
    _fit,
    _frame,
    _position_error,
    _scaled_states,
)
from .sequence import _check_rest, flown_center, sequence_edges

__all__ = ["SkybrushExport", "SkybrushSegment", "export_skybrush", "MAX_LIVE_DRONES"]

MAX_LIVE_DRONES = 5000
"""Most drones Skybrush Live loads from one show (skybrush.js ``MAX_DRONE_COUNT``)."""

_MAX_SEGMENT_MS = 60_000
_MAX_SEGMENTS = 1000  # a trajectory block of the binary file holds at most 65,535 bytes (~45 a segment)
_ROUND = 6  # decimals of a written coordinate (1 um)
_ROUNDING_ERROR = math.sqrt(3.0) * 0.5 * 10.0**-_ROUND


def _encodable(ms: int) -> bool:
    """Skybrush keeps a segment of ``ms`` milliseconds exactly: ``floor(round(ms / 1000, 3) * 1000) == ms``."""
    return math.floor(round(ms / 1000.0, 3) * 1000.0) == ms


def _good_ms(ms: int) -> int:
    """The nearest duration at or above ``ms`` that Skybrush's encoder keeps exactly."""
    while not _encodable(ms):
        ms += 1
    return ms


def _breaks_ms(total: int, m: int) -> list[int]:
    """Breakpoints (ms) from 0 to ``total``: m nearly equal segments (m + 1 when one cannot be kept exactly)."""
    if m == 1 and not _encodable(total):
        m = 2  # a flight of a duration the encoder floors: two segments that it keeps
    b = [round(k * total / m) for k in range(m + 1)]
    for k in range(1, m):
        b[k] = b[k - 1] + _good_ms(b[k] - b[k - 1])
    while not _encodable(total - b[m - 1]):
        b[m - 1] -= 1  # the last segment: move its start back (the one before stays encodable: checked)
        if not _encodable(b[m - 1] - b[m - 2]):
            b[m - 1] = b[m - 2] + _good_ms(b[m - 1] - b[m - 2] - 1)
            if b[m - 1] >= total:
                raise InputError(f"tau: a flight of {total} ms is too short for {m} segments")
    if any(y <= x for x, y in zip(b[:-1], b[1:], strict=True)):
        raise InputError(f"tau: a flight of {total} ms is too short for {m} segments")
    b[-1] = total
    return b


_BEZIER = np.array(
    [[math.comb(j, k) / math.comb(DEGREE, k) if k <= j else 0.0 for k in range(DEGREE + 1)] for j in range(DEGREE + 1)]
)
"""Monomial coefficients in u in [0, 1] (ascending) -> the degree-7 Bezier control points."""


def _bezier(coeffs: Array, h: Array) -> Array:
    """Control points (N, m, 8, 3) of pieces with coefficients (N, m, 3, 8) in local time over durations h (m,)."""
    a = coeffs * h[None, :, None, None] ** np.arange(DEGREE + 1)
    return np.einsum("jk,nmak->nmja", _BEZIER, a)


@dataclass(frozen=True)
class SkybrushSegment:
    """One part of the show: a transition (a solution or a library edge) or a hold.

    Attributes
    ----------
    kind : {"solution", "edge", "hold"}
    name : str
        ``"a->b"`` for an edge, the formation for a hold, ``"solution"``.
    start, duration : float
        Show time (s) at which it starts, and how long it lasts (whole milliseconds).
    tau : float
        Time scale flown (its T over its duration); 0 for a hold.
    n_pieces : int
        Its Bezier segments in the file.
    max_error : float
        Its largest position error over all drones (m), before rounding to 1 um.
    """

    kind: str
    name: str
    start: float
    duration: float
    tau: float
    n_pieces: int
    max_error: float

    def to_json(self) -> dict[str, Any]:
        """The segment as a metadata entry."""
        return {
            "kind": self.kind,
            "name": self.name,
            "start": self.start,
            "duration": self.duration,
            "tau": self.tau,
            "pieces": self.n_pieces,
            "max_position_error": self.max_error,
        }


@dataclass(frozen=True)
class SkybrushExport:
    """What :func:`export_skybrush` wrote.

    Attributes
    ----------
    path : pathlib.Path
        The ``.skyc`` file.
    show : dict
        Its ``show.json``, as written.
    max_error : ndarray, shape (N,)
        Largest position error of every drone's Bezier curves against the trajectory
        (m): measured on 256 points a segment, plus the 1 um rounding bound.
    tolerance : float
        The ``tol`` the segments were chosen for.
    encoding_error : ndarray, shape (N,)
        Bound on what Skybrush's binary encoding for the drone adds (m).
    segments : tuple of SkybrushSegment
        The parts of the show, in order.
    """

    path: Path
    show: dict[str, Any]
    max_error: Array
    tolerance: float
    encoding_error: Array
    segments: tuple[SkybrushSegment, ...]

    @property
    def duration(self) -> float:
        """Show time (s)."""
        return float(sum(s.duration for s in self.segments))

    @property
    def n_drones(self) -> int:
        """Drones in the show."""
        return int(self.max_error.size)


# --------------------------------------------------------------------------- fitting


def _fit_transition(
    traj: TrajectoryLike,
    tau: float,
    tol: float,
    scale: float,
    offset: Array,
    altitude: float | None,
    pin: tuple[Array, Array] | None,
    what: str,
) -> tuple[Array, list[int], Array, float]:
    """Bezier control points (N, m, 8, 3), breakpoints (ms), errors (N,) and the time scale flown."""
    total = round(traj.T / tau * 1000.0)
    if not 0 < total <= 2**31:
        raise InputError(f"tau: {what} would last {traj.T / tau:g} s; expected (0.001, {2**31 / 1000:g}] s")
    tau_flown = traj.T / (total / 1000.0)
    degree = _degree(traj)
    m = max(1, math.ceil(total / _MAX_SEGMENT_MS))
    while True:
        b = _breaks_ms(total, m)
        breaks = np.array(b, dtype=float) / 1000.0
        coeffs = _fit(traj, breaks, tau_flown, scale, offset, altitude, pin)
        grid = _dense(breaks)
        want, _, _ = _scaled_states(traj, grid, tau_flown, scale, offset, altitude)
        err = _position_error(coeffs, np.diff(breaks), grid, want, np.float64)
        if np.max(err) <= tol or degree <= DEGREE:
            break
        if m >= _MAX_SEGMENTS:
            worst = int(np.argmax(err))
            raise ExportError(
                f"drone {worst} needs more than {_MAX_SEGMENTS} segments for a position error below {tol:g} m in "
                f"{what} ({err[worst]:.3g} m left): raise tol or lower K",
                pieces=m,
                max_error=float(err[worst]),
            )
        # The error of a C2 degree-7 fit falls as h^6 and more: grow m geometrically, then by one.
        ratio = (float(np.max(err)) / tol) ** (1.0 / 6.0)
        m = min(_MAX_SEGMENTS, max(m + 1, math.floor(m * ratio * 0.9)))
    return _bezier(coeffs, np.diff(breaks)), b, err, tau_flown


def _hold_ms(hold: Any) -> int:
    try:
        seconds = float(hold)
    except (TypeError, ValueError):
        raise InputError(f"hold: expected a number of seconds, got {hold!r}") from None
    if isinstance(hold, bool) or not math.isfinite(seconds) or not 0.0 <= seconds <= 86400.0:
        raise InputError(f"hold: expected a number of seconds in [0, 86400], got {hold!r}")
    ms = round(seconds * 1000.0)
    return 0 if ms == 0 else _good_ms(ms)


# --------------------------------------------------------------------------- the file


def _num(x: float) -> float:
    y = round(float(x), _ROUND)
    return 0.0 if y == 0.0 else y  # no "-0.0" in the file


def _trajectory(parts: list[tuple[Array, list[int]]], i: int) -> dict[str, Any]:
    """Drone i's ``trajectory``: keypoints on the millisecond grid, six control points a Bezier segment."""
    first_ctrl = parts[0][0]
    points: list[Any] = [[0.0, [_num(x) for x in first_ctrl[i, 0, 0]], []]]
    for ctrl, b in parts:
        for k in range(len(b) - 1):
            c = ctrl[i, k]
            t = round(b[k + 1] / 1000.0, 3)
            if c.shape[0] == 1:  # a hold: constant
                points.append([t, [_num(x) for x in c[0]], []])
            else:
                points.append([t, [_num(x) for x in c[-1]], [[_num(x) for x in p] for p in c[1:-1]]])
    return {"version": 1, "points": points}


def _proposed_scale(ctrl_sets: list[Array]) -> Array:
    """Skybrush's ``propose_scaling_factor`` per drone (N,): ceil((ceil(1000 max |coordinate|) + 1) / 32768)."""
    extent = np.max([np.max(np.abs(np.round(c, _ROUND)), axis=tuple(range(1, c.ndim))) for c in ctrl_sets], axis=0)
    return np.ceil((np.ceil(extent * 1000.0) + 1.0) / 32768.0)


def _write_skyc(show: dict[str, Any], path: PathLike) -> Path:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        info = zipfile.ZipInfo("show.json", date_time=(2024, 1, 1, 0, 0, 0))
        info.compress_type = zipfile.ZIP_DEFLATED
        info.external_attr = 0o644 << 16
        zf.writestr(info, json.dumps(show, separators=(",", ":"), allow_nan=False))
    return write_bytes_atomic(buf.getvalue(), path)


def _names(names: Sequence[str] | None, n: int) -> list[str]:
    if names is None:
        return [f"drone{i}" for i in range(n)]
    out = [str(s) for s in names]
    if len(out) != n:
        raise InputError(f"names: expected {n} names (one per drone), got {len(out)}")
    if len(set(out)) != n:
        raise InputError("names: drone names must be distinct")
    return out


def export_skybrush(
    source: Any,
    path: PathLike,
    *,
    sequence: Sequence[str] | None = None,
    hold: float = 2.0,
    tau: float = 1.0,
    tol: float = 1e-3,
    center: ArrayLike | None = None,
    altitude: float | None = None,
    scale: float = 1.0,
    offset: ArrayLike | None = None,
    names: Sequence[str] | None = None,
    title: str | None = None,
) -> SkybrushExport:
    """Write a Skybrush compiled show (``.skyc``) of a solution, or of a sequence of a library's formations.

    Parameters
    ----------
    source : Solution or Library
        A certified solution (:func:`frpqp.solve`, :func:`frpqp.io.load_solution`),
        or a reconfiguration library with ``sequence``.
    path : str or os.PathLike
        The ``.skyc`` to write (atomically; parent directories are created).
    sequence : sequence of str, optional
        Library only: formations in turn (a step that is not a certified edge is
        planned through the formation graph), with a hold after every
        reconfiguration but the last.
    hold : float
        Library only: hovering time (s of show time, not scaled by ``tau``), rounded
        to the millisecond.
    tau : float
        Time scale: trajectory time t is flown at t / tau.
    tol : float
        Largest position error (m) of the Bezier segments.
    center : array_like, shape (D,), optional
        Library only: group center added to the edges (default the library's).
    altitude : float, optional
        z (m) of a 2-D solution or library (default 1 m); not for 3-D.
    scale : float
        Spatial scale of the positions.
    offset : array_like, shape (D,), optional
        Added to the scaled positions (m).
    names : sequence of str, optional
        Drone names, one per vehicle; default ``drone0``, ...
    title : str, optional
        The show's title (``meta.title``).

    Returns
    -------
    SkybrushExport
        The file, its ``show.json``, the errors and the segments.

    Raises
    ------
    ExportError
        More than 1,000 Bezier segments would be needed for ``tol``.
    InputError
        A bad argument, a library without ``sequence`` or a solution with one.
    """
    tau = positive_scalar(tau, "tau")
    tol = positive_scalar(tol, "tol")
    is_library = hasattr(source, "formations") and hasattr(source, "entries")
    if is_library:
        if not sequence:
            raise InputError("sequence: a library needs the formations to fly in turn, e.g. ['line', 'diamond']")
        parts, segments, err, certs, eps, ellipsoid = _library_parts(
            source, sequence, hold, tau, tol, center, altitude, scale, offset
        )
        kind = {"library": True, "sequence": list(sequence), "hold": _hold_ms(hold) / 1000.0}
    else:
        if sequence is not None or center is not None:
            raise InputError("sequence, center: only for a library, and the source is a solution")
        if not hasattr(source, "certificate") or not hasattr(source, "problem"):
            raise InputError(f"source: expected a Solution or a Library, got {type(source).__name__}")
        s, off, z = _frame(source.dim, scale, offset, altitude, want3=True)
        ctrl, b, e, tau_flown = _fit_transition(source, tau, tol, s, off, z, None, "the solution")
        parts = [(ctrl, b)]
        segments = [SkybrushSegment("solution", "solution", 0.0, b[-1] / 1000.0, tau_flown, len(b) - 1, float(e.max()))]
        err = e
        certs, eps, ellipsoid = [_flown(source, "the solution")], source.problem.eps, source.problem.ellipsoid
        kind = {"library": False}
    n = err.size
    drone_names = _names(names, n)
    max_error = err + _ROUNDING_ERROR
    factor = _proposed_scale([p[0] for p in parts])
    encoding = math.sqrt(3.0) * factor * 1e-3
    sep = _separation(eps, ellipsoid, certs, float(scale), float(np.max(max_error)))
    shrink = 1.0 if ellipsoid is None else float(min(ellipsoid))
    sep["onboard_min_separation_at_least"] = encode_number(
        float(sep["certified_min_separation"]) - 2.0 * (float(np.max(max_error)) + float(np.max(encoding))) / shrink
    )
    duration = round(sum(seg.duration for seg in segments), 3)
    lowest = min(float(np.min(np.round(p[0][..., 2], _ROUND))) for p in parts)
    meta = {
        "format": "frpqp.skybrush",
        "version": VERSION,
        **kind,
        "certified": bool(all(c.holds for c in certs)),
        "degree": DEGREE,
        "tolerance": tol,
        "max_position_error": float(np.max(max_error)),
        "max_position_error_by_drone": [float(x) for x in max_error],
        "binary_encoding": {
            "scale_mm": [int(x) for x in factor],
            "max_position_error": float(np.max(encoding)),
            "about": "Skybrush's binary show file for the drones truncates each coordinate to whole multiples "
            "of scale_mm millimetres (propose_scaling_factor of the trajectory's extent): at most "
            "sqrt(3) * scale_mm mm a drone, on top of max_position_error",
        },
        "separation": sep,
        "lowest_z": lowest,
        "segments": [seg.to_json() for seg in segments],
        "not_covered": [
            "take-off: the show starts with every drone in the air at the first formation",
            "landing: the show ends with every drone in the air at the last formation",
            "light programs and yaw control",
        ],
        "about": f"position errors in metres: the Bezier curves against the trajectory flown, measured on "
        f"{_ERROR_GRID} points a segment, plus the rounding of the written coordinates to 1 um",
    }
    show: dict[str, Any] = {
        "version": 1,
        "environment": {"type": "outdoor"},
        "settings": {"validation": {"minDistance": float(scale) * float(eps) * shrink}},
        "swarm": {
            "drones": [
                {"type": "generic", "settings": {"name": drone_names[i], "trajectory": _trajectory(parts, i)}}
                for i in range(n)
            ]
        },
        "meta": {"title": title or "frpqp show", "segments": {"show": [0.0, duration]}, "frpqp": meta},
    }
    if n > MAX_LIVE_DRONES:
        warnings.warn(
            f"export_skybrush: {n} drones; Skybrush Live loads at most {MAX_LIVE_DRONES} from one show file",
            UserWarning,
            stacklevel=2,
        )
    written = _write_skyc(show, path)
    return SkybrushExport(written, show, max_error, tol, encoding, tuple(segments))


def _library_parts(
    library: Any,
    sequence: Sequence[str],
    hold: Any,
    tau: float,
    tol: float,
    center: Any,
    altitude: Any,
    scale: Any,
    offset: Any,
) -> tuple[list[tuple[Array, list[int]]], list[SkybrushSegment], Array, list[Any], float, Any]:
    """The Bezier parts of a sequence: (control points, breakpoints in ms of show time) per edge and hold."""
    hold_ms = _hold_ms(hold)
    some = next(iter(library.formations.values()))
    n, dim = some.offsets.shape
    s, off, z = _frame(dim, scale, offset, altitude, want3=True, what="library")
    c = flown_center(library, center, dim)
    base = off + s * c
    edges = sequence_edges(library, sequence)

    def at_rest(name: str) -> Array:
        q = base + s * np.asarray(library.formations[name].offsets, dtype=float)
        return q if z is None else np.concatenate([q, np.full((n, 1), z)], axis=1)

    parts: list[tuple[Array, list[int]]] = []
    segments: list[SkybrushSegment] = []
    errs = np.zeros(n)
    start = 0
    for k, (a, b) in enumerate(edges):
        rec = library.entries[(a, b)]
        pin = (at_rest(a), at_rest(b))
        _check_rest(rec, pin, base, s, z)
        ctrl, br, e, tau_flown = _fit_transition(rec, tau, tol, s, base, z, pin, f"edge {a}->{b}")
        parts.append((ctrl, [start + x for x in br]))
        segments.append(
            SkybrushSegment(
                "edge", f"{a}->{b}", start / 1000.0, br[-1] / 1000.0, tau_flown, len(br) - 1, float(e.max())
            )
        )
        errs = np.maximum(errs, e)
        start += br[-1]
        if hold_ms > 0 and k < len(edges) - 1:
            pieces = max(1, math.ceil(hold_ms / _MAX_SEGMENT_MS))
            hb = _breaks_ms(hold_ms, pieces)
            held = np.repeat(pin[1][:, None, None, :], pieces, axis=1)  # (N, pieces, 1, 3)
            parts.append((held, [start + x for x in hb]))
            segments.append(SkybrushSegment("hold", b, start / 1000.0, hold_ms / 1000.0, 0.0, pieces, 0.0))
            start += hold_ms
    certs = [_flown(library.entries[e], f"edge {e[0]} -> {e[1]}") for e in edges]
    return parts, segments, errs, certs, float(library.params["eps"]), library.params.get("ellipsoid")
