"""Degree-7 pieces for the Crazyflie: fitting a trajectory into the firmware's polynomials, evaluating them as it does.

See :mod:`frpqp.io.crazyswarm` for the format, the two-row rule and the duration grid.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..arrays import Array
from ..errors import ExportError, InputError
from ..numbers import count, positive_scalar
from ..poly import horner
from ..trajectory import TrajectoryLike

__all__ = [
    "ExportError",
    "CrazyswarmSegment",
    "CrazyswarmPieces",
    "MAX_PIECES",
    "MIN_PIECES",
    "POLY4D_BYTES",
    "TRAJECTORY_MEMORY_SIZE",
    "DEGREE",
    "CRAZYSWARM_HEADER",
    "crazyswarm_pieces",
    "evaluate_pieces",
]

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
        return {
            "kind": self.kind,
            "name": self.name,
            "start": self.start,
            "duration": self.duration,
            "first_piece": self.first_piece,
            "pieces": self.n_pieces,
            "max_position_error": self.max_error,
        }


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


# --------------------------------------------------------------------------- validation


def _frame(
    dim: int, scale: Any, offset: Any, altitude: Any, want3: bool, what: str = "solution"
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


def _degree(traj: TrajectoryLike) -> int:
    """Degree of the position polynomials of a solution or a library edge."""
    problem = getattr(traj, "problem", None)
    if problem is not None:
        return int(problem.K) + 2
    return int(np.shape(traj.pos_coeffs)[-1]) - 1


def _scaled_states(
    sol: TrajectoryLike, s: Array, tau: float, scale: float, offset: Array, altitude: float | None
) -> tuple[Array, Array, Array]:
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
    return (
        np.concatenate([p, zero + altitude], axis=-1),
        np.concatenate([v, zero], axis=-1),
        np.concatenate([a, zero], axis=-1),
    )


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


def _fit(
    traj: TrajectoryLike,
    breaks: Array,
    tau: float,
    scale: float,
    offset: Array,
    altitude: float | None,
    pin: tuple[Array, Array] | None = None,
) -> Array:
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
    y, _, _ = _scaled_states(traj, breaks[:-1, None] + h[:, None] * nodes, tau, scale, offset, altitude)  # (m, S, N, 3)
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


def _fit_segment(
    traj: TrajectoryLike,
    tau: float,
    tol: float,
    scale: float,
    offset: Array,
    altitude: float | None,
    *,
    min_pieces: int,
    max_pieces: int,
    pin: tuple[Array, Array] | None = None,
    what: str = "the trajectory",
) -> tuple[Array, Array, Array, Array]:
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
                pieces=m,
                max_error=float(err[worst]),
            )
        m += 1
    err32 = _position_error(coeffs, durations, grid, want, np.float32)
    return coeffs, durations, err, err32


MIN_FLIGHT = 1e-3
"""Shortest flown duration (s) of an exported trajectory: T / tau below it is no flight (and overflows)."""


def flown_tau(tau: Any, T: float, what: str = "the solution") -> float:
    """``tau`` as a positive float whose flown duration T / tau lies in [MIN_FLIGHT, 2^22 s]; else name tau."""
    tau = positive_scalar(tau, "tau")
    flown = float(T) / tau
    if not MIN_FLIGHT <= flown <= _MAX_FLIGHT:
        lo, hi = float(T) / _MAX_FLIGHT, float(T) / MIN_FLIGHT
        raise InputError(
            f"tau: {tau:g} flies {what} ({float(T):g} s) in {flown:.3g} s; the flown duration must lie in "
            f"[{MIN_FLIGHT:g}, {_MAX_FLIGHT:g}] s, so tau in [{lo:.3g}, {hi:.3g}]"
        )
    return tau


def _check_pieces_args(tau: Any, tol: Any, max_pieces: Any) -> tuple[float, float]:
    tau = positive_scalar(tau, "tau")
    tol = positive_scalar(tol, "tol")
    count(max_pieces, "max_pieces", MIN_PIECES, MAX_PIECES)
    return tau, tol


def _with_yaw(coeffs: Array) -> Array:
    """(N, m, 3, 8) -> (N, m, 4, 8) with a zero yaw."""
    full = np.zeros(coeffs.shape[:2] + (4, DEGREE + 1))
    full[:, :, :3] = coeffs
    return full


def crazyswarm_pieces(
    sol: TrajectoryLike,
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
    tau = flown_tau(tau, sol.T)
    scale, off, z = _frame(sol.dim, scale, offset, altitude, want3=True)
    coeffs, durations, err, err32 = _fit_segment(
        sol, tau, tol, scale, off, z, min_pieces=MIN_PIECES, max_pieces=max_pieces, what="the solution"
    )
    seg = CrazyswarmSegment(
        "solution", "solution", 0.0, float(durations.sum()), 0, int(durations.size), float(np.max(err))
    )
    return CrazyswarmPieces(_with_yaw(coeffs), durations, err, err32, tau, tol, (seg,))
