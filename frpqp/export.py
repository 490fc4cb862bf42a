"""Exports a fleet can fly: Crazyswarm ``uav_trajectory`` CSV files and sampled set points.

Crazyswarm / Crazyflie
    One CSV per vehicle with the header
    ``duration,x^0,...,x^7,y^0,...,y^7,z^0,...,z^7,yaw^0,...,yaw^7`` and one row per
    polynomial piece: the piece's duration (s), then for x, y, z and yaw the eight
    coefficients in ascending powers of the local time, which starts at 0 in every
    piece (the format that ``uav_trajectory.Trajectory.loadcsv`` reads and
    ``uploadTrajectory`` sends to the firmware). Yaw is zero.

    Every file has at least two rows. Crazyswarm's and Crazyswarm2's loader reads
    the file with ``np.loadtxt(filename, delimiter=",", skiprows=1, usecols=range(33))``
    and iterates over the rows of the result: one data row gives a 1-D array and an
    ``IndexError``. So a position polynomial of degree K + 2 <= 7 (K <= 5), which one
    piece would hold, is written as two pieces (each the exact restriction of it); a
    higher degree (K > 5) is split into m >= 2 pieces, each the degree-7 polynomial
    that matches position, velocity and acceleration of the trajectory at both of
    its ends (so the export is C2 and starts and ends in exactly the planned states)
    and fits it in least squares in between. m grows until the maximum position
    error, measured densely, is below the tolerance.

    Piece durations are multiples of 2**-30 s (about 1 ns), the flight time T / tau
    rounded to that grid: every sum of them is then exact in double precision, so
    the loaders' running sum of durations reaches ``np.sum`` of the duration column
    exactly and ``Trajectory.eval`` finds a piece for every t up to the end (with m
    equal float durations it misses the end about one time in three). The stated
    error is measured against the exact time scaling, this rounding included.

    Each Crazyflie keeps its trajectories in one trajectory memory of
    :data:`TRAJECTORY_MEMORY_SIZE` = 4096 bytes (the firmware's
    ``TRAJECTORY_MEMORY_SIZE``), shared by everything uploaded to it; a piece takes
    132 bytes (eight float32 coefficients for each of x, y, z, yaw and a float32
    duration), so at most :data:`MAX_PIECES` = 31 pieces fit. The bytes are counted
    with cflib's own packing (:func:`pack_trajectory`; ``pip install frpqp[crazyflie]``),
    else with the same ``struct`` layout. A trajectory that does not fit is an
    :class:`ExportError` that says by how much. The error is returned and written
    to ``summary.json`` beside the CSV files, with the error of evaluating the
    pieces in single precision as the firmware does and the memory used.

Sequences of a reconfiguration library
    :func:`export_crazyswarm_sequence` writes, per vehicle, one trajectory for a
    whole sequence of formations: each reconfiguration ``a -> b`` of the library
    (positions: the group center plus the edge's positions, which are relative to
    it), a hovering hold of ``hold`` seconds after every reconfiguration but the
    last (one constant piece each; no hold at the start or the end, where the
    Crazyflie hovers anyway: at the start point after ``goTo``, at the end point
    after the last piece, which the firmware holds). Edges are rest-to-rest, so the
    trajectory is C2 at every join. A step that is not a certified edge of the
    library is planned through the library's formation graph (the cheapest path
    of certified edges, :meth:`frpqp.hybrid.graph.FormationGraph.shortest_path`),
    and a hold follows each of the inserted reconfigurations too.

Sampled set points
    One CSV with columns ``t, vehicle, x, y[, z], vx, vy[, vz], ax, ay[, az]`` at a
    chosen rate, sorted by time then vehicle.

Both apply the group controller's time scaling: a stored trajectory p(t), t in
[0, T], is flown as q(s) = offset + scale * p(tau s), s in [0, T / tau], so velocities
scale by ``scale * tau`` and accelerations by ``scale * tau**2`` (holds last ``hold``
seconds of flight, whatever tau).
"""

from __future__ import annotations

import math
import os
import re
import struct
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InputError
from .io import VERSION, write_json_atomic, write_text_atomic
from .poly import horner
from .problem import positive_scalar

__all__ = [
    "ExportError",
    "CrazyswarmSegment",
    "CrazyswarmPieces",
    "CrazyswarmExport",
    "MAX_PIECES",
    "MIN_PIECES",
    "POLY4D_BYTES",
    "TRAJECTORY_MEMORY_SIZE",
    "crazyswarm_pieces",
    "crazyswarm_sequence_pieces",
    "export_crazyswarm",
    "export_crazyswarm_sequence",
    "export_samples",
    "pack_trajectory",
    "read_crazyswarm_csv",
    "evaluate_pieces",
]

Array = NDArray[np.float64]
PathLike = str | os.PathLike[str]

TRAJECTORY_MEMORY_SIZE = 4096
"""Bytes of a Crazyflie's trajectory memory (the firmware's ``TRAJECTORY_MEMORY_SIZE``).

cflib does not fix it: a connected Crazyflie reports it (``TrajectoryMemory.size``)."""

POLY4D_BYTES = 132
"""Bytes of one uncompressed piece: ``struct poly4d`` (``float p[4][8]; float duration``)."""

MAX_PIECES = TRAJECTORY_MEMORY_SIZE // POLY4D_BYTES
"""Pieces a Crazyflie's trajectory memory holds: 31."""

