"""Figures of FRP solutions, written to files (never shown).

Every function draws on its own :class:`matplotlib.figure.Figure` with the Agg
canvas, so nothing here touches pyplot's global state or opens a window, whatever
backend the caller uses; each returns the path it wrote. The format follows the
file's suffix (``.png``, ``.pdf``, ``.svg``, ...; ``.gif`` for :func:`animate`).

- :func:`plot_paths`: paths in 2-D or 3-D, start and goal markers, region boxes and
  obstacles (discs in 2-D, wire spheres and vertical cylinders in 3-D); one panel per
  solution when given several (the paper's Figure 1);
- :func:`plot_separation`: pairwise distances over time (in the problem's ellipsoid norm
  when it has one), the eps line, and the certified continuous-time minimum marked;
- :func:`plot_limits`: speed and acceleration norms against their limits, with the
  certified maxima marked, optionally under time scaling;
- :func:`frpqp.viz.animation.animate`: a GIF of the reconfiguration;
- :func:`frpqp.viz.html.to_html`: the 3-D viewer in the browser.

Needs the ``plot`` extra (``pip install 'frpqp[plot]'``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError, PlotDependencyError
from ..numbers import positive_scalar
from ..solution import Solution
from ._common import (
    _DASHES,
    PathLike,
    _aspect_3d,
    _check_solution,
    _colors,
    _draw_obstacles,
    _draw_regions,
    _figure,
    _names,
    _obstacle_extent,
    _samples,
    _save,
    _target,
)

try:
    import matplotlib
    from matplotlib.lines import Line2D
    from mpl_toolkits.mplot3d import Axes3D  # noqa: F401  (registers the "3d" projection)
except ImportError as _exc:  # pragma: no cover - exercised only without matplotlib
    raise PlotDependencyError("frpqp.viz needs matplotlib: pip install 'frpqp[plot]'") from _exc

__all__ = ["plot_paths", "plot_separation", "plot_limits"]


def plot_paths(
    solutions: Any,
    path: PathLike,
    *,
    names: Sequence[str] | None = None,
    titles: Sequence[str] | None = None,
    regions: bool = True,
    samples: int = 400,
    columns: int | None = None,
) -> Path:
    """Draw the vehicles' paths, start and goal, in 2-D or 3-D.

    Parameters
    ----------
    solutions : Solution or sequence of them
        One panel per solution (same number of vehicles and dimension).
    path : str or os.PathLike
        Output file (``.png``, ``.pdf``, ``.svg``, ...).
    names : sequence of str, optional
        Vehicle names for the legend (default ``vehicle 0``, ...).
    titles : sequence of str, optional
        Panel titles, one per solution.
    regions : bool
        Draw the problems' region boxes (obstacles are always drawn).
    samples : int
        Points per path.
    columns : int, optional
        Panels per row (default: up to 2).

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    sols = list(solutions) if isinstance(solutions, (list, tuple)) else [solutions]
    if not sols:
        raise InputError("solutions: expected at least one solution")
    for k, sol in enumerate(sols):
        _check_solution(sol, f"solutions[{k}]")
    n, dim = sols[0].n_vehicles, sols[0].dim
    if any((s.n_vehicles, s.dim) != (n, dim) for s in sols):
        raise InputError("solutions: every solution needs the same number of vehicles and dimension")
    if titles is not None and len(titles) != len(sols):
        raise InputError(f"titles: expected {len(sols)} titles (one per solution), got {len(titles)}")
    samples = _samples(samples)
    labels = _names(names, n)
    colors = _colors(n)
    ncol = columns if columns is not None else min(len(sols), 2)
    ncol = _samples(ncol, "columns", minimum=1)
    nrow = math.ceil(len(sols) / ncol)
    out = _target(path)
    three_d = dim == 3
    fig = _figure(5.2 * ncol + (1.6 if n <= 10 else 0.0), 4.6 * nrow)
    handles: list[Any] = []
    for k, sol in enumerate(sols):
        ax: Any = fig.add_subplot(nrow, ncol, k + 1, **({"projection": "3d"} if three_d else {}))
        t = np.linspace(0.0, sol.T, samples)
        p = np.asarray(sol.position(t))  # (M, N, D)
        for i in range(n):
            ax.plot(*p[:, i].T, color=colors[i], lw=1.8, label=labels[i])
        # markers for all vehicles at once: start hollow circle, goal filled square
        ax.scatter(*p[0].T, s=42, facecolors="white", edgecolors=colors, linewidths=1.6, zorder=3)
        ax.scatter(*p[-1].T, s=42, marker="s", c=colors, edgecolors="black", linewidths=0.6, zorder=3)
        region_handles = _draw_regions(ax, sol, colors, labels, three_d) if regions else []
        region_handles += _draw_obstacles(ax, sol, three_d, p.reshape(-1, dim))
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        if three_d:
            ax.set_zlabel("z (m)")
            _aspect_3d(ax, np.concatenate([p.reshape(-1, 3), _obstacle_extent(sol, 3)]))
        else:
            ax.set_aspect("equal", adjustable="datalim")
            ax.grid(True, alpha=0.3)
        ax.set_title(titles[k] if titles is not None else f"T = {sol.T:g} s, eps = {sol.problem.eps:g} m")
        if k == 0:
            vehicle_handles = [Line2D([], [], color=colors[i], lw=1.8, label=labels[i]) for i in range(n)]
            markers = [
                Line2D([], [], marker="o", ls="", mfc="white", mec="0.3", label="start"),
                Line2D([], [], marker="s", ls="", mfc="0.5", mec="black", label="goal"),
            ]
            handles = (vehicle_handles if n <= 10 else []) + markers + region_handles
    fig.legend(handles=handles, loc="outside right upper", frameon=False)
    return _save(fig, out)


