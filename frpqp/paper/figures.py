"""Figures of the paper's experiment, written to files (matplotlib, Agg backend).

- :func:`figure5`: desired and actual position against time, per vehicle and axis,
  with a vertical line at every mode switch (the paper's Figure 5);
- :func:`figure6`: desired and actual xy paths, one panel per reconfiguration
  (the paper's Figure 6), with UAV1's safety rectangle;
- :func:`state_diagram`: the automaton's modes and transitions, the visited ones drawn bold.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import PlotDependencyError
from . import instance as paper
from .run import ExperimentRecord

__all__ = ["figure5", "figure6", "state_diagram", "all_figures"]


def _pyplot() -> Any:
    try:
        import matplotlib
    except ImportError as exc:
        raise PlotDependencyError(
            "the paper's figures need matplotlib: pip install 'frpqp[plot]' (or run frpqp paper --no-figures)"
        ) from exc

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _names(n: int) -> list[str]:
    return list(paper.vehicles) if n == len(paper.vehicles) else [f"vehicle {i + 1}" for i in range(n)]


def figure5(rec: ExperimentRecord, path: str | os.PathLike[str]) -> Path:
    """Desired (dashed) and actual (solid) positions against time; vertical lines at switches.

    Parameters
    ----------
    rec : ExperimentRecord
    path : path-like
        Output file (the format follows the extension).

    Returns
    -------
    Path
    """
    plt = _pyplot()
    _, n, d = rec.actual.shape
    names = _names(n)
    fig, axes = plt.subplots(n, d, figsize=(5 * d, 2.0 * n), sharex=True, squeeze=False)
    for i in range(n):
        for k in range(d):
            ax = axes[i, k]
            ax.plot(rec.t, rec.desired[:, i, k], "--", color="tab:blue", lw=1.2, label="desired")
            ax.plot(rec.t, rec.actual[:, i, k], "-", color="tab:red", lw=0.8, label="actual")
            for t_sw, _, _ in rec.switches:
                ax.axvline(t_sw, color="0.6", lw=0.6)
            ax.set_ylabel(f"{names[i]}\n{'xyz'[k]} (m)", fontsize=8)
    for k in range(d):
        axes[-1, k].set_xlabel("t (s)")
    axes[0, 0].legend(loc="upper right", fontsize=7)
    fig.suptitle(f"Desired and actual positions ({rec.communication}); grey lines: mode switches")
    fig.tight_layout()
    return _save(fig, path)


def _save(fig: Any, path: str | os.PathLike[str]) -> Path:
    """Write ``fig`` to ``path`` (parents created) and free it."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    _pyplot().close(fig)
    return out


def figure6(rec: ExperimentRecord, path: str | os.PathLike[str]) -> Path:
    """Desired and actual xy paths during each reconfiguration, with UAV1's safety rectangle.

    Parameters
    ----------
    rec : ExperimentRecord
        The experiment (:func:`frpqp.paper.experiment`).
    path : str or os.PathLike
        The image file written.
    """
    return _save(_figure6(rec), path)


def _figure6(rec: ExperimentRecord) -> Any:
    """The figure of :func:`figure6`, not yet saved: one panel per reconfiguration, all the same size."""
    plt = _pyplot()
    group = np.where((rec.vehicle_modes == rec.vehicle_modes[:, :1]).all(axis=1), rec.vehicle_modes[:, 0], -1)
    visited = [m for m in rec.modes if m.startswith("reconf:")]
    cols = max(1, min(2, len(visited)))
    rows = max(1, int(np.ceil(len(visited) / cols)))
    fig, axes = plt.subplots(rows, cols, figsize=(5.5 * cols, 4.5 * rows), squeeze=False)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    names = _names(rec.actual.shape[1])
    lo, hi = paper.region.lower, paper.region.upper
    for ax in axes.ravel()[len(visited) :]:
        ax.axis("off")
    for ax, mode in zip(axes.ravel(), visited, strict=False):
        sel = group == rec.automaton.modes.index(mode)
        for i in range(rec.actual.shape[1]):
            c = colors[i % len(colors)]
            ax.plot(rec.desired[sel, i, 0], rec.desired[sel, i, 1], "--", color=c, lw=1.2)
            ax.plot(rec.actual[sel, i, 0], rec.actual[sel, i, 1], "-", color=c, lw=0.8, label=names[i])
            if sel.any():
                first = np.argmax(sel)
                last = len(sel) - 1 - np.argmax(sel[::-1])
                ax.plot(*rec.desired[first, i], "o", color=c, ms=4)
                ax.plot(*rec.desired[last, i], "s", color=c, ms=4)
        ax.add_patch(plt.Rectangle(lo, *(hi - lo), fill=False, ec="k", lw=0.8, ls=":"))
        ax.set_title(mode.removeprefix("reconf:"), fontsize=10)
        ax.set_aspect("equal", adjustable="datalim")  # equal scales, every panel the same size
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
    axes.ravel()[0].legend(fontsize=7, loc="best")
    fig.suptitle("xy paths per reconfiguration (dashed desired, solid actual; dotted: UAV1's rectangle)")
    fig.tight_layout()
    return fig