MIN_PIECES = 2
"""Fewest rows written: Crazyswarm's ``loadcsv`` cannot read a file of one row."""

DEGREE = 7
"""Degree of the firmware's polynomial pieces."""

CRAZYSWARM_HEADER = "duration," + ",".join(f"{ax}^{k}" for ax in ("x", "y", "z", "yaw") for k in range(8))

# Least-squares nodes per piece (Chebyshev points: no Runge wiggle between them) and
# the dense grid on which the stated error is measured.
_FIT_NODES = 48
_ERROR_GRID = 256
# Piece durations are multiples of this (s): their sums are exact in double precision.
_TIME_QUANTUM = 2.0**-30
# Longest flight (s, 48 days): its sums of multiples of the quantum stay exact (below 2**23 s).
_MAX_FLIGHT = 2.0**22
# An edge of a library must start and end at rest in its formations, to this (m, m/s, m/s^2).
_REST_TOL = 1e-6


class ExportError(InputError):
    """An export that the target cannot hold (too many pieces for the firmware's memory).

    Attributes
    ----------
    pieces : int
        Pieces tried last (a refit), or the pieces the trajectory needs (the memory).
    max_error : float
        Position error (m) they left.
    bytes_needed : int or None
        Bytes one Crazyflie would have to hold (memory errors only).
    bytes_available : int or None
        Bytes its trajectory memory holds (memory errors only).
    """

    def __init__(self, message: str, *, pieces: int, max_error: float, bytes_needed: int | None = None,
                 bytes_available: int | None = None) -> None:
        super().__init__(message)
        self.pieces = pieces
        self.max_error = max_error
        self.bytes_needed = bytes_needed
        self.bytes_available = bytes_available


@dataclass(frozen=True)
class CrazyswarmSegment:
    """One part of an exported flight: a reconfiguration, a hold, or a whole solution.

    Attributes
    ----------
    kind : {"solution", "edge", "hold"}
        What the part flies.
    name : str
        ``"a->b"`` for an edge, the formation for a hold, ``"solution"``.
    start : float
        Flight time (s) at which it starts.
    duration : float
        Its flight time (s).
    first_piece : int
        Index of its first piece in the file.
    n_pieces : int
        Its pieces.
    max_error : float
        Its largest position error over all vehicles (m).
    """

    kind: str
    name: str
    start: float
    duration: float
    first_piece: int
    n_pieces: int
    max_error: float

    def to_json(self) -> dict[str, Any]:
        """The segment as a ``summary.json`` entry."""
        return {"kind": self.kind, "name": self.name, "start": self.start, "duration": self.duration,
                "first_piece": self.first_piece, "pieces": self.n_pieces, "max_position_error": self.max_error}


@dataclass(frozen=True)
class CrazyswarmPieces:
    """Degree-7 pieces of every vehicle, in the Crazyswarm layout.

    Attributes
    ----------
    coeffs : ndarray, shape (N, m, 4, 8)
        Coefficients of x, y, z, yaw of every vehicle and piece, ascending powers of
        the local time (s) from the start of the piece.
    durations : ndarray, shape (m,)
        Duration of every piece (s), multiples of 2**-30 s but for the last of a
        segment; they add up to the flight time (``T / tau`` for a solution).
    max_error : ndarray, shape (N,)
        Maximum position error of every vehicle (m), against the scaled solution,
        measured on a dense grid (256 points a piece).
    max_error_float32 : ndarray, shape (N,)
        The same, evaluating the pieces in single precision as the firmware does.
    tau : float
        Time scale: the solution's time t is flown at t / tau.
    tolerance : float
        The position tolerance (m) the number of pieces was chosen for.
    segments : tuple of CrazyswarmSegment
        The parts of the flight, in order (one for a solution).
    """

    coeffs: Array
    durations: Array
    max_error: Array
    max_error_float32: Array
    tau: float
    tolerance: float
    segments: tuple[CrazyswarmSegment, ...] = ()

    @property
    def n_pieces(self) -> int:
        """Number of pieces m."""
        return int(self.durations.size)

    @property
    def duration(self) -> float:
        """Flight time (s)."""
        return float(self.durations.sum())

    @property
    def memory_bytes(self) -> int:
        """Bytes one Crazyflie's trajectory memory needs for these pieces (132 a piece)."""
        return self.n_pieces * POLY4D_BYTES


@dataclass(frozen=True)
class CrazyswarmExport:
    """What :func:`export_crazyswarm` or :func:`export_crazyswarm_sequence` wrote.

    Attributes
    ----------
    paths : tuple of pathlib.Path
        One CSV per vehicle.
    summary : pathlib.Path
        ``summary.json``: pieces, duration, tau, tolerance, the errors and the memory.
    pieces : CrazyswarmPieces
        The pieces themselves.
    memory_bytes : int
        Bytes of one vehicle's trajectory as cflib packs it for the Crazyflie.
    formations : tuple of str
        The formations flown in turn (sequences only; graph steps included).
    """

    paths: tuple[Path, ...]
    summary: Path
    pieces: CrazyswarmPieces
    memory_bytes: int = 0
    formations: tuple[str, ...] = ()

    @property
    def max_error(self) -> float:
        """Largest position error over all vehicles (m)."""
        return float(np.max(self.pieces.max_error))


# --------------------------------------------------------------------------- validation


