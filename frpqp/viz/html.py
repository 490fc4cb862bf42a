"""A self-contained 3-D viewer of certified trajectories, as one offline HTML page.

:func:`to_html` writes a single HTML file (inline CSS and JavaScript, no network, no
external file) with a small hand-written canvas renderer: the vehicles moving along
their certified paths, with play/pause, a time slider, rotation (mouse drag), zoom
(wheel, +/- buttons), trails, the closest pair at each instant, regions, obstacles and
the safety ellipsoids.

The page evaluates the positions *exactly* from the Legendre coefficients of the
trajectories embedded in it (``p(t) = sum_k c_k P_k(x)``, ``x = 2 t / T - 1``, the
three-term recurrence in double precision), never by interpolating samples: what it
draws at time t equals ``trajectory.position(t)`` to rounding. Samples serve only the
drawn paths, the trails and the distance chart. The page's Content-Security-Policy
(``default-src 'none'``) forbids every load, so it cannot reach the network either.

At show size (thousands of vehicles) the page stays interactive: the closest pair is found
exactly in O(N) (a hashed grid of cells, then a neighbour list kept between frames while no
vehicle has moved far enough to change it), beyond 1,000 vehicles the dots are written into the
canvas's pixels in one step and the safety zones and trails are off until asked for. The page
carries every coefficient in full precision (about 0.5 MB per 1,000 vehicles at K = 6).

For tests and scripting the page exposes a read-only hook, ``window.frpqpViewer.state()``,
that returns the frame currently drawn: ``t`` (time in the selected clip, s), ``clip``
(index in the edge drop-down), ``segment`` and ``localT`` (the edge of a sequence and
the time in it), ``positions`` ((N, D) nested lists), ``pair`` and ``distance`` (the
closest pair and its separation ``||(p_i - p_j) / ellipsoid||``), ``playing``, ``zoom``,
``yaw``, ``pitch``.
"""

from __future__ import annotations

import html
import json
import math
import os
from collections.abc import Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from numpy.polynomial import legendre as L

from ..arrays import Array
from ..errors import InputError, ShapeError
from ..io.document import write_text_atomic
from ..numbers import count

__all__ = ["to_html"]


_DEFAULT_SAMPLES = 240


def to_html(
    trajectory_or_library: Any,
    path: str | os.PathLike[str],
    *,
    title: str | None = None,
    samples: int | None = None,
    sequence: Sequence[str] | Sequence[tuple[str, str]] | None = None,
) -> Path:
    """Write a self-contained, offline HTML viewer of trajectories or of a library.

    Parameters
    ----------
    trajectory_or_library : Solution, Trajectory, Reconfiguration, Library or sequence of them
        What to show. A trajectory (anything with ``T`` and ``series`` (Legendre in x,
        shape (N, D, K+3)) or ``pos_coeffs`` (monomial in t, shape (N, D, K+3)), and
        ``position(t)``) gives one clip, with the regions, obstacles, ellipsoid and eps
        of its ``problem``. A library (``formations``, ``entries``, ``params``) gives one
        clip per edge, in the library's frame (relative to the group center; regions
        and obstacles given around ``params["center"]`` are shifted into it). A list of
        trajectories with the same N and D gives one clip each, and one that plays them
        back to back when each starts where the previous one ends.
    path : str or os.PathLike
        The HTML file to write (UTF-8), overwritten.
    title : str, optional
        Page title (escaped); a summary of the data by default.
    samples : int, optional
        Sample times per edge for the drawn paths, the trails and the distance chart
        (default 240). The vehicles themselves are evaluated exactly at every frame.
    sequence : sequence of str or of (str, str), optional
        Library only: formation names ``("line", "diamond", "wedge")`` (consecutive edges)
        or edges ``[("line", "diamond"), ...]``. The drop-down then offers the sequence
        played back to back (first, when the edges chain) and each of its edges. Default:
        every edge of the library.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    InputError
        Nothing to show, mismatched N or D, a bad ``samples``, ``sequence`` given for a
        non-library, coefficients that do not reproduce ``position(t)``, or a ``sequence`` of
        names with an unknown formation or an unreachable step (names are read as the exports
        read them: a step that is not an edge goes through the formation graph).
    KeyError
        An edge ``(from, to)`` of ``sequence`` that the library does not hold.
    """
    if samples is None:
        n_samples = _DEFAULT_SAMPLES
    else:
        n_samples = count(samples, "samples", 2, 100_000)
    clips, default_title = _clips(trajectory_or_library, sequence)
    if not clips:
        raise InputError("trajectory_or_library: nothing to show (no trajectory, or a library without edges)")
    shapes = {(len(s["coef"]), len(s["coef"][0])) for c in clips for s in c["segments"]}
    if len(shapes) != 1:
        raise ShapeError(f"trajectory_or_library: every trajectory needs the same (N, D), got {sorted(shapes)}")
    n, dim = shapes.pop()
    if not 1 <= dim <= 3:
        raise ShapeError(f"trajectory_or_library: D must be 1, 2 or 3, got {dim}")
    page_title = default_title if title is None else str(title)
    data = {
        "format": "frpqp.viewer",
        "version": 1,
        "n": n,
        "dim": dim,
        "samples": n_samples,
        "clips": clips,
    }
    return write_text_atomic(_page(page_title, data), path)


