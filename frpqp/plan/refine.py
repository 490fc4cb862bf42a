"""Where the loop adds rows and moves them: an iterate's dips and broken bounds, as row times.

The loop of :mod:`frpqp.plan.scp` grows its :class:`~frpqp.plan.rows.Rows` with these:
:func:`follow_dips` moves each pair's moving rows to the dips an iterate's screen found,
:func:`settle` adds static rows where a settled iterate is still infeasible on the grid,
and :func:`refine` adds them where the exact certificate found a bound broken.
"""

from __future__ import annotations

import numpy as np

from ..arrays import Array
from ..problem import Problem
from ..trajectory import Trajectory
from .certificate import Checks, obstacle_dips, pair_dips, separation_series
from .rows import DIPS, Rows
from .screening import Screen

__all__ = ["follow_dips", "refine", "settle"]


def settle(rows: Rows, cand: Array, screen: Screen, eps: float) -> int:
    """Rows where a settled iterate is still infeasible on the grid; how many were added.

    A limit or region broken between samples, or iterates that alternate between
    linearisations: rows at the worst grid times (limits, regions) and at the violating
    dips (pairs) settle both.

    Parameters
    ----------
    rows : Rows
        The loop's rows (grown in place).
    cand : ndarray of int, shape (P, 2)
        The pairs the screen was computed for.
    screen : Screen
        The grid's screen of the settled iterate.
    eps : float
        The separation bound.
    """
    bad = screen.pair_min < eps
    owner = rows.index_of(cand[bad])
    ok = owner >= 0
    grow = rows.add("sep", np.repeat(owner[ok], DIPS), screen.dips[bad][ok].ravel())
    for kind, owners, times in screen.over:
        grow += rows.add(kind, owners, times)
    return grow


def follow_dips(rows: Rows, pairs: Array, dips: Array, previous: Array) -> Array:
    """Moving-row times (P_rows, n_moving) from dips (P, DIPS) found for ``pairs``; others keep theirs.

    Each dip gets rows at the dip and at ``rows.spread`` around it, so that a dip
    that shifts a little in the next iterate still meets a half-space.

    Parameters
    ----------
    rows : Rows
        The loop's rows.
    pairs : ndarray of int, shape (P, 2)
        The pairs whose dips were found (those without rows are left out).
    dips : ndarray, shape (P, DIPS)
        Their dips' normalised times.
    previous : ndarray, shape (P_rows, n_moving)
        The moving-row times so far (not written to).
    """
    out = np.array(previous, dtype=float).reshape(len(rows.pairs), rows.n_moving)
    idx = rows.index_of(pairs)
    ok = idx >= 0
    if not ok.all():
        idx, dips = idx[ok], dips[ok]
    out[idx] = (dips[:, :, None] + rows.spread).reshape(-1, rows.n_moving)
    return out


def refine(rows: Rows, problem: Problem, ch: Checks, traj: Trajectory) -> int:
    """Add rows where bounds are violated; return how many were added.

    A violating pair gets a row at every dip of its distance below eps (1 + 1e-4),
    not only at its worst one, so one round usually settles it.

    Parameters
    ----------
    rows : Rows
        The loop's rows (grown in place).
    problem : Problem
        The instance.
    ch : Checks
        The exact certificate's records of the iterate.
    traj : Trajectory
        The iterate.
    """
    T = problem.T
    added = 0
    sep = ch.separation
    bad = np.flatnonzero(sep.value < problem.eps)
    if bad.size:
        pairs = sep.index[bad]
        added += rows.add_pairs(pairs)
        idx, x = pair_dips(separation_series(traj), pairs, problem.eps * (1.0 + 1e-4))
        owner = rows.index_of(pairs)
        added += rows.add(
            "sep", np.concatenate([owner, owner[idx]]), np.concatenate([sep.time[bad] / T, (x + 1.0) / 2.0])
        )
    for limit, e in ((problem.v_max, ch.speed), (problem.a_max, ch.accel)):
        if limit is not None and np.any(e.value > limit):
            over = np.flatnonzero(e.value > limit)
            added += rows.add("lim", over, e.time[over] / T)
    reg_bad = np.flatnonzero(ch.region.value > 0)
    if reg_bad.size:
        added += rows.add("reg", reg_bad, ch.region.time[reg_bad] / T)
    obs_bad = np.flatnonzero(ch.obstacle.value < 0)
    if obs_bad.size:  # obstacle pairs (q = i M + k): rows at the worst time and at every dip inside
        idx, x = obstacle_dips(traj, obs_bad, 1.0 + 1e-4)
        added += rows.add(
            "obs",
            np.concatenate([obs_bad, obs_bad[idx]]),
            np.concatenate([ch.obstacle.time[obs_bad] / T, (x + 1.0) / 2.0]),
        )
    return added