def state_diagram(rec: ExperimentRecord, path: str | os.PathLike[str]) -> Path:
    """Draw keeping modes on a circle, reconfiguration modes between them; visited transitions bold.

    Parameters
    ----------
    rec : ExperimentRecord
        The experiment (:func:`frpqp.paper.experiment`).
    path : str or os.PathLike
        The image file written.
    """
    plt = _pyplot()
    aut = rec.automaton
    forms = aut.formations
    ang = np.pi / 2 - 2 * np.pi * np.arange(len(forms)) / len(forms)
    pos = {f: 3.0 * np.array([np.cos(a), np.sin(a)]) for f, a in zip(forms, ang, strict=True)}
    visited = set(zip(rec.modes[:-1], rec.modes[1:], strict=True))
    fig, ax = plt.subplots(figsize=(7, 7))
    for f in forms:
        ax.add_patch(plt.Circle(pos[f], 0.6, fc="#dde8f5", ec="k"))
        ax.text(*pos[f], f"keep:\n{f}", ha="center", va="center", fontsize=9)
    for a, b in aut.edges:
        pa, pb = pos[a], pos[b]
        normal = np.array([-(pb - pa)[1], (pb - pa)[0]])
        normal /= np.linalg.norm(normal)
        mid = 0.5 * (pa + pb) + 0.35 * normal  # a -> b and b -> a on either side
        seen = (f"keep:{a}", f"reconf:{a}->{b}") in visited
        lw, color = (2.2, "tab:red") if seen else (0.9, "0.4")
        for s, e in ((pa, mid), (mid, pb)):
            u = (e - s) / np.linalg.norm(e - s)
            ax.annotate(
                "",
                xy=e - 0.6 * u * (e is pb),
                xytext=s + 0.6 * u * (s is pa),
                arrowprops=dict(arrowstyle="->", lw=lw, color=color),
            )
        ax.text(
            *mid,
            f"reconf:\n{a}->{b}",
            ha="center",
            va="center",
            fontsize=6.5,
            color=color,
            bbox=dict(boxstyle="round", fc="white", ec=color, lw=0.6),
        )
    ax.set_xlim(-4.2, 4.2)
    ax.set_ylim(-4.2, 4.2)
    ax.set_aspect("equal")
    ax.axis("off")
    switches = sum(1 for e in rec.log if e.kind == "switch")
    held = sum(1 for e in rec.log if e.kind == "held")
    if rec.communication == "sync":
        how = "synchronous: one group automaton sees every delta"
    else:
        own = sum(1 for e in rec.log if e.kind == "vehicle-switch")
        how = f"asynchronous: one automaton per vehicle over a lossy, delayed channel; {own} vehicle switches"
    ax.set_title(
        "Hybrid automaton: guards = all vehicles in their balls and the command present\n"
        f"{how}\n(red: transitions taken in this run: {switches} group switches, {held} held, "
        f"run {rec.status})",
        fontsize=9,
    )
    return _save(fig, path)


def all_figures(rec: ExperimentRecord, directory: str | os.PathLike[str] = "out") -> list[Path]:
    """Write Figures 5, 6 and the state diagram into ``directory``; return their paths.

    Parameters
    ----------
    rec : ExperimentRecord
        The experiment (:func:`frpqp.paper.experiment`).
    directory : str or os.PathLike, default "out"
        Where the files go.
    """
    d = Path(directory)
    tag = rec.communication
    return [
        figure5(rec, d / f"figure5_{tag}.png"),
        figure6(rec, d / f"figure6_{tag}.png"),
        state_diagram(rec, d / f"automaton_{tag}.png"),
    ]