# --------------------------------------------------------------------------- separation


def plot_separation(
    sol: Solution,
    path: PathLike,
    *,
    names: Sequence[str] | None = None,
    samples: int = 600,
    max_pairs: int = 12,
) -> Path:
    """Pairwise separation over time, the eps line and the certified minimum.

    With the problem's ``ellipsoid``, the separation drawn is the scaled distance
    ``||(p_i - p_j) / ellipsoid||`` that eps bounds and the certificate reports.

    Every pair is drawn when there are at most ``max_pairs``; otherwise the
    ``max_pairs`` closest pairs and the envelope (closest pair at each time). The
    certified minimum (``sol.certificate``: pair, time, value, exact over [0, T]) is
    marked and annotated.

    Parameters
    ----------
    sol : Solution
    path : str or os.PathLike
        Output file.
    names : sequence of str, optional
        Vehicle names.
    samples : int
        Time samples of the curves.
    max_pairs : int
        Most pairs drawn individually.

    Returns
    -------
    pathlib.Path
    """
    _check_solution(sol)
    n = sol.n_vehicles
    if n < 2:
        raise InputError("sol: a separation plot needs at least two vehicles")
    labels = _names(names, n)
    samples = _samples(samples)
    max_pairs = _samples(max_pairs, "max_pairs", minimum=1)
    out = _target(path)
    t = np.linspace(0.0, sol.T, samples)
    p = np.asarray(sol.position(t))
    iu, ju = np.triu_indices(n, 1)
    ell = getattr(sol.problem, "ellipsoid", None)
    scale = 1.0 if ell is None else np.asarray(ell, dtype=float)
    unit = "m" if ell is None else "(scaled)"
    dist = np.linalg.norm((p[:, iu] - p[:, ju]) / scale, axis=-1)  # (M, P), in the separation norm
    eps = sol.problem.eps
    cert = sol.certificate
    fig = _figure(8.0, 4.6)
    ax = fig.add_subplot()
    order = np.argsort(dist.min(axis=0))
    shown = order[:max_pairs]
    cmap = matplotlib.colormaps["tab20" if len(shown) > 10 else "tab10"]
    for c, q in enumerate(shown):
        ax.plot(
            t,
            dist[:, q],
            lw=1.4,
            color=cmap(c),
            ls=_DASHES[c % len(_DASHES)],
            zorder=2 + 0.1 * (c % len(_DASHES)),
            label=f"{labels[iu[q]]} – {labels[ju[q]]}",
        )
    if len(order) > max_pairs:
        ax.plot(t, dist.min(axis=1), color="black", lw=1.0, ls=":", label=f"closest of all {len(order)} pairs")
    ax.axhline(eps, color="crimson", ls="--", lw=1.5, label=f"eps = {eps:g}" + (" m" if ell is None else ""))
    top = max(float(np.max(dist[:, shown])), eps) * 1.05
    ax.axhspan(0.0, eps, color="crimson", alpha=0.07, lw=0)
    i, j = (int(x) for x in cert.pair)
    if i >= 0 and math.isfinite(cert.min_separation):
        ax.plot(
            cert.time,
            cert.min_separation,
            marker="v",
            ms=10,
            color="black",
            ls="",
            zorder=5,
            label=f"certified minimum {cert.min_separation:.4f} {unit}",
        )
        ax.annotate(
            f"{cert.min_separation:.4f} {unit}\n{labels[i]} – {labels[j]}\nt = {cert.time:.2f} s",
            xy=(cert.time, cert.min_separation),
            xytext=(0, -14),
            textcoords="offset points",
            ha="center",
            va="top",
            fontsize=8,
            bbox={"boxstyle": "round", "fc": "white", "alpha": 0.85},
        )
    ax.set_xlim(0.0, sol.T)
    ax.set_ylim(0.0, top)
    ax.set_xlabel("time t (s)")
    if ell is None:
        ax.set_ylabel("separation ||p_i - p_j|| (m)")
    else:
        ax.set_ylabel(f"separation ||(p_i - p_j) / e||, e = ({', '.join(f'{x:g}' for x in ell)})")
    verdict = "holds" if cert.holds else "DOES NOT HOLD"
    ax.set_title(f"Pairwise separation (certificate {verdict})")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    return _save(fig, out)


