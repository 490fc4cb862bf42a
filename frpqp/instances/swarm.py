"""Random transitions for swarms: the comparison protocol of Luis & Schoellig (RA-L 2019), any N.

N vehicles in 3-D in a cube of side L = (N / rho)^(1/3) metres (rho vehicles per cubic
metre); start and goal sets each drawn with ``numpy.random.default_rng(seed)``, one
uniform point at a time, a point kept only when it is at least eps from every kept
point of the same set; eps = 0.35 m, T = 10 s, K = 6, rest-to-rest. Assignment
"fixed" sends vehicle i from start i to goal i; "optimal" lets :func:`frpqp.solve`
reassign the goals (``assign=True``).
"""

from __future__ import annotations

import numpy as np

from ..arrays import Array
from ..errors import InputError
from ..problem import Problem

__all__ = ["random_points", "random_transition", "protocol_problem", "PROTOCOL"]


PROTOCOL = {"eps": 0.35, "T": 10.0, "K": 6, "dim": 3}


def random_points(
    rng: np.random.Generator,
    n: int,
    side: float,
    eps: float,
    dim: int = 3,
    max_draws: int | None = None,
    *,
    batch: int = 1,
    widen: float = 1.0,
) -> Array:
    """N points uniform in [0, side]^dim, each kept if at least eps from every point kept before it.

    Parameters
    ----------
    rng : numpy.random.Generator
        The only source of randomness.
    n : int
        Points wanted.
    side : float
        Side of the cube [0, side]^dim the candidates are drawn in.
    eps : float
        Smallest distance between two kept points.
    dim : int, default 3
        Dimension of the points.
    max_draws : int or None
        Candidates drawn before giving up (default 1000 n).
    batch : int, default 1
        Candidates drawn from ``rng`` at once; the rest of a batch is drawn but unused once
        ``n`` points are kept. The protocol draws one at a time; the benchmarks' corpus 4 n.
    widen : float, default 1.0
        Factor on ``side`` after every batch that leaves points missing (the corpus: 1.1).

    Returns
    -------
    ndarray, shape (n, dim)
        The kept points, in the order drawn.

    Raises
    ------
    InputError
        When ``max_draws`` draws do not give n points: the cube is too full.
    """
    kept = np.empty((n, dim))
    count = 0
    limit = max_draws if max_draws is not None else 1000 * n
    draws = 0
    eps2 = eps * eps
    while count < n:
        if draws >= limit:
            raise InputError(
                f"density: only {count} of {n} points at least {eps} apart fit after {draws} draws "
                f"in a cube of side {side:.3g}; lower the density"
            )
        for p in rng.uniform(0.0, side, size=(batch, dim)):
            draws += 1
            if count == 0 or np.min(np.sum((kept[:count] - p) ** 2, axis=1)) >= eps2:
                kept[count] = p
                count += 1
                if count == n:
                    break
        side *= widen
    return kept


def random_transition(n: int, density: float, seed: int, eps: float = PROTOCOL["eps"]) -> tuple[Array, Array]:
    """Start and goal sets of the protocol; one generator draws the start set, then the goals.

    Parameters
    ----------
    n : int
        Vehicles.
    density : float
        Vehicles per cubic metre (rho): the cube's side is ``(n / density) ** (1/3)``.
    seed : int
        Seed of ``numpy.random.default_rng``.
    eps : float, default 0.35
        Smallest distance within each set.

    Returns
    -------
    start, goal : ndarray, shape (n, 3)
    """
    if not isinstance(n, (int, np.integer)) or isinstance(n, bool) or n < 1:
        raise InputError(f"n: expected a positive integer, got {n!r}")
    if not density > 0:
        raise InputError(f"density: expected vehicles per cubic metre > 0, got {density!r}")
    side = (n / density) ** (1.0 / 3.0)
    rng = np.random.default_rng(seed)
    start = random_points(rng, int(n), side, eps)
    goal = random_points(rng, int(n), side, eps)
    return start, goal


def protocol_problem(n: int, density: float, seed: int, a_max: float | None = None, **overrides: object) -> Problem:
    """The protocol's FRP problem for (n, density, seed), fixed assignment.

    Parameters
    ----------
    n, density, seed
        As in :func:`random_transition`.
    a_max : float or None
        Acceleration limit (m/s^2).
    **overrides
        :class:`~frpqp.Problem` fields that replace the protocol's (``T=``, ``K=``, ...).

    Returns
    -------
    Problem
    """
    start, goal = random_transition(n, density, seed)
    kwargs: dict[str, object] = dict(
        initial=start, final=goal, T=PROTOCOL["T"], eps=PROTOCOL["eps"], K=PROTOCOL["K"], a_max=a_max
    )
    kwargs.update(overrides)
    return Problem(**kwargs)  # type: ignore[arg-type]
