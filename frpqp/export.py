"""Exports a fleet can fly: Crazyswarm ``uav_trajectory`` CSV files and sampled set points.

Crazyswarm / Crazyflie
    One CSV per vehicle with the header
    ``duration,x^0,...,x^7,y^0,...,y^7,z^0,...,z^7,yaw^0,...,yaw^7`` and one row per
    polynomial piece: the piece's duration (s), then for x, y, z and yaw the eight
    coefficients in ascending powers of the local time, which starts at 0 in every
    piece (the format that ``uav_trajectory.Trajectory.loadcsv`` reads and
    ``uploadTrajectory`` sends to the firmware). Yaw is zero.

    The firmware's pieces are of degree 7. A position polynomial of degree K + 2 <= 7
    (K <= 5) fits in one piece; a higher degree (K > 5) is split into m equal pieces,
    each the degree-7 polynomial that matches position, velocity and acceleration of
    the trajectory at both of its ends (so the export is C2 and starts and ends in
    exactly the planned states) and fits it in least squares in between. m grows
    until the maximum position error, measured densely, is below the tolerance; more
    than 31 pieces (the firmware's trajectory memory) is an :class:`ExportError`.
    The error is returned and written to ``summary.json`` beside the CSV files, with
    the error of evaluating the pieces in single precision as the firmware does.

Sampled set points
    One CSV with columns ``t, vehicle, x, y[, z], vx, vy[, vz], ax, ay[, az]`` at a
    chosen rate, sorted by time then vehicle.

Both apply the group controller's time scaling: a stored trajectory p(t), t in
[0, T], is flown as q(s) = offset + scale * p(tau s), s in [0, T / tau], so velocities
scale by ``scale * tau`` and accelerations by ``scale * tau**2``.
"""

from __future__ import annotations

import math
import os
import re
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
    "CrazyswarmPieces",
    "CrazyswarmExport",
    "MAX_PIECES",
    "crazyswarm_pieces",
    "export_crazyswarm",
    "export_samples",
    "read_crazyswarm_csv",
    "evaluate_pieces",
]

Array = NDArray[np.float64]
PathLike = str | os.PathLike[str]

MAX_PIECES = 31
"""Pieces a Crazyflie's trajectory memory holds (4 KiB, 132 bytes a piece)."""

DEGREE = 7
"""Degree of the firmware's polynomial pieces."""

CRAZYSWARM_HEADER = "duration," + ",".join(f"{ax}^{k}" for ax in ("x", "y", "z", "yaw") for k in range(8))

# Least-squares nodes per piece (Chebyshev points: no Runge wiggle between them) and
# the dense grid on which the stated error is measured.
_FIT_NODES = 48
_ERROR_GRID = 256


class ExportError(InputError):
    """An export that the target cannot hold (too many pieces for the firmware).

    Attributes
    ----------
    pieces : int
        Pieces tried last.
    max_error : float
        Position error (m) they left.
    """

    def __init__(self, message: str, *, pieces: int, max_error: float) -> None:
        super().__init__(message)
        self.pieces = pieces
        self.max_error = max_error


@dataclass(frozen=True)
class CrazyswarmPieces:
    """Degree-7 pieces of every vehicle, in the Crazyswarm layout.

    Attributes
    ----------
    coeffs : ndarray, shape (N, m, 4, 8)
        Coefficients of x, y, z, yaw of every vehicle and piece, ascending powers of
        the local time (s) from the start of the piece.
    durations : ndarray, shape (m,)
        Duration of every piece (s); they add up to ``T / tau``.
    max_error : ndarray, shape (N,)
        Maximum position error of every vehicle (m), against the scaled solution,
        measured on a dense grid (256 points a piece).
    max_error_float32 : ndarray, shape (N,)
        The same, evaluating the pieces in single precision as the firmware does.
    tau : float
        Time scale: the solution's time t is flown at t / tau.
    tolerance : float
        The position tolerance (m) the number of pieces was chosen for.
    """

    coeffs: Array
    durations: Array
    max_error: Array
    max_error_float32: Array
    tau: float
    tolerance: float

    @property
    def n_pieces(self) -> int:
        """Number of pieces m."""
        return int(self.durations.size)

    @property
    def duration(self) -> float:
        """Flight time T / tau (s)."""
        return float(self.durations.sum())