# --------------------------------------------------------------------------- limits


def plot_limits(
    sol: Solution,
    path: PathLike,
    *,
    v_max: float | None = None,
    a_max: float | None = None,
    tau: float = 1.0,
    names: Sequence[str] | None = None,
    samples: int = 600,
) -> Path:
    """Speed and acceleration norms of every vehicle against their limits.

    Parameters
    ----------
    sol : Solution
    path : str or os.PathLike
        Output file.
    v_max, a_max : float, optional
        Limits to draw (default: the problem's, if it has them).
    tau : float
        Time scale of the flight (p(tau t)): time runs to T / tau, speeds scale by tau
        and accelerations by tau**2.
    names : sequence of str, optional
        Vehicle names.
    samples : int
        Time samples.

    Returns
    -------
    pathlib.Path
    """
    _check_solution(sol)
    tau = positive_scalar(tau, "tau")
    v_lim = sol.problem.v_max if v_max is None else positive_scalar(v_max, "v_max")
    a_lim = sol.problem.a_max if a_max is None else positive_scalar(a_max, "a_max")
    n = sol.n_vehicles
    labels = _names(names, n)
    samples = _samples(samples)
    out = _target(path)
    t = np.linspace(0.0, sol.T, samples)
    speed = tau * np.linalg.norm(np.asarray(sol.velocity(t)), axis=-1)
    accel = tau**2 * np.linalg.norm(np.asarray(sol.acceleration(t)), axis=-1)
    cert = sol.certificate
    colors = _colors(n)
    fig = _figure(8.0, 6.2)
    axes = fig.subplots(2, 1, sharex=True)
    rows = (
        (
            axes[0],
            speed,
            v_lim,
            "speed ||v_i|| (m/s)",
            "v_max",
            tau * cert.max_speed,
            cert.speed_time,
            cert.speed_vehicle,
        ),
        (
            axes[1],
            accel,
            a_lim,
            "acceleration ||a_i|| (m/s²)",
            "a_max",
            tau**2 * cert.max_accel,
            cert.accel_time,
            cert.accel_vehicle,
        ),
    )
    for ax, values, limit, ylabel, lname, peak, peak_t, peak_i in rows:
        for i in range(n):
            ax.plot(
                t / tau,
                values[:, i],
                color=colors[i],
                lw=1.4,
                ls=_DASHES[i % len(_DASHES)],
                zorder=2 + 0.1 * (i % len(_DASHES)),
                label=labels[i] if n <= 10 else None,
            )
        top = float(np.max(values))
        if limit is not None:
            ax.axhline(limit, color="crimson", ls="--", lw=1.5, label=f"{lname} = {limit:g}")
            ax.axhspan(limit, max(limit, top) * 1.15, color="crimson", alpha=0.07, lw=0)
            top = max(top, limit)
        if int(peak_i) >= 0 and math.isfinite(peak):
            ax.plot(
                peak_t / tau,
                peak,
                marker="^",
                ms=9,
                color="black",
                ls="",
                zorder=5,
                label=f"certified max {peak:.4g} ({labels[int(peak_i)]})",
            )
        ax.set_ylim(0.0, top * 1.15 if top > 0 else 1.0)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    axes[1].set_xlim(0.0, sol.T / tau)
    axes[1].set_xlabel("time (s)" if tau == 1.0 else f"flight time t / tau (s), tau = {tau:g}")
    axes[0].set_title("Speed and acceleration against their limits")
    return _save(fig, out)