def _frame(dim: int, scale: Any, offset: Any, altitude: Any, want3: bool, what: str = "solution"
           ) -> tuple[float, Array, float | None]:
    """Check the spatial transform; return scale, offset (D,) and the altitude (None: keep D)."""
    s = positive_scalar(scale, "scale")
    d = int(dim)
    off = _vector(offset, d, "offset")
    if d == 3:
        if altitude is not None:
            raise InputError(f"altitude: only for 2-D {what}s (this one is 3-D)")
        return s, off, None
    if d != 2:
        raise InputError(f"{what}: expected a 2-D or 3-D {what}, got D = {d}")
    if altitude is None:
        return s, off, (1.0 if want3 else None)
    z = float(altitude)
    if not math.isfinite(z):
        raise InputError(f"altitude: must be finite, got {altitude!r}")
    return s, off, z


def _vector(value: Any, d: int, name: str) -> Array:
    """``value`` as a finite (D,) vector; zeros for None."""
    if value is None:
        return np.zeros(d)
    try:
        vec = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected {d} numbers, got {value!r}") from None
    if vec.shape != (d,):
        raise InputError(f"{name}: expected shape ({d},) (one entry per axis), got {vec.shape}")
    if not np.all(np.isfinite(vec)):
        raise InputError(f"{name}: must be finite")
    return vec


def _degree(traj: Any) -> int:
    """Degree of the position polynomials of a solution or a library edge."""
    problem = getattr(traj, "problem", None)
    if problem is not None:
        return int(problem.K) + 2
    return int(np.shape(traj.pos_coeffs)[-1]) - 1


def _scaled_states(sol: Any, s: Array, tau: float, scale: float, offset: Array,
                   altitude: float | None) -> tuple[Array, Array, Array]:
    """Position, velocity, acceleration (..., N, 3 or D) of the flown trajectory at times s."""
    s = np.asarray(s, dtype=float)
    # Solutions evaluate 1-D arrays of times: flatten, then restore the shape of s.
    t = np.clip(s.ravel() * tau, 0.0, sol.T)
    shape = s.shape + (sol.n_vehicles, sol.dim)
    p = offset + scale * np.asarray(sol.position(t)).reshape(shape)
    v = scale * tau * np.asarray(sol.velocity(t)).reshape(shape)
    a = scale * tau**2 * np.asarray(sol.acceleration(t)).reshape(shape)
    if altitude is None:
        return p, v, a
    zero = np.zeros(p.shape[:-1] + (1,))
    return (np.concatenate([p, zero + altitude], axis=-1), np.concatenate([v, zero], axis=-1),
            np.concatenate([a, zero], axis=-1))


# --------------------------------------------------------------------------- pieces


def _hermite_ls_operator() -> tuple[Array, Array, Array]:
    """Linear maps from (node values, end states) to degree-7 coefficients on u in [0, 1].

    r(u) = H(u) + w(u) (c0 + c1 (u - 1/2)): H is the quintic Hermite interpolant of
    value, first and second derivative at u = 0 and u = 1, w(u) = u^3 (1 - u)^3
    vanishes with its first two derivatives at both ends, so every r matches the end
    states exactly, and (c0, c1) fit the node values in least squares. Two unknowns
    against well-separated basis functions keep the fit at rounding level, which a
    monomial KKT system (Hilbert-like, cond ~1e10) does not. The operator is the same
    for every vehicle, axis and piece: it is built once.
    """
    n = DEGREE + 1
    k = np.arange(6)
    ends = np.zeros((6, 6))
    ends[0, 0], ends[1, 1], ends[2, 2] = 1.0, 1.0, 2.0
    ends[3], ends[4], ends[5] = 1.0, k, k * (k - 1)
    hermite = np.zeros((n, 6))
    hermite[:6] = np.linalg.inv(ends)  # monomial coefficients of H per end condition
    w = np.array([0.0, 0.0, 0.0, 1.0, -3.0, 3.0, -1.0, 0.0])
    bumps = np.stack([w, np.roll(w, 1) - 0.5 * w])  # w and w (u - 1/2), shape (2, 8)
    nodes = 0.5 - 0.5 * np.cos(np.pi * (np.arange(_FIT_NODES) + 0.5) / _FIT_NODES)
    V = nodes[:, None] ** np.arange(n)
    fit = np.linalg.pinv(V @ bumps.T)  # (2, S)
    from_values = bumps.T @ fit
    from_ends = hermite - from_values @ (V @ hermite)
    return nodes, from_values, from_ends


def _breaks(duration: float, m: int) -> Array:
    """Breakpoints (m + 1,) from 0 to ``duration`` (a multiple of the quantum): nearly equal pieces."""
    b = np.round(np.arange(m + 1) * (duration / m) / _TIME_QUANTUM) * _TIME_QUANTUM
    b[-1] = duration
    if np.any(np.diff(b) <= 0.0):
        raise InputError(f"tau: a flight of {duration:g} s is too short to split into {m} pieces")
    return b