@dataclass(frozen=True)
class CrazyswarmExport:
    """What :func:`export_crazyswarm` wrote.

    Attributes
    ----------
    paths : tuple of pathlib.Path
        One CSV per vehicle.
    summary : pathlib.Path
        ``summary.json``: pieces, duration, tau, tolerance and the errors.
    pieces : CrazyswarmPieces
        The pieces themselves.
    """

    paths: tuple[Path, ...]
    summary: Path
    pieces: CrazyswarmPieces

    @property
    def max_error(self) -> float:
        """Largest position error over all vehicles (m)."""
        return float(np.max(self.pieces.max_error))


# --------------------------------------------------------------------------- validation


def _frame(
    sol: Any, scale: Any, offset: Any, altitude: Any, want3: bool
) -> tuple[float, Array, float | None]:
    """Check the spatial transform; return scale, offset (D,) and the altitude (None: keep D)."""
    s = positive_scalar(scale, "scale")
    d = int(sol.dim)
    off = np.zeros(d) if offset is None else np.asarray(offset, dtype=float)
    if off.shape != (d,):
        raise InputError(f"offset: expected shape ({d},) (one entry per axis), got {off.shape}")
    if not np.all(np.isfinite(off)):
        raise InputError("offset: must be finite")
    if d == 3:
        if altitude is not None:
            raise InputError("altitude: only for 2-D solutions (this one is 3-D)")
        return s, off, None
    if d != 2:
        raise InputError(f"solution: expected a 2-D or 3-D solution, got D = {d}")
    if altitude is None:
        return s, off, (1.0 if want3 else None)
    z = float(altitude)
    if not math.isfinite(z):
        raise InputError(f"altitude: must be finite, got {altitude!r}")
    return s, off, z


def _scaled_states(sol: Any, s: Array, tau: float, scale: float, offset: Array,
                   altitude: float | None) -> tuple[Array, Array, Array]:
    """Position, velocity, acceleration (..., N, 3 or D) of the flown trajectory at times s."""
    s = np.asarray(s, dtype=float)
    # Solutions evaluate 1-D arrays of times: flatten, then restore the shape of s.
    t = np.minimum(s.ravel() * tau, sol.T)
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