# --------------------------------------------------------------------------- data


def _is_library(obj: Any) -> bool:
    return all(hasattr(obj, name) for name in ("formations", "entries", "params"))


def _is_trajectory(obj: Any) -> bool:
    return hasattr(obj, "T") and hasattr(obj, "position") and (hasattr(obj, "series") or hasattr(obj, "pos_coeffs"))


def _clips(obj: Any, sequence: Any) -> tuple[list[dict[str, Any]], str]:
    """Clips (each a list of segments) of the page, and the default title."""
    if _is_library(obj):
        return _library_clips(obj, sequence)
    if sequence is not None:
        raise InputError("sequence: selects edges of a library; pass a list of trajectories to chain them")
    if _is_trajectory(obj):
        seg = _segment(obj, "trajectory")
        return [{"label": seg["label"], "segments": [seg]}], _summary("frpqp", seg)
    if isinstance(obj, Sequence) and not isinstance(obj, (str, bytes)) and all(_is_trajectory(o) for o in obj):
        segs = [_segment(o, f"trajectory {k}") for k, o in enumerate(obj)]
        for k, s in enumerate(segs):
            s["label"] = f"#{k}: {s['label']}"
        clips = [{"label": s["label"], "segments": [s]} for s in segs]
        if len(obj) > 1 and _chains(list(obj)):
            clips.insert(0, {"label": f"all {len(segs)} in sequence", "segments": segs})
        return clips, (_summary("frpqp", segs[0]) if segs else "frpqp")
    raise InputError(
        "trajectory_or_library: expected a Solution, a Trajectory, a library reconfiguration, a Library "
        f"or a list of trajectories, got {type(obj).__name__}"
    )


def _summary(prefix: str, seg: Mapping[str, Any]) -> str:
    n, d = len(seg["coef"]), len(seg["coef"][0])
    return f"{prefix}: {n} vehicles, {d}-D, T = {seg['T']:g} s"


def _chains(trajs: list[Any]) -> bool:
    """Each trajectory starts where the previous one ends (to 1e-6 relative)."""
    for a, b in zip(trajs, trajs[1:], strict=False):
        pa, pb = np.asarray(a.position(float(a.T)), dtype=float), np.asarray(b.position(0.0), dtype=float)
        if pa.shape != pb.shape or not np.allclose(pa, pb, rtol=0.0, atol=1e-6 * (1.0 + float(np.max(np.abs(pa))))):
            return False
    return True


def _library_clips(lib: Any, sequence: Any) -> tuple[list[dict[str, Any]], str]:
    params = dict(getattr(lib, "params", {}) or {})
    names = ", ".join(str(k) for k in getattr(lib, "formations", {}))
    default_title = f"frpqp library: {names}" if names else "frpqp library"
    if sequence is None:
        edges = list(lib.entries)
    else:
        seq = list(sequence)
        if seq and all(isinstance(s, str) for s in seq):
            from ..io.sequence import sequence_edges  # as the exports fly it: through the formation graph

            edges = sequence_edges(lib, seq)
        else:
            try:
                edges = [(str(a), str(b)) for a, b in seq]
            except (TypeError, ValueError):
                raise InputError(f"sequence: expected formation names or (from, to) pairs, got {sequence!r}") from None
        if not edges:
            raise InputError("sequence: no edge to show")
    segs = []
    for a, b in edges:
        edge = lib[a, b] if hasattr(lib, "__getitem__") else lib.entries[a, b]
        seg = _segment(edge, f"edge {a}->{b}", params=params)
        seg["label"] = f"{a} \u2192 {b} ({seg['T']:g} s)"
        segs.append(seg)
    clips = [{"label": s["label"], "segments": [s]} for s in segs]
    chained = all(e1[1] == e2[0] for e1, e2 in zip(edges, edges[1:], strict=False))
    if sequence is not None and len(edges) > 1 and chained:
        route = " \u2192 ".join([edges[0][0]] + [b for _, b in edges])
        clips.insert(0, {"label": f"sequence: {route}", "segments": segs})
    return clips, default_title