def _fit(traj: Any, breaks: Array, tau: float, scale: float, offset: Array, altitude: float | None,
         pin: tuple[Array, Array] | None = None) -> Array:
    """Coefficients (N, m, 3, 8) in local time of the C2 pieces between ``breaks`` (m+1,).

    ``pin`` (start, end), each (N, 3): positions at rest that replace the states of the
    trajectory at both ends (a library edge starts and ends at rest in its formations).
    """
    nodes, from_values, from_ends = _hermite_ls_operator()
    h = np.diff(breaks)  # (m,)
    # End states of every piece, derivatives taken in u = local time / h.
    p, v, a = _scaled_states(traj, breaks, tau, scale, offset, altitude)  # (m+1, N, 3)
    if pin is not None:
        p[0], p[-1] = pin
        v[[0, -1]] = 0.0
        a[[0, -1]] = 0.0
    hh = h[:, None, None]
    left = np.stack([p[:-1], hh * v[:-1], hh * hh * a[:-1]], axis=-1)  # (m, N, 3, 3)
    right = np.stack([p[1:], hh * v[1:], hh * hh * a[1:]], axis=-1)
    d = np.concatenate([left, right], axis=-1)  # (m, N, 3, 6)
    y, _, _ = _scaled_states(traj, breaks[:-1, None] + h[:, None] * nodes, tau, scale, offset,
                             altitude)  # (m, S, N, 3)
    b = np.einsum("ks,msna->nmak", from_values, y) + np.einsum("ke,mnae->nmak", from_ends, d)
    return b / h[None, :, None, None] ** np.arange(DEGREE + 1)


def evaluate_pieces(coeffs: ArrayLike, durations: ArrayLike, s: ArrayLike, dtype: Any = np.float64) -> Array:
    """Evaluate piecewise polynomials as the Crazyflie firmware does.

    Parameters
    ----------
    coeffs : array_like, shape (..., m, A, 8)
        Coefficients, ascending powers of the local time of each piece.
    durations : array_like, shape (m,)
        Piece durations (s).
    s : array_like, shape (M,)
        Times from the start of the trajectory (s); past the end, the last point.
    dtype : numpy dtype
        Arithmetic precision (``np.float32`` for the firmware's).

    Returns
    -------
    ndarray, shape (..., M, A)
        Values at ``s``.
    """
    c = np.asarray(coeffs, dtype=dtype)
    dur = np.asarray(durations, dtype=float)
    s = np.asarray(s, dtype=float)
    starts = np.concatenate([[0.0], np.cumsum(dur)[:-1]])
    piece = np.clip(np.searchsorted(starts, s, side="right") - 1, 0, dur.size - 1)
    local = np.clip(s - starts[piece], 0.0, dur[piece]).astype(dtype)
    cp = c[..., piece, :, :]  # (..., M, A, 8)
    return horner(cp, local[:, None]).astype(float)


def _dense(breaks: Array) -> Array:
    """The error grid: 256 intervals in every piece, both ends included."""
    u = np.linspace(0.0, 1.0, _ERROR_GRID + 1)
    h = np.diff(breaks)
    return np.concatenate([breaks[:1], (breaks[:-1, None] + h[:, None] * u[1:]).ravel()])


def _position_error(coeffs: Array, durations: Array, grid: Array, want: Array, dtype: Any) -> Array:
    """Largest position error (N,) of the pieces against ``want`` (M, N, 3) on ``grid`` (M,)."""
    got = evaluate_pieces(coeffs, durations, grid, dtype=dtype)  # (N, M, 3)
    return np.max(np.linalg.norm(got - want.transpose(1, 0, 2), axis=-1), axis=1)


def _fit_segment(traj: Any, tau: float, tol: float, scale: float, offset: Array, altitude: float | None,
                 *, min_pieces: int, max_pieces: int, pin: tuple[Array, Array] | None = None,
                 what: str = "the trajectory") -> tuple[Array, Array, Array, Array]:
    """Fit one trajectory flown at ``tau``: coeffs (N, m, 3, 8), durations (m,), errors (N,) x 2."""
    exact = traj.T / tau
    duration = round(exact / _TIME_QUANTUM) * _TIME_QUANTUM
    if not 0.0 < duration <= _MAX_FLIGHT:
        raise InputError(f"tau: {what} would last {exact:g} s; expected (0, {_MAX_FLIGHT:g}] s")
    tau_fit = traj.T / duration  # the pieces end exactly in the planned end state
    degree = _degree(traj)
    m = min_pieces
    while True:
        breaks = _breaks(duration, m)
        coeffs = _fit(traj, breaks, tau_fit, scale, offset, altitude, pin)
        durations = np.diff(breaks)
        grid = _dense(breaks)
        want, _, _ = _scaled_states(traj, grid, tau, scale, offset, altitude)  # (M, N, 3)
        err = _position_error(coeffs, durations, grid, want, np.float64)
        # A degree <= 7 trajectory is exact in every piece: the refit gives it back to rounding.
        if np.max(err) <= tol or degree <= DEGREE:
            break
        if m >= max_pieces:
            worst = int(np.argmax(err))
            raise ExportError(
                f"vehicle {worst} needs more than {max_pieces} pieces for a position error below {tol:g} m in "
                f"{what} ({m} pieces leave {err[worst]:.3g} m; degree-{degree} trajectory over {duration:g} s): "
                "raise tol, lower K, or fly it slower in more uploads",
                pieces=m, max_error=float(err[worst]),
            )
        m += 1
    err32 = _position_error(coeffs, durations, grid, want, np.float32)
    return coeffs, durations, err, err32


