"""What the figures and the animation share: a pyplot-free Agg figure, output paths, colours, regions and obstacles.

The helpers keep their leading underscore: they are the package's, not the user's.
Needs the ``plot`` extra (``pip install 'frpqp[plot]'``).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..arrays import Array
from ..errors import InputError, PlotDependencyError
from ..numbers import count as rule_count

try:
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle, Rectangle
    from matplotlib.ticker import MaxNLocator
    from mpl_toolkits.mplot3d import Axes3D  # noqa: F401  (registers the "3d" projection)
except ImportError as _exc:  # pragma: no cover - exercised only without matplotlib
    raise PlotDependencyError("frpqp.viz needs matplotlib: pip install 'frpqp[plot]'") from _exc

__all__: list[str] = []

PathLike = str | os.PathLike[str]

_DPI = 150
# Symmetric formations give identical curves: dashes (drawn above solid lines) keep both visible.
_DASHES = ["-", (0, (5, 2)), (0, (1, 1.5)), (0, (6, 2, 1, 2))]


# --------------------------------------------------------------------------- helpers


def _figure(width: float, height: float) -> Figure:
    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _target(path: PathLike, fig: Figure | None = None, suffixes: Sequence[str] | None = None) -> Path:
    out = Path(path)
    suffix = out.suffix.lower().lstrip(".")
    allowed = suffixes if suffixes is not None else list(FigureCanvasAgg.get_supported_filetypes())
    if suffix not in allowed:
        given = out.suffix or "(none)"
        raise InputError(f"path: unsupported file type {given!r}; use one of {sorted(allowed)}")
    out.parent.mkdir(parents=True, exist_ok=True)
    return out


def _save(fig: Figure, out: Path) -> Path:
    fig.savefig(out, dpi=_DPI)
    return out


def _check_solution(sol: Any, name: str = "sol") -> None:
    for attr in ("problem", "position", "T", "n_vehicles", "dim"):
        if not hasattr(sol, attr):
            raise InputError(f"{name}: expected a frpqp solution (missing {attr!r}), got {type(sol).__name__}")
    if sol.dim not in (2, 3):
        raise InputError(f"{name}: can plot 2-D and 3-D solutions, got D = {sol.dim}")


def _names(names: Sequence[str] | None, n: int) -> list[str]:
    if names is None:
        return [f"vehicle {i}" for i in range(n)]
    names = [str(s) for s in names]
    if len(names) != n:
        raise InputError(f"names: expected {n} names (one per vehicle), got {len(names)}")
    return names


def _colors(n: int) -> list[Any]:
    cmap = matplotlib.colormaps["tab10" if n <= 10 else "viridis"]
    return [cmap(i if n <= 10 else i / max(n - 1, 1)) for i in range(n)]


def _samples(count: Any, name: str = "samples", minimum: int = 2, maximum: int | None = None) -> int:
    return rule_count(count, name, minimum, maximum)


def _aspect_3d(ax: Any, points: Array) -> None:
    # True scale, except that no axis shrinks below a third of the longest: a flat
    # manoeuvre stays readable instead of collapsing onto a sliver with crowded ticks.
    span = np.ptp(points, axis=0)
    ax.set_box_aspect(np.maximum(span, max(float(span.max()), 1e-9) / 3.0))
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(5))


def _box_edges(lo: Array, hi: Array) -> list[Array]:
    """Return the 12 edges of an axis-aligned box, each a (2, 3) array."""
    corners = np.array(
        [
            [lo[0] if i & 1 == 0 else hi[0], lo[1] if i & 2 == 0 else hi[1], lo[2] if i & 4 == 0 else hi[2]]
            for i in range(8)
        ]
    )
    return [corners[[a, b]] for a in range(8) for b in range(a + 1, 8) if bin(a ^ b).count("1") == 1]


def _draw_regions(ax: Any, sol: Any, colors: list[Any], names: list[str], three_d: bool) -> list[Any]:
    handles = []
    for r in sol.problem.regions:
        color = colors[r.vehicle]
        label = f"region of {names[r.vehicle]}"
        if three_d:
            for edge in _box_edges(r.lower, r.upper):
                ax.plot(*edge.T, color=color, lw=1.0, ls="--", alpha=0.8)
        else:
            ax.add_patch(
                Rectangle(
                    tuple(r.lower),
                    *(r.upper - r.lower),
                    fill=True,
                    facecolor=color,
                    alpha=0.08,
                    edgecolor=color,
                    lw=1.2,
                    ls="--",
                )
            )
            ax.add_patch(Rectangle(tuple(r.lower), *(r.upper - r.lower), fill=False, edgecolor=color, lw=1.2, ls="--"))
        handles.append(Line2D([], [], color=color, ls="--", lw=1.2, label=label))
    return handles


def _draw_obstacles(ax: Any, sol: Any, three_d: bool, points: Array) -> list[Any]:
    """Draw the problem's obstacles (if it has any); a legend handle when there are some."""
    obstacles = getattr(sol.problem, "obstacles", ())
    style = {"color": "0.35", "lw": 0.8, "alpha": 0.7}
    for o in obstacles:
        c, r = np.asarray(o.center, dtype=float), float(o.radius)
        if not three_d:
            ax.add_patch(Circle((c[0], c[1]), r, facecolor="0.6", alpha=0.35, edgecolor="0.3", lw=1.0))
            continue
        u = np.linspace(0.0, 2.0 * np.pi, 25)
        if o.kind == "cylinder":  # vertical, clipped to the paths' height (its length is infinite)
            lo, hi = float(points[:, 2].min()), float(points[:, 2].max())
            pad = 0.1 * max(hi - lo, r)
            for z in np.linspace(lo - pad, hi + pad, 5):
                ax.plot(c[0] + r * np.cos(u), c[1] + r * np.sin(u), np.full_like(u, z), **style)
            for a in u[:-1:3]:
                ax.plot([c[0] + r * np.cos(a)] * 2, [c[1] + r * np.sin(a)] * 2, [lo - pad, hi + pad], **style)
        else:  # a wire sphere: meridians and parallels
            for a in u[:-1:3]:
                v = np.linspace(0.0, np.pi, 13)
                ax.plot(
                    c[0] + r * np.cos(a) * np.sin(v), c[1] + r * np.sin(a) * np.sin(v), c[2] + r * np.cos(v), **style
                )
            for v in np.linspace(0.0, np.pi, 7)[1:-1]:
                ax.plot(
                    c[0] + r * np.sin(v) * np.cos(u),
                    c[1] + r * np.sin(v) * np.sin(u),
                    np.full_like(u, c[2] + r * np.cos(v)),
                    **style,
                )
    if not obstacles:
        return []
    return [Line2D([], [], marker="o", ls="", ms=10, mfc="0.6", mec="0.3", alpha=0.6, label="obstacle")]


def _obstacle_extent(sol: Any, dim: int) -> Array:
    """Points (2 M, D) spanning the obstacles' extent in their axes (the paths' aspect must include them)."""
    pts = []
    for o in getattr(sol.problem, "obstacles", ()):
        if len(o.center) == dim:
            pts += [np.asarray(o.center) - o.radius, np.asarray(o.center) + o.radius]
    return np.array(pts).reshape(-1, dim)


# --------------------------------------------------------------------------- paths