def _legendre_from_monomial(pos: Array, T: float) -> Array:
    """Legendre coefficients in x = 2 t / T - 1 of monomial coefficients in t.

    Parameters
    ----------
    pos : ndarray, shape (..., m)
        ``p(t) = sum_k pos[..., k] t**k``.
    T : float
        Duration (s).

    Returns
    -------
    ndarray, shape (..., m)
        ``p(t) = sum_k c[..., k] P_k(x)``.
    """
    m = pos.shape[-1]
    conv = np.zeros((m, m))
    for k in range(m):  # t**k = (T/2)**k (x + 1)**k
        mono = (T / 2.0) ** k * np.array([math.comb(k, j) for j in range(k + 1)], dtype=float)
        leg = L.poly2leg(mono)
        conv[: len(leg), k] = leg
    return np.asarray(pos @ conv.T, dtype=float)


def _legendre_series(traj: Any, where: str) -> Array:
    """(N, D, m) Legendre coefficients in x of the positions, checked against ``position(t)``."""
    T = float(traj.T)
    if not (math.isfinite(T) and T > 0):
        raise InputError(f"{where}: T must be positive and finite, got {T}")
    series = getattr(traj, "series", None)
    if series is not None:
        coef = np.asarray(series[0], dtype=float)
    else:
        coef = _legendre_from_monomial(np.asarray(traj.pos_coeffs, dtype=float), T)
    if coef.ndim != 3 or coef.shape[-1] < 1:
        raise ShapeError(f"{where}: expected (N, D, K+3) position coefficients, got shape {coef.shape}")
    if not np.all(np.isfinite(coef)):
        raise InputError(f"{where}: the position coefficients contain NaN or inf")
    ts = np.linspace(0.0, T, 9)
    want = np.asarray(traj.position(ts), dtype=float)
    got = np.einsum("mk,ndk->mnd", L.legvander(2.0 * ts / T - 1.0, coef.shape[-1] - 1), coef)
    scale = 1.0 + float(np.max(np.abs(want))) if want.size else 1.0
    if want.shape != got.shape or float(np.max(np.abs(got - want), initial=0.0)) > 1e-7 * scale:
        raise InputError(f"{where}: its position coefficients do not reproduce position(t)")
    return coef


def _finite(x: Any) -> float | None:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def _field(obj: Any, name: str, default: Any = None) -> Any:
    if isinstance(obj, Mapping):
        return obj.get(name, default)
    return getattr(obj, name, default)


def _vector(v: Any, where: str) -> list[float]:
    arr = np.asarray(v, dtype=float).reshape(-1)
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{where}: contains NaN or inf")
    return [float(a) for a in arr]


def _regions(regions: Any, shift: Array | None, n: int) -> list[dict[str, Any]]:
    out = []
    for k, r in enumerate(regions or ()):
        if isinstance(r, Sequence) and not isinstance(r, Mapping) and len(r) == 3:
            vehicle, lower, upper = r
        else:
            vehicle, lower, upper = _field(r, "vehicle"), _field(r, "lower"), _field(r, "upper")
        lo = np.asarray(_vector(lower, f"regions[{k}].lower"))
        hi = np.asarray(_vector(upper, f"regions[{k}].upper"))
        if shift is not None and len(shift) == len(lo):
            lo, hi = lo - shift, hi - shift
        v = int(vehicle)
        if 0 <= v < n:
            out.append({"vehicle": v, "lower": lo.tolist(), "upper": hi.tolist()})
    return out