def _check_pieces_args(tau: Any, tol: Any, max_pieces: Any) -> tuple[float, float]:
    tau = positive_scalar(tau, "tau")
    tol = positive_scalar(tol, "tol")
    if isinstance(max_pieces, bool) or not isinstance(max_pieces, int) or not MIN_PIECES <= max_pieces <= MAX_PIECES:
        raise InputError(f"max_pieces: expected an integer in [{MIN_PIECES}, {MAX_PIECES}], got {max_pieces!r}")
    return tau, tol


def _with_yaw(coeffs: Array) -> Array:
    """(N, m, 3, 8) -> (N, m, 4, 8) with a zero yaw."""
    full = np.zeros(coeffs.shape[:2] + (4, DEGREE + 1))
    full[:, :, :3] = coeffs
    return full


def crazyswarm_pieces(
    sol: Any,
    *,
    tau: float = 1.0,
    tol: float = 1e-3,
    altitude: float | None = None,
    scale: float = 1.0,
    offset: ArrayLike | None = None,
    max_pieces: int = MAX_PIECES,
) -> CrazyswarmPieces:
    """Split a solution into the Crazyflie's degree-7 pieces (at least two).

    Parameters
    ----------
    sol : Solution
        A solution (anything with ``T``, ``n_vehicles``, ``dim``, ``problem`` (with
        ``K``) and ``position``, ``velocity``, ``acceleration`` at times t).
    tau : float
        Time scale: the trajectory is flown as p(tau s), over T / tau seconds.
    tol : float
        Largest position error (m) allowed for the refit pieces.
    altitude : float, optional
        Constant z (m) for a 2-D solution (default 1 m); not allowed for 3-D.
    scale : float
        Spatial scale applied to positions (and so to velocities and accelerations).
    offset : array_like, shape (D,), optional
        Added to the scaled positions (m).
    max_pieces : int
        Most pieces allowed, in [2, 31] (the firmware's 31 by default).

    Returns
    -------
    CrazyswarmPieces

    Raises
    ------
    ExportError
        ``max_pieces`` pieces still leave an error above ``tol``.
    InputError
        A non-positive ``tau``, ``tol`` or ``scale``, a wrong ``offset`` shape.
    """
    tau, tol = _check_pieces_args(tau, tol, max_pieces)
    scale, off, z = _frame(sol.dim, scale, offset, altitude, want3=True)
    coeffs, durations, err, err32 = _fit_segment(sol, tau, tol, scale, off, z, min_pieces=MIN_PIECES,
                                                 max_pieces=max_pieces, what="the solution")
    seg = CrazyswarmSegment("solution", "solution", 0.0, float(durations.sum()), 0, int(durations.size),
                            float(np.max(err)))
    return CrazyswarmPieces(_with_yaw(coeffs), durations, err, err32, tau, tol, (seg,))


def _sequence_edges(library: Any, sequence: Sequence[str]) -> list[tuple[str, str]]:
    """The edges to fly for ``sequence``: direct certified edges, else the graph's cheapest path."""
    from .hybrid.graph import FormationGraph, UnreachableError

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
            raise InputError(f"sequence[{k}]: {names[k]!r} repeats the formation before it; "
                             "give each step once (hold sets the hovering time between steps)")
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
        A reconfiguration library (:func:`frpqp.hybrid.library.load_library`).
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
    default_center = library.params.get("center")
    c = _vector(default_center if center is None else center, dim, "center")
    base = off + scale * c  # flown position of the group center
    edges = _sequence_edges(library, sequence)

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
            rec, tau, tol, scale, base, z, min_pieces=MIN_PIECES if len(edges) == 1 else 1,
            max_pieces=MAX_PIECES, pin=pin, what=f"edge {a}->{b}")
        parts.append((coeffs, durations, err, err32))
        segments.append(CrazyswarmSegment("edge", f"{a}->{b}", start, float(durations.sum()), first,
                                          int(durations.size), float(np.max(err))))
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
                pieces=0, max_error=off)


# --------------------------------------------------------------------------- memory


def _cflib_version() -> str | None:
    try:
        from importlib.metadata import version

        return version("cflib")
    except Exception:  # noqa: BLE001 - not installed, or no metadata
        return None


