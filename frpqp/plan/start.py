"""The roundabout: a first linearisation point for vehicles that nearly coincide at the optimum.

Where two vehicles come close to coinciding at the unconstrained optimum (the normals of
their separation rows undefined there), or the paths nearly cross an obstacle's center,
:func:`roundabout` bends every vehicle to its right at mid-time, by the smallest of the
amplitudes that keeps the grid's separations (the widest one reached otherwise).
Symmetric swaps then start near their optimum's topology, with few near pairs.

The amplitude grows by the ratio still missing (1.25x to 4x a step, secant-like), so
that it stops near the smallest one that holds. A symmetric swap in a tilted plane turns
about that plane's normal first: about z, its bends bunch where the plane is steep, and
the first QP from them brought pairs without rows together (tilted K 10-12 swaps of
24-30 vehicles did not settle). Where that roundabout clears no amplitude, the one about
z is tried as before (a random formation turned 180 degrees: the normal's widest bend
left few pairs with rows, and many QPs).
"""

from __future__ import annotations

from collections.abc import Callable

from ..arrays import Array
from ..problem import Problem
from .geometry import plane_normal
from .rows import DIPS
from .screening import Grid, Screen
from .variables import Variables

__all__ = ["ROUNDABOUT", "roundabout"]

ROUNDABOUT = (0.25, 0.5, 1.0, 2.0, 4.0, 8.0)  # amplitudes: the first (eps), and how many are tried


def roundabout(
    problem: Problem,
    var: Variables,
    grid: Grid,
    culled: Callable[[Array], Array],
    symmetric: bool,
    bend: Array | None,
) -> tuple[Array, Array, Screen]:
    """The perturbed start: its free coefficients, the pairs culled there, and the grid's screen of them.

    Parameters
    ----------
    problem : Problem
        The instance.
    var : Variables
        Its free coefficients (:meth:`~frpqp.plan.variables.Variables.perturbed_start` bends them).
    grid : Grid
        The loop's grid screen.
    culled : callable
        ``culled(z)``: the pairs that may come near at iterate z (the loop's cull).
    symmetric : bool
        A symmetric swap (half the vehicles or more nearly coincide): every amplitude is tried,
        about the plane's normal first in 3-D; otherwise the first amplitude only, unless ``bend``.
    bend : ndarray or None
        Radii of the obstacles whose centers the paths nearly cross (the screen's ``obstacle_bend``).

    Returns
    -------
    z : ndarray
        The first linearisation point.
    pairs : ndarray, shape (P, 2)
        The pairs culled at ``z``.
    screen : Screen
        The grid's screen of those pairs at ``z``.
    """
    eps = problem.eps
    chord = problem.final.p - problem.initial.p
    normal = plane_normal(chord) if symmetric and problem.dim == 3 else None
    # Without obstacles a trial needs the grid's least distance only; the start chosen is screened
    # in full once, at the end (the same screen: both are the grid's distances of the same pairs).
    probe = not grid.n_obstacles
    best: tuple[float, Array, Array, Screen | None] | None = None
    for axis in (normal, None) if normal is not None else (None,):
        best = None
        fraction = ROUNDABOUT[0]
        # A chance encounter in a swarm keeps the plain eps/4 bend: growing every vehicle's bend
        # for one pair's sake costs the whole group (measured: N = 100 protocol, > 60 s).
        for _ in ROUNDABOUT if symmetric or bend is not None else ROUNDABOUT[:1]:
            zf = var.perturbed_start(fraction, bend, axis)
            if probe:
                cf, sf = culled(zf), None
                least = grid.distances(zf, cf).least
                score = least - eps  # >= 0: clear of each other
            else:
                cf = culled(zf)
                sf = grid.screen(zf, cf, DIPS)
                least = sf.min_dist
                score = min(least - eps, -sf.obstacle_excess)  # >= 0: clear of each other and obstacles
            if best is None or score > best[0]:
                best = (score, zf, cf, sf)
            if score >= 0:
                break
            fraction *= min(4.0, max(1.25, 1.1 * eps / max(least, 1e-3 * eps)))
        if best is not None and best[0] >= 0:
            break
    assert best is not None
    _, z, cand, chosen = best
    return z, cand, chosen if chosen is not None else grid.screen(z, cand, DIPS)
