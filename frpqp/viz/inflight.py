"""The figure of a flight that replans: flown paths with the replans marked, separation and clearance over time.

:func:`plot_inflight` draws an :class:`~frpqp.hybrid.inflight.InflightRun` (from
:func:`frpqp.hybrid.inflight.simulate_inflight` or the paper's experiment with events): the
flown paths (the horizontal plane), the zones with the time they appeared, a marker where the
group was at every replan that changed the plan (replanned, fallback, failed), and beside it
the flown minimum separation against eps and eps minus the tracking bound, and the clearance
to the zones. A second run (the same flight without replanning) is drawn in grey beside it.
Written to a file, never shown; needs the ``plot`` extra.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import InputError
from ._common import PathLike, _colors, _figure, _save, _target

try:
    from matplotlib.patches import Circle
except ImportError as _exc:  # pragma: no cover - exercised only without matplotlib
    from ..errors import PlotDependencyError

    raise PlotDependencyError("frpqp.viz needs matplotlib: pip install 'frpqp[plot]'") from _exc

__all__ = ["plot_inflight"]

_MARKERS = {"replanned": ("o", "replanned"), "fallback": ("X", "fallback (brake and hold)"), "failed": ("!", "failed")}


def plot_inflight(run: Any, path: PathLike, *, compare: Any = None, title: str | None = None) -> Any:
    """Draw a flight that replans (and, optionally, the same flight without replanning).

    Parameters
    ----------
    run : InflightRun
    path : str or os.PathLike
        Output file; the format follows the suffix.
    compare : InflightRun, optional
        Another flight of the same group (e.g. ``replan=False``), drawn in grey.
    title : str, optional

    Returns
    -------
    pathlib.Path
    """
    for name, r in (("run", run), ("compare", compare)):
        if r is not None and not all(hasattr(r, a) for a in ("actual", "separation", "replans", "zones")):
            raise InputError(f"{name}: expected an InflightRun, got {type(r).__name__}")
    out = _target(path)
    fig = _figure(12.0, 5.0)
    ax, ax_sep = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.1, 1.0]})
    n = run.actual.shape[1]
    colors = _colors(n)
    if compare is not None:
        for i in range(n):
            ax.plot(compare.actual[:, i, 0], compare.actual[:, i, 1], color="0.7", lw=1.0, ls="--")
        ax.plot([], [], color="0.7", ls="--", label="without replanning")
    for i in range(n):
        ax.plot(run.actual[:, i, 0], run.actual[:, i, 1], color=colors[i], lw=1.6, label=f"vehicle {i}")
        ok = np.flatnonzero(np.isfinite(run.actual[:, i, 0]))
        if ok.size:
            ax.plot(*run.actual[ok[0], i, :2], "o", color=colors[i], ms=5, mfc="white")
            ax.plot(*run.actual[ok[-1], i, :2], "s", color=colors[i], ms=5)
    for t_zone, zone in run.zones:
        c = np.asarray(zone.center, dtype=float)
        ax.add_patch(Circle((c[0], c[1]), float(zone.radius), facecolor="tab:red", alpha=0.25, edgecolor="tab:red"))
        ax.annotate(f"zone at {t_zone:.3g} s", (c[0], c[1]), ha="center", va="center", fontsize=8)
    for status, (marker, label) in _MARKERS.items():
        times = [r.time for r in run.replans if r.status == status]
        if not times:
            continue
        k = np.clip(np.searchsorted(run.t, times), 0, len(run.t) - 1)
        pts = run.actual[k].reshape(-1, run.actual.shape[-1])
        ax.plot(pts[:, 0], pts[:, 1], marker if marker != "!" else "^", ls="", color="k", ms=5, label=label)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(fontsize=7, loc="best")
    ax.set_title(title or "flown paths, replans marked")

    ax_sep.plot(run.t, run.separation, color="tab:blue", label="flown min separation")
    ax_sep.axhline(run.eps, color="k", lw=1.0, label="eps")
    ax_sep.axhline(run.eps - run.tracking_bound, color="k", lw=1.0, ls=":", label="eps - tracking bound")
    if compare is not None:
        ax_sep.plot(compare.t, compare.separation, color="0.6", ls="--", label="without replanning")
    ax_sep.set_xlabel("t (s)")
    ax_sep.set_ylabel("separation (m)")
    if run.zones:
        ax_c = ax_sep.twinx()
        clear = np.where(np.isfinite(run.clearance), run.clearance, np.nan)
        ax_c.plot(run.t, clear, color="tab:red", label="clearance to the zones")
        if compare is not None:
            other = np.where(np.isfinite(compare.clearance), compare.clearance, np.nan)
            ax_c.plot(compare.t, other, color="tab:red", alpha=0.4, ls="--", label="clearance, without replanning")
        ax_c.axhline(0.0, color="tab:red", lw=0.8, ls=":")
        ax_c.set_ylabel("clearance (m)", color="tab:red")
        ax_c.legend(fontsize=7, loc="lower right")
    for r in run.replans:
        if r.status in ("replanned", "fallback", "failed"):
            ax_sep.axvline(r.time, color="0.85", lw=0.6, zorder=0)
    ax_sep.legend(fontsize=7, loc="upper right")
    ax_sep.set_title("separation and clearance over time (grey lines: replans that changed the plan)")
    return _save(fig, out)