def pack_trajectory(coeffs: ArrayLike, durations: ArrayLike) -> bytes:
    """The bytes a Crazyflie's trajectory memory receives for one vehicle's pieces.

    With cflib installed (``pip install frpqp[crazyflie]``) this is cflib's own code:
    the pieces become ``cflib.crazyflie.mem.trajectory_memory.Poly4D`` elements of a
    ``TrajectoryMemory`` and its ``write_data`` packs them (``Poly4D.pack``:
    ``struct.pack('<ffffffff', ...)`` for x, y, z and yaw, then ``struct.pack('<f',
    duration)``), as Crazyswarm2's cflib server uploads them; the memory handler that
    would send them over the radio is replaced by one that keeps them. Without
    cflib, the same ``struct`` layout is packed here.

    Parameters
    ----------
    coeffs : array_like, shape (m, 4, 8)
        x, y, z, yaw coefficients of every piece, ascending powers of local time.
    durations : array_like, shape (m,)
        Piece durations (s).

    Returns
    -------
    bytes
        ``132 * m`` bytes, little-endian float32.

    Raises
    ------
    ExportError
        A coefficient or duration does not fit in a float32.
    """
    c = np.asarray(coeffs, dtype=float)
    d = np.asarray(durations, dtype=float)
    if c.ndim != 3 or c.shape[1:] != (4, DEGREE + 1) or d.shape != (c.shape[0],):
        raise InputError(f"pack_trajectory: expected coeffs (m, 4, 8) and durations (m,), got {c.shape}, {d.shape}")
    rows = [[[float(x) for x in c[j, ax]] for ax in range(4)] for j in range(c.shape[0])]
    try:
        try:
            from cflib.crazyflie.mem.memory_element import MemoryElement
            from cflib.crazyflie.mem.trajectory_memory import Poly4D, TrajectoryMemory
        except ImportError:
            data = bytearray()
            for j, row in enumerate(rows):
                for values in row:
                    data += struct.pack("<ffffffff", *values)
                data += struct.pack("<f", float(d[j]))
            return bytes(data)

        class _Keep:
            """Stands in for cflib's memory handler: keeps what write_data would send."""

            data = b""

            def write(self, mem: Any, addr: int, data: bytes, flush_queue: bool = False) -> None:
                self.data = bytes(data)

        keep = _Keep()
        mem = TrajectoryMemory(id=0, type=MemoryElement.TYPE_TRAJ, size=TRAJECTORY_MEMORY_SIZE, mem_handler=keep)
        mem.trajectory = [Poly4D(float(d[j]), *(Poly4D.Poly(values) for values in row))
                          for j, row in enumerate(rows)]
        n = mem.write_data(lambda *_: None)
        if n != len(keep.data):  # pragma: no cover - cflib's own bookkeeping
            raise RuntimeError(f"cflib's write_data reported {n} bytes, wrote {len(keep.data)}")
        return keep.data
    except (OverflowError, struct.error) as exc:
        raise ExportError(f"a coefficient or duration does not fit in single precision ({exc}): "
                          "lower scale, or split the flight", pieces=int(c.shape[0]), max_error=math.nan) from None


def _packer() -> str:
    """Who packs the bytes: cflib (and its version), or the fallback."""
    try:
        import cflib.crazyflie.mem.trajectory_memory  # noqa: F401
    except ImportError:
        return "frpqp's struct layout of cflib's Poly4D.pack (cflib not installed)"
    return f"cflib {_cflib_version()}: TrajectoryMemory.write_data / Poly4D.pack"


def _memory(pieces: CrazyswarmPieces, what: str, advice: str) -> tuple[int, dict[str, Any]]:
    """Pack every vehicle's pieces, check the memory; return the bytes a vehicle and the summary entry."""
    sizes = [len(pack_trajectory(pieces.coeffs[i], pieces.durations)) for i in range(pieces.coeffs.shape[0])]
    need = max(sizes)
    m = pieces.n_pieces
    if need > TRAJECTORY_MEMORY_SIZE:
        over = need - TRAJECTORY_MEMORY_SIZE
        raise ExportError(
            f"{what} does not fit in a Crazyflie's trajectory memory: it needs {m} pieces = {need} bytes, "
            f"the memory holds {TRAJECTORY_MEMORY_SIZE} bytes ({MAX_PIECES} pieces of {POLY4D_BYTES} bytes), "
            f"{over} bytes ({m - MAX_PIECES} piece{'s' if m - MAX_PIECES != 1 else ''}) over: {advice}",
            pieces=m, max_error=float(np.max(pieces.max_error)), bytes_needed=need,
            bytes_available=TRAJECTORY_MEMORY_SIZE)
    entry = {"bytes": need, "capacity": TRAJECTORY_MEMORY_SIZE, "pieces": m, "max_pieces": MAX_PIECES,
             "free_bytes": TRAJECTORY_MEMORY_SIZE - need, "packed_by": _packer(),
             "about": "bytes of one vehicle's trajectory in the Crazyflie's trajectory memory, shared by "
                      "everything uploaded to it; upload with piece offset 0"}
    return need, entry


# --------------------------------------------------------------------------- files


def _file_names(names: Sequence[str] | None, n: int) -> list[str]:
    if names is None:
        return [f"vehicle{i}" for i in range(n)]
    names = list(names)
    if len(names) != n:
        raise InputError(f"names: expected {n} names (one per vehicle), got {len(names)}")
    safe = [re.sub(r"[^A-Za-z0-9_.-]+", "_", str(s)).strip("_.") or f"vehicle{i}"
            for i, s in enumerate(names)]
    if len(set(safe)) != n:
        raise InputError(f"names: file names must be distinct, got {safe}")
    return safe


def _write(pieces: CrazyswarmPieces, stems: list[str], directory: PathLike, summary: dict[str, Any]
           ) -> tuple[tuple[Path, ...], Path]:
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    m = pieces.n_pieces
    paths = []
    for i, stem in enumerate(stems):
        rows = np.concatenate([pieces.durations[:, None], pieces.coeffs[i].reshape(m, -1)], axis=1)
        body = "\n".join(",".join(repr(float(x)) for x in row) for row in rows)
        paths.append(write_text_atomic(f"{CRAZYSWARM_HEADER}\n{body}\n", out / f"{stem}.csv"))
    doc = {"format": "frpqp.crazyswarm", "version": VERSION, "files": [p.name for p in paths], **summary}
    return tuple(paths), write_json_atomic(doc, out / "summary.json")


