"""Exports a fleet can fly: Crazyswarm ``uav_trajectory`` CSV files (this module) and sampled set points.

The pieces are fitted in :mod:`frpqp.io.pieces`, sequences assembled in :mod:`frpqp.io.sequence`,
the bytes counted in :mod:`frpqp.io.memory`; set points are :mod:`frpqp.io.samples`.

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

import errno
import json
import os
import re
import shutil
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError
from ..plan.certificate import certify
from ..solution import Solution
from .document import VERSION, encode_number, write_json_atomic, write_text_atomic
from .memory import _memory
from .pieces import (
    _ERROR_GRID,
    CRAZYSWARM_HEADER,
    MIN_PIECES,
    Array,
    CrazyswarmPieces,
    PathLike,
    _degree,
    crazyswarm_pieces,
)
from .sequence import crazyswarm_sequence_pieces

__all__ = ["CrazyswarmExport", "export_crazyswarm", "export_crazyswarm_sequence", "read_crazyswarm_csv"]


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


# --------------------------------------------------------------------------- files


def _file_names(names: Sequence[str] | None, n: int) -> list[str]:
    if names is None:
        return [f"vehicle{i}" for i in range(n)]
    names = list(names)
    if len(names) != n:
        raise InputError(f"names: expected {n} names (one per vehicle), got {len(names)}")
    safe = [re.sub(r"[^A-Za-z0-9_.-]+", "_", str(s)).strip("_.") or f"vehicle{i}" for i, s in enumerate(names)]
    if len(set(safe)) != n:
        raise InputError(f"names: file names must be distinct, got {safe}")
    return safe


def _write(
    pieces: CrazyswarmPieces, stems: list[str], directory: PathLike, summary: dict[str, Any]
) -> tuple[tuple[Path, ...], Path]:
    """Write the set all or nothing: staged in a hidden folder, checked, then moved in; summary.json last.

    A file that an earlier export into the same folder wrote and ``summary.json`` listed, but this
    export does not write (fewer vehicles), is removed: the folder holds the set summary.json lists.
    Errors name the user's paths, never the staging ones.
    """
    out = Path(directory)
    if out.exists() and not out.is_dir():
        raise NotADirectoryError(errno.ENOTDIR, os.strerror(errno.ENOTDIR), str(out))
    names = [f"{stem}.csv" for stem in stems]
    for name in [*names, "summary.json"]:
        if (out / name).is_dir():
            raise IsADirectoryError(errno.EISDIR, os.strerror(errno.EISDIR), str(out / name))
    stale = [out / f for f in _listed(out / "summary.json") if f not in names]
    out.mkdir(parents=True, exist_ok=True)
    m = pieces.n_pieces
    doc = {"format": "frpqp.crazyswarm", "version": VERSION, "files": names, **summary}
    stage = Path(tempfile.mkdtemp(dir=out, prefix=".frpqp-export."))
    try:
        for i, name in enumerate(names):
            rows = np.concatenate([pieces.durations[:, None], pieces.coeffs[i].reshape(m, -1)], axis=1)
            body = "\n".join(",".join(repr(float(x)) for x in row) for row in rows)
            write_text_atomic(f"{CRAZYSWARM_HEADER}\n{body}\n", stage / name)
        write_json_atomic(doc, stage / "summary.json")
        for name in [*names, "summary.json"]:
            try:
                os.replace(stage / name, out / name)
            except OSError as exc:
                raise type(exc)(exc.errno, exc.strerror or str(exc), str(out / name)) from None
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    for path in stale:
        if path.is_file():
            path.unlink()
    return tuple(out / name for name in names), out / "summary.json"


def _listed(summary: Path) -> list[str]:
    """The CSV files a previous export's summary.json lists (none if there is no readable one)."""
    try:
        files = json.loads(summary.read_text(encoding="utf-8")).get("files", [])
    except (OSError, ValueError, AttributeError):
        return []
    return [f for f in files if isinstance(f, str) and f.endswith(".csv") and Path(f).name == f]


def _flown(traj: Any, what: str) -> Any:
    """The certificate of what is flown, computed anew from the coefficients (a stored one is not trusted).

    The flown trajectory is ``offset + scale (center + p(tau t))``: time scaling and translation keep
    every distance, the spatial scale multiplies them, so the claims of summary.json are this
    certificate's, scaled. One that does not hold is refused: no claim is made for it.
    """
    cert = certify(traj)
    if not cert.holds:
        raise InputError(
            f"{what} does not hold its bounds when certified anew ({'; '.join(cert.describe().splitlines()[:-1])}); "
            "refusing to export a flight that is not certified"
        )
    return cert


def _separation(eps: float, ellipsoid: Any, certs: list[Any], scale: float, max_error: float) -> dict[str, Any]:
    """What the flown files keep of the certified separation, scaled: eps, the norm, the minima, the refit's share.

    The pieces move each vehicle by at most ``max_error`` from the certified trajectory, so a
    pair's distance in the flown files is at least the certified minimum less twice that
    (less twice that over the smallest axis scale, in the ellipsoid norm).
    """
    shrink = 1.0 if ellipsoid is None else float(min(ellipsoid))
    separation = scale * min(float(c.min_separation) for c in certs)
    clearance = min(float(getattr(c, "obstacle_clearance", float("inf"))) for c in certs)
    return {
        "eps": scale * float(eps),
        "ellipsoid": None if ellipsoid is None else [float(x) for x in ellipsoid],
        "certified_min_separation": encode_number(separation),
        "flown_min_separation_at_least": encode_number(separation - 2.0 * max_error / shrink),
        "certified_obstacle_clearance": encode_number(scale * clearance),
        "verified": "certified anew from the exported coefficients when exporting (a stored certificate is not "
        "trusted); time scaling, the center and the offset keep distances, --scale multiplies them",
    }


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
    sol: Solution,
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
        "separation": _separation(
            sol.problem.eps,
            sol.problem.ellipsoid,
            [_flown(sol, "the solution")],
            float(scale),
            float(np.max(pieces.max_error)),
        ),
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
        A reconfiguration library (:func:`frpqp.io.load_library`).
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
    pieces, formations = crazyswarm_sequence_pieces(
        library, sequence, hold=hold, tau=tau, tol=tol, center=center, altitude=altitude, scale=scale, offset=offset
    )
    some = next(iter(library.formations.values()))
    n, dim = some.offsets.shape
    stems = _file_names(names, n)
    holds = sum(1 for s in pieces.segments if s.kind == "hold")
    advice = "upload fewer formations per flight (split the sequence and upload each part after the previous one ends)"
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
        "separation": _separation(
            library.params["eps"],
            library.params.get("ellipsoid"),
            [
                _flown(library.entries[e], f"edge {e[0]} -> {e[1]}")
                for e in zip(formations[:-1], formations[1:], strict=True)
            ],
            float(scale),
            float(np.max(pieces.max_error)),
        ),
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
        raise InputError(
            f"{path}: {rows} data row{'s' if rows != 1 else ''}; Crazyswarm's uav_trajectory "
            f"loader {why}, frpqp writes at least {MIN_PIECES}"
        )
    return data[:, 1:].reshape(-1, 4, 8), data[:, 0]
