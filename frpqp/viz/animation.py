"""Animations of FRP solutions: a GIF of the reconfiguration, written to a file (never shown).

Each vehicle carries a disc of radius eps / 2 in 2-D: discs that never overlap mean the
separation holds. Needs the ``plot`` extra (``pip install 'frpqp[plot]'``).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib import animation
from matplotlib.lines import Line2D
from matplotlib.patches import Circle

from ..solution import Solution
from . import MAX_FRAMES
from ._common import (
    PathLike,
    _aspect_3d,
    _check_solution,
    _colors,
    _draw_regions,
    _figure,
    _names,
    _samples,
    _target,
)

__all__ = ["animate"]


def animate(
    sol: Solution,
    path: PathLike,
    *,
    frames: int = 60,
    fps: int = 15,
    names: Sequence[str] | None = None,
    trail: bool = True,
    dpi: int = 80,
) -> Path:
    """Write a GIF of the reconfiguration (matplotlib's PillowWriter).

    In 2-D every vehicle carries a disc of radius eps / 2: the separation holds
    exactly when no two discs overlap. Region boxes are drawn; the time is shown.

    Parameters
    ----------
    sol : Solution
    path : str or os.PathLike
        Output ``.gif`` file.
    frames : int
        Frames over [0, T] (both ends included).
    fps : int
        Frames per second of the GIF.
    names : sequence of str, optional
        Vehicle names for the legend.
    trail : bool
        Draw each vehicle's path so far.
    dpi : int
        Resolution.

    Returns
    -------
    pathlib.Path
    """
    _check_solution(sol)
    frames = _samples(frames, "frames", maximum=MAX_FRAMES)
    fps = _samples(fps, "fps", minimum=1)
    dpi = _samples(dpi, "dpi", minimum=10)
    out = _target(path, suffixes=["gif"])
    n, dim = sol.n_vehicles, sol.dim
    labels = _names(names, n)
    colors = _colors(n)
    t = np.linspace(0.0, sol.T, frames)
    dense = np.linspace(0.0, sol.T, max(4 * frames, 200))
    p = np.asarray(sol.position(t))
    pd = np.asarray(sol.position(dense))
    eps = sol.problem.eps
    three_d = dim == 3
    fig = _figure(6.4, 6.0)
    ax: Any = fig.add_subplot(**({"projection": "3d"} if three_d else {}))
    lo = pd.reshape(-1, dim).min(axis=0) - 0.5 * eps
    hi = pd.reshape(-1, dim).max(axis=0) + 0.5 * eps
    for r in sol.problem.regions:
        lo, hi = np.minimum(lo, r.lower), np.maximum(hi, r.upper)
    pad = 0.05 * (hi - lo)
    ax.set_xlim(lo[0] - pad[0], hi[0] + pad[0])
    ax.set_ylim(lo[1] - pad[1], hi[1] + pad[1])
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    handles = _draw_regions(ax, sol, colors, labels, three_d)
    if three_d:
        ax.set_zlim(lo[2] - pad[2], hi[2] + pad[2])
        ax.set_zlabel("z (m)")
        _aspect_3d(ax, np.stack([lo, hi]))
        dots = ax.scatter(*p[0].T, c=colors, s=40, depthshade=False)
        trails = [ax.plot([], [], [], color=colors[i], lw=1.0, alpha=0.7)[0] for i in range(n)]
        ax.plot(*p[-1].T, ls="", marker="s", mfc="none", mec="0.4")
    else:
        ax.set_aspect("equal")
        ax.grid(True, alpha=0.3)
        ax.plot(*p[-1].T, ls="", marker="s", ms=5, mfc="none", mec="0.4")
        discs = [
            Circle(tuple(p[0, i]), eps / 2, facecolor=colors[i], alpha=0.25, edgecolor=colors[i]) for i in range(n)
        ]
        for disc in discs:
            ax.add_patch(disc)
        dots = ax.scatter(*p[0].T, c=colors, s=18, zorder=4)
        trails = [ax.plot([], [], color=colors[i], lw=1.0, alpha=0.7)[0] for i in range(n)]
        handles.append(
            Line2D(
                [], [], marker="o", ls="", ms=10, mfc="0.8", mec="0.5", alpha=0.6, label=f"eps/2 = {eps / 2:g} m disc"
            )
        )
    ax.scatter(*p[0].T, s=30, facecolors="none", edgecolors=colors, linewidths=1.0, zorder=3)
    handles.append(Line2D([], [], marker="o", ls="", mfc="none", mec="0.4", label="start"))
    handles.append(Line2D([], [], marker="s", ls="", mfc="none", mec="0.4", label="goal"))
    if n <= 10:
        dots_legend = [Line2D([], [], marker="o", ls="", color=colors[i], label=labels[i]) for i in range(n)]
        handles = dots_legend + handles
    fig.legend(handles=handles, loc="outside lower center", ncols=min(4, len(handles)), fontsize=8, frameon=False)
    clock = ax.set_title("")

    def draw(k: int) -> None:
        upto = dense <= t[k]
        for i, line in enumerate(trails):
            seg = pd[upto, i] if trail else pd[:0, i]
            if three_d:
                line.set_data_3d(*seg.T)
            else:
                line.set_data(*seg.T)
        if three_d:
            dots._offsets3d = tuple(p[k].T)  # the public 3-D scatter API has no setter
        else:
            dots.set_offsets(p[k])
            for i, disc in enumerate(discs):
                disc.center = tuple(p[k, i])
        clock.set_text(f"t = {t[k]:5.1f} s of {sol.T:g} s")

    # Lay the figure out once: constrained layout would redo it on every frame.
    draw(0)
    fig.draw_without_rendering()
    fig.set_layout_engine("none")
    writer = animation.PillowWriter(fps=fps)
    with writer.saving(fig, str(out), dpi):
        for k in range(frames):
            draw(k)
            writer.grab_frame()
    return out