def _obstacles(obstacles: Any, shift: Array | None, dim: int) -> list[dict[str, Any]]:
    out = []
    for k, o in enumerate(obstacles or ()):
        kind = (_field(o, "kind") or _field(o, "type")) if isinstance(o, Mapping) else type(o).__name__
        center = np.asarray(_vector(_field(o, "center"), f"obstacles[{k}].center"))
        radius = _finite(_field(o, "radius"))
        if radius is None or radius <= 0:
            raise InputError(f"obstacles[{k}].radius: expected a positive number, got {_field(o, 'radius')!r}")
        name = str(kind).lower()
        if "cyl" in name or (dim == 3 and len(center) == 2):
            name = "cylinder"
        else:
            name = "sphere"
        if shift is not None:
            center = center - shift[: len(center)]
        out.append({"kind": name, "center": center.tolist(), "radius": radius})
    return out


def _certificate(cert: Any) -> dict[str, Any] | None:
    if cert is None:
        return None
    pair = getattr(cert, "pair", None)
    try:
        pair_list = [int(pair[0]), int(pair[1])] if pair is not None else None
    except (TypeError, ValueError, IndexError):
        pair_list = None
    return {
        "min_separation": _finite(getattr(cert, "min_separation", None)),
        "pair": pair_list,
        "time": _finite(getattr(cert, "time", None)),
    }


def _segment(traj: Any, where: str, params: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The page's record of one trajectory: coefficients, T, eps and what to draw around it."""
    coef = _legendre_series(traj, where)
    n, dim = coef.shape[:2]
    problem = getattr(traj, "problem", None)
    cert = getattr(traj, "certificate", None)
    shift: Array | None = None
    if problem is not None:
        eps = _finite(getattr(problem, "eps", None))
        regions = getattr(problem, "regions", ())
        obstacles = getattr(problem, "obstacles", ())
        ellipsoid = getattr(problem, "ellipsoid", None)
    elif params is not None:  # a library edge: the frame is relative to the group center
        eps = _finite(params.get("eps"))
        center = params.get("center")
        shift = None if center is None else np.asarray(center, dtype=float).reshape(-1)
        regions = params.get("regions", ())
        obstacles = params.get("obstacles", ())
        ellipsoid = params.get("ellipsoid")
    else:
        eps, regions, obstacles, ellipsoid = None, (), (), None
    if eps is None and cert is not None:
        eps = _finite(getattr(cert, "eps", None))
    ell = None
    if ellipsoid is not None:
        ell = _vector(ellipsoid, f"{where}: ellipsoid")
        if len(ell) != dim or min(ell) <= 0:
            raise InputError(f"{where}: ellipsoid: expected {dim} positive axis scales, got {ellipsoid!r}")
    name = getattr(traj, "name", None)
    label = str(name) if isinstance(name, str) and name else f"{n} vehicles, T = {float(traj.T):g} s"
    return {
        "label": label,
        "T": float(traj.T),
        "coef": coef.tolist(),
        "eps": eps,
        "ellipsoid": ell,
        "regions": _regions(regions, shift, n),
        "obstacles": _obstacles(obstacles, shift, dim),
        "certificate": _certificate(cert),
    }


# --------------------------------------------------------------------------- page


def _json_for_script(data: Any) -> str:
    """JSON that cannot close its <script> element: ``<``, ``>`` and ``&`` become unicode escapes."""
    text = json.dumps(data, allow_nan=False, separators=(",", ":"), ensure_ascii=True)
    return text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")


def _asset(name: str) -> str:
    """One of the page's parts shipped beside this module (viewer.css, viewer.html, viewer.js)."""
    return resources.files(__package__).joinpath(name).read_text(encoding="utf-8")


def _page(title: str, data: Mapping[str, Any]) -> str:
    t = html.escape(title, quote=True)
    return (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
        '<meta http-equiv="Content-Security-Policy" content="default-src \'none\'; '
        "script-src 'unsafe-inline'; style-src 'unsafe-inline'; img-src data:\">\n"
        '<link rel="icon" href="data:,">\n'
        f"<title>{t}</title>\n<style>{_asset('viewer.css')}</style>\n</head>\n<body>\n"
        f"{_asset('viewer.html').rstrip().replace('@TITLE@', t)}\n"
        f'<script type="application/json" id="frpqp-data">{_json_for_script(data)}</script>\n'
        f"<script>{_asset('viewer.js')}</script>\n</body>\n</html>\n"
    )
