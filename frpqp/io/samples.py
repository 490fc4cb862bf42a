"""Sampled set points: one CSV of t, vehicle, position, velocity and acceleration at a rate."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError
from ..numbers import positive_scalar
from ..trajectory import TrajectoryLike
from .document import write_text_atomic
from .pieces import PathLike, _frame, _scaled_states, flown_tau

__all__ = ["export_samples"]


def export_samples(
    sol: TrajectoryLike,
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
    tau = flown_tau(tau, sol.T)
    scale, off, z = _frame(sol.dim, scale, offset, altitude, want3=False)
    duration = sol.T / tau
    count = int(math.floor(duration * rate + 1e-9)) + 1
    if count > 10_000_000 // max(sol.n_vehicles, 1):
        raise InputError(f"rate: {rate:g} Hz over {duration:g} s for {sol.n_vehicles} vehicles is too many rows")
    s = np.arange(count) / rate
    if duration - s[-1] > 1e-9 * duration:
        s = np.append(s, duration)
    p, v, a = _scaled_states(sol, s, tau, scale, off, z)  # (M, N, A)
    M, N, A = p.shape
    axes = "xyz"[:A]
    header = ",".join(["t", "vehicle", *axes, *(f"v{x}" for x in axes), *(f"a{x}" for x in axes)])
    table = np.concatenate(
        [
            np.repeat(s, N)[:, None],
            np.tile(np.arange(N), M)[:, None],
            p.reshape(M * N, A),
            v.reshape(M * N, A),
            a.reshape(M * N, A),
        ],
        axis=1,
    )
    fmt = ["%.6f", "%d"] + ["%.9g"] * (3 * A)
    lines = [header]
    row_fmt = ",".join(fmt)
    lines.extend(row_fmt % tuple(row) for row in table)
    return write_text_atomic("\n".join(lines) + "\n", path)