def _errors_summary(pieces: CrazyswarmPieces) -> dict[str, Any]:
    return {
        "tolerance": pieces.tolerance,
        "max_position_error": float(np.max(pieces.max_error)),
        "max_position_error_by_vehicle": pieces.max_error.tolist(),
        "max_position_error_float32": float(np.max(pieces.max_error_float32)),
        "segments": [s.to_json() for s in pieces.segments],
        "about": "position errors in metres against the time-scaled trajectory, measured on "
                 f"{_ERROR_GRID} points a piece; float32: evaluated in single precision as the firmware does",
    }


def export_crazyswarm(
    sol: Any,
    directory: PathLike,
    *,
    names: Sequence[str] | None = None,
    tau: float = 1.0,
    tol: float = 1e-3,
    altitude: float | None = None,
    scale: float = 1.0,
    offset: ArrayLike | None = None,
) -> CrazyswarmExport:
    """Write one Crazyswarm ``uav_trajectory`` CSV per vehicle and a ``summary.json``.

    Parameters
    ----------
    sol : Solution
        The solution to fly.
    directory : str or os.PathLike
        Output directory (created if missing).
    names : sequence of str, optional
        File stems, one per vehicle (made safe for file names); default ``vehicle0``, ...
    tau, tol, altitude, scale, offset
        As for :func:`crazyswarm_pieces`.

    Returns
    -------
    CrazyswarmExport
        The files and the pieces, with the maximum position error of every vehicle.

    Raises
    ------
    ExportError
        More than 31 pieces for ``tol``, or more bytes than the trajectory memory holds.
    """
    pieces = crazyswarm_pieces(sol, tau=tau, tol=tol, altitude=altitude, scale=scale, offset=offset)
    stems = _file_names(names, sol.n_vehicles)
    need, memory = _memory(pieces, "the solution", "raise tol, lower K, or fly it in more uploads")
    summary = {
        "pieces": pieces.n_pieces,
        "duration": pieces.duration,
        "tau": pieces.tau,
        "scale": float(scale),
        "offset": None if offset is None else np.asarray(offset, dtype=float).tolist(),
        "altitude": None if sol.dim == 3 else (1.0 if altitude is None else float(altitude)),
        "degree": _degree(sol),
        "memory": memory,
        **_errors_summary(pieces),
    }
    paths, path = _write(pieces, stems, directory, summary)
    return CrazyswarmExport(paths, path, pieces, need)


def export_crazyswarm_sequence(
    library: Any,
    sequence: Sequence[str],
    directory: PathLike,
    *,
    hold: float = 2.0,
    tau: float = 1.0,
    tol: float = 1e-3,
    center: ArrayLike | None = None,
    altitude: float | None = None,
    scale: float = 1.0,
    offset: ArrayLike | None = None,
    names: Sequence[str] | None = None,
) -> CrazyswarmExport:
    """Write, per vehicle, one Crazyswarm trajectory for a whole sequence of formations.

    The reconfigurations of ``library`` along ``sequence`` (the group center plus
    each edge's positions), with a hovering hold of ``hold`` seconds after every
    reconfiguration but the last, as one ``uav_trajectory`` CSV per vehicle and a
    ``summary.json`` (the formations flown, every segment's start time, duration,
    pieces and error, the memory used). C2 at every join: the edges are
    rest-to-rest and each is pinned to its formations at both ends.

    Parameters
    ----------
    library : Library
        A reconfiguration library (:func:`frpqp.hybrid.library.load_library`).
    sequence : sequence of str
        Formations in turn, at least two, e.g. ``["line", "diamond", "wedge"]``. A
        step that is not a certified edge of the library is planned through its
        formation graph (the cheapest path of certified edges; each inserted
        formation is held too); a step no path reaches is an :class:`InputError`.
    directory : str or os.PathLike
        Output directory (created if missing).
    hold : float
        Hovering time between reconfigurations (s of flight; not scaled by tau).
    tau : float
        Time scale of the reconfigurations (edge time t flown at t / tau).
    tol : float
        Largest position error (m) of the refit, over the whole sequence.
    center : array_like, shape (D,), optional
        Group center; default the library's ``params["center"]`` (else the origin).
    altitude : float, optional
        Constant z (m) of a 2-D library (default 1 m).
    scale : float
        Spatial scale (e.g. 0.05 for a lab).
    offset : array_like, shape (D,), optional
        Added after scaling: flown q = offset + scale * (center + p).
    names : sequence of str, optional
        File stems, one per vehicle; default ``vehicle0``, ...

    Returns
    -------
    CrazyswarmExport
        The files, the pieces (one segment per reconfiguration and hold), the bytes
        one Crazyflie holds and the formations flown.

    Raises
    ------
    ExportError
        The sequence does not fit in a Crazyflie's trajectory memory (4096 bytes,
        31 pieces): the message gives the bytes and pieces over and what to do; or
        an edge alone needs more than 31 pieces for ``tol``.
    InputError
        An unknown or repeated formation, an unreachable step, a bad argument.
    """
    pieces, formations = crazyswarm_sequence_pieces(library, sequence, hold=hold, tau=tau, tol=tol,
                                                    center=center, altitude=altitude, scale=scale, offset=offset)
    some = next(iter(library.formations.values()))
    n, dim = some.offsets.shape
    stems = _file_names(names, n)
    holds = sum(1 for s in pieces.segments if s.kind == "hold")
    advice = ("upload fewer formations per flight (split the sequence and upload each part after the "
              "previous one ends)")
    advice += ", no holds (--hold 0: each hold takes one piece)" if holds else ""
    advice += ", a larger tol, or a library of lower K"
    path_text = " -> ".join(formations)
    need, memory = _memory(pieces, f"the sequence {path_text}", advice)
    center_used = library.params.get("center") if center is None else center
    summary = {
        "sequence": list(sequence),
        "formations": formations,
        "pieces": pieces.n_pieces,
        "duration": pieces.duration,
        "tau": pieces.tau,
        "hold": float(hold),
        "center": None if center_used is None else np.asarray(center_used, dtype=float).tolist(),
        "scale": float(scale),
        "offset": None if offset is None else np.asarray(offset, dtype=float).tolist(),
        "altitude": None if dim == 3 else (1.0 if altitude is None else float(altitude)),
        "degree": max(_degree(library.entries[e]) for e in zip(formations[:-1], formations[1:], strict=True)),
        "memory": memory,
        **_errors_summary(pieces),
    }
    paths, path = _write(pieces, stems, directory, summary)
    return CrazyswarmExport(paths, path, pieces, need, tuple(formations))