def _fit(sol: Any, m: int, duration: float, tau: float, scale: float, offset: Array,
         altitude: float | None) -> Array:
    """Coefficients (N, m, 3, 8) in local time of m equal C2 pieces."""
    nodes, from_values, from_ends = _hermite_ls_operator()
    h = duration / m
    starts = h * np.arange(m)
    # End states of every piece, derivatives taken in u = local time / h.
    ends = np.linspace(0.0, duration, m + 1)
    p, v, a = _scaled_states(sol, ends, tau, scale, offset, altitude)  # (m+1, N, 3)
    left = np.stack([p[:-1], h * v[:-1], h * h * a[:-1]], axis=-1)  # (m, N, 3, 3)
    right = np.stack([p[1:], h * v[1:], h * h * a[1:]], axis=-1)
    d = np.concatenate([left, right], axis=-1)  # (m, N, 3, 6)
    y, _, _ = _scaled_states(sol, starts[:, None] + h * nodes, tau, scale, offset, altitude)  # (m, S, N, 3)
    b = np.einsum("ks,msna->nmak", from_values, y) + np.einsum("ke,mnae->nmak", from_ends, d)
    return b / h ** np.arange(DEGREE + 1)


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
    """Split a solution into the Crazyflie's degree-7 pieces.

    Parameters
    ----------
    sol : Solution
        A solution (anything with ``T``, ``dim``, ``problem`` and ``position``,
        ``velocity``, ``acceleration`` at times t).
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
        Most pieces allowed (the firmware's 31 by default).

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
    tau = positive_scalar(tau, "tau")
    tol = positive_scalar(tol, "tol")
    if isinstance(max_pieces, bool) or not isinstance(max_pieces, int) or not 1 <= max_pieces <= MAX_PIECES:
        raise InputError(f"max_pieces: expected an integer in [1, {MAX_PIECES}], got {max_pieces!r}")
    scale, off, z = _frame(sol, scale, offset, altitude, want3=True)
    duration = sol.T / tau
    degree = sol.problem.K + 2
    # A degree <= 7 trajectory is one exact piece; the refit gives it back to rounding.
    m = 1
    while True:
        coeffs = _fit(sol, m, duration, tau, scale, off, z)  # (N, m, 3, 8)
        durations = np.full(m, duration / m)
        grid = np.linspace(0.0, duration, _ERROR_GRID * m + 1)
        want, _, _ = _scaled_states(sol, grid, tau, scale, off, z)  # (M, N, 3)
        got = evaluate_pieces(coeffs, durations, grid)  # (N, M, 3)
        err = np.max(np.linalg.norm(got - want.transpose(1, 0, 2), axis=-1), axis=1)
        if np.max(err) <= tol or (degree <= DEGREE and m == 1):
            break
        if m >= max_pieces:
            worst = int(np.argmax(err))
            raise ExportError(
                f"vehicle {worst} needs more than {max_pieces} pieces for a position error below {tol:g} m "
                f"({m} pieces leave {err[worst]:.3g} m; degree-{degree} trajectory over {duration:g} s): "
                "raise tol, lower K, or fly it slower in more uploads",
                pieces=m, max_error=float(err[worst]),
            )
        m += 1
    got32 = evaluate_pieces(coeffs, durations, grid, dtype=np.float32)
    err32 = np.max(np.linalg.norm(got32 - want.transpose(1, 0, 2), axis=-1), axis=1)
    full = np.zeros(coeffs.shape[:2] + (4, DEGREE + 1))
    full[:, :, :3] = coeffs
    return CrazyswarmPieces(full, durations, err, err32, tau, tol)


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
    """
    pieces = crazyswarm_pieces(sol, tau=tau, tol=tol, altitude=altitude, scale=scale, offset=offset)
    stems = _file_names(names, sol.n_vehicles)
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    m = pieces.n_pieces
    paths = []
    for i, stem in enumerate(stems):
        rows = np.concatenate([pieces.durations[:, None], pieces.coeffs[i].reshape(m, -1)], axis=1)
        body = "\n".join(",".join(repr(float(x)) for x in row) for row in rows)
        paths.append(write_text_atomic(f"{CRAZYSWARM_HEADER}\n{body}\n", out / f"{stem}.csv"))
    summary = {
        "format": "frpqp.crazyswarm",
        "version": VERSION,
        "files": [p.name for p in paths],
        "pieces": m,
        "duration": pieces.duration,
        "tau": pieces.tau,
        "scale": float(scale),
        "offset": None if offset is None else np.asarray(offset, dtype=float).tolist(),
        "altitude": None if sol.dim == 3 else (1.0 if altitude is None else float(altitude)),
        "degree": int(sol.problem.K + 2),
        "tolerance": pieces.tolerance,
        "max_position_error": float(np.max(pieces.max_error)),
        "max_position_error_by_vehicle": pieces.max_error.tolist(),
        "max_position_error_float32": float(np.max(pieces.max_error_float32)),
        "about": "position errors in metres against the time-scaled solution, measured on "
                 f"{_ERROR_GRID} points a piece; float32: evaluated in single precision as the firmware does",
    }
    return CrazyswarmExport(tuple(paths), write_json_atomic(summary, out / "summary.json"), pieces)


def read_crazyswarm_csv(path: PathLike) -> tuple[Array, Array]:
    """Read a ``uav_trajectory`` CSV back.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    coeffs : ndarray, shape (m, 4, 8)
        x, y, z, yaw coefficients of every piece, ascending powers of local time.
    durations : ndarray, shape (m,)
    """
    text = Path(path).read_text(encoding="utf-8").splitlines()
    if not text or text[0].strip() != CRAZYSWARM_HEADER:
        raise InputError(f"{path}: not a uav_trajectory CSV (its first line must be the header)")
    try:
        rows = np.array([[float(x) for x in line.split(",")] for line in text[1:] if line.strip()])
    except ValueError as exc:
        raise InputError(f"{path}: {exc}") from None
    if rows.ndim != 2 or rows.shape[1] != 33:
        raise InputError(f"{path}: expected 33 columns a row, got shape {rows.shape}")
    return rows[:, 1:].reshape(-1, 4, 8), rows[:, 0]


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
    scale, off, z = _frame(sol, scale, offset, altitude, want3=False)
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
