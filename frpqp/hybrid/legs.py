"""A formation sequence as legs to fly: each library edge in absolute coordinates, time-scaled to the limits.

A library stores every reconfiguration relative to the group center, at its planned duration
T; the controller flies it shifted by the center and time-scaled by tau
(:func:`frpqp.time_scale`). :func:`library_legs` gives those flown motions as certified
solutions of their own (the input scaled by tau^2 in normalised time over T / tau, regions and
obstacles shifted by the center), for :func:`frpqp.hybrid.inflight.simulate_inflight`, which
replans them in flight.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError
from ..plan.certificate import certify
from ..problem import Configuration, Region
from ..solution import Solution
from .automaton import reconf_mode
from .controller import time_scale
from .graph import FormationGraph
from .library import Library

__all__ = ["library_legs"]


def library_legs(
    library: Library,
    sequence: Sequence[str],
    *,
    center: ArrayLike | None = None,
    v_max: float | None = None,
    a_max: float | None = None,
) -> tuple[list[Solution], list[str]]:
    """The legs of ``sequence`` (the first formation kept at the start) and their modes' names.

    Parameters
    ----------
    library : Library
        Reconfigurations; a formation that is not adjacent is reached by the graph's cheapest path.
    sequence : sequence of str
        Formations, the first the initial one; at least two.
    center : array_like, shape (D,), optional
        Group center (default the library's, else the origin).
    v_max, a_max : float, optional
        Limits of the time scale (default the library's; with neither, tau = 1).

    Returns
    -------
    legs : list of Solution
        Certified, absolute, each flown in ``T / tau``.
    modes : list of str
        ``"reconf:a->b"`` per leg.
    """
    names = list(sequence)
    if len(names) < 2:
        raise InputError(f"sequence: expected at least two formations, got {names}")
    for f in names:
        if f not in library.formations:
            raise InputError(f"sequence: unknown formation {f!r}; the library has {list(library.formations)}")
    steps = FormationGraph(library).plan(names[0], names[1:])
    params = library.params
    c_raw = params.get("center") if center is None else center
    first = next(iter(library.entries.values()))
    c = np.zeros(first.dim) if c_raw is None else np.asarray(c_raw, dtype=float)
    if c.shape != (first.dim,):
        raise InputError(f"center: expected shape ({first.dim},), got {c.shape}")
    v_lim = params.get("v_max") if v_max is None else v_max
    a_lim = params.get("a_max") if a_max is None else a_max
    legs, modes = [], []
    prev = names[0]
    for f in steps:
        entry = library.entries[(prev, f)]
        tau = time_scale(entry, v_lim, a_lim) if v_lim is not None and a_lim is not None else 1.0
        pr = entry.problem
        init, fin = pr.initial, pr.final
        problem = pr.replace(
            initial=Configuration(init.p + c, init.v * tau, init.a * tau**2),
            final=Configuration(fin.p + c, fin.v * tau, fin.a * tau**2),
            T=pr.T / tau,
            regions=tuple(Region(r.vehicle, r.lower + c, r.upper + c) for r in pr.regions),
            obstacles=tuple(replace(o, center=o.center + c[list(o.axes)]) for o in pr.obstacles),
            v_max=None,  # the limits are kept by the scale, not by these plans' certificates
            a_max=None,
        )
        coef = entry.coef * tau**2  # the same motion in normalised time, tau times faster
        cert = certify(Solution(problem=problem, coef=coef))
        if not cert.holds:  # a translation and a time scale keep what the edge's certificate holds
            raise InputError(f"library: edge {prev} -> {f} does not certify when shifted and scaled")
        legs.append(Solution(problem=problem, coef=coef, certificate=cert, status=entry.status, backend=entry.backend))
        modes.append(reconf_mode(prev, f))
        prev = f
    return legs, modes