def read_crazyswarm_csv(path: PathLike) -> tuple[Array, Array]:
    """Read a ``uav_trajectory`` CSV back, as strictly as Crazyswarm's loader.

    The rows are read with the loader's own call, ``np.loadtxt(path, delimiter=",",
    skiprows=1, usecols=range(33))`` (no ``ndmin``), so whatever that loader cannot
    read is refused here too, as an :class:`InputError` instead of its
    ``IndexError``: a file of one data row (``np.loadtxt`` gives a 1-D array) or of
    fewer than 33 columns. Differences: this function also requires the exact header
    (the loader skips the first line whatever it holds), refuses a file of no data
    row (which the loader reads as an empty trajectory of duration 0), and returns
    arrays rather than ``Polynomial4D`` pieces.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    coeffs : ndarray, shape (m, 4, 8)
        x, y, z, yaw coefficients of every piece, ascending powers of local time.
    durations : ndarray, shape (m,)
    """
    try:
        with open(path, encoding="utf-8") as fh:
            header = fh.readline().strip()
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read ({exc})") from None
    if header != CRAZYSWARM_HEADER:
        raise InputError(f"{path}: not a uav_trajectory CSV (its first line must be the header)")
    import warnings

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # "Empty input file": refused below
            data = np.loadtxt(path, delimiter=",", skiprows=1, usecols=range(33))
    except (ValueError, IndexError) as exc:
        raise InputError(f"{path}: expected 33 numbers a row ({exc})") from None
    rows = data.shape[0] if data.ndim == 2 else 1
    if rows < MIN_PIECES:
        why = "cannot read one (np.loadtxt without ndmin gives a 1-D array)" if rows else "reads none as empty"
        raise InputError(f"{path}: {rows} data row{'s' if rows != 1 else ''}; Crazyswarm's uav_trajectory "
                         f"loader {why}, frpqp writes at least {MIN_PIECES}")
    return data[:, 1:].reshape(-1, 4, 8), data[:, 0]


def export_samples(
    sol: Any,
    path: PathLike,
    *,
    rate: float = 100.0,
    tau: float = 1.0,
    altitude: float | None = None,
    scale: float = 1.0,
    offset: ArrayLike | None = None,
) -> Path:
    """Write set points sampled at ``rate`` Hz to one CSV.

    Columns ``t, vehicle, x, y[, z], vx, vy[, vz], ax, ay[, az]``; times from 0 to
    ``T / tau`` inclusive (the end is always a row), rows sorted by time then vehicle.

    Parameters
    ----------
    sol : Solution
    path : str or os.PathLike
        The CSV file.
    rate : float
        Samples per second (Hz).
    tau : float
        Time scale, as for :func:`crazyswarm_pieces`.
    altitude : float, optional
        For a 2-D solution: add z columns at this constant height.
    scale : float
        Spatial scale.
    offset : array_like, shape (D,), optional
        Added to the scaled positions.

    Returns
    -------
    pathlib.Path
    """
    rate = positive_scalar(rate, "rate")
    tau = positive_scalar(tau, "tau")
    scale, off, z = _frame(sol.dim, scale, offset, altitude, want3=False)
    duration = sol.T / tau
    count = int(math.floor(duration * rate + 1e-9)) + 1
    if count > 10_000_000 // max(sol.n_vehicles, 1):
        raise InputError(
            f"rate: {rate:g} Hz over {duration:g} s for {sol.n_vehicles} vehicles is too many rows"
        )
    s = np.arange(count) / rate
    if duration - s[-1] > 1e-9 * duration:
        s = np.append(s, duration)
    p, v, a = _scaled_states(sol, s, tau, scale, off, z)  # (M, N, A)
    M, N, A = p.shape
    axes = "xyz"[:A]
    header = ",".join(["t", "vehicle", *axes, *(f"v{x}" for x in axes), *(f"a{x}" for x in axes)])
    table = np.concatenate(
        [np.repeat(s, N)[:, None], np.tile(np.arange(N), M)[:, None],
         p.reshape(M * N, A), v.reshape(M * N, A), a.reshape(M * N, A)], axis=1)
    fmt = ["%.6f", "%d"] + ["%.9g"] * (3 * A)
    lines = [header]
    row_fmt = ",".join(fmt)
    lines.extend(row_fmt % tuple(row) for row in table)
    return write_text_atomic("\n".join(lines) + "\n", path)
