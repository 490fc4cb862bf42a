"""Instance generators: FRP problems to solve, test and benchmark the planner on.

:mod:`~frpqp.instances.swarm`
    Luis & Schoellig's random transitions (RA-L 2019), any N: :func:`random_transition`,
    :func:`protocol_problem`, and the point draw under them, :func:`random_points`, which the
    benchmarks' adversarial corpus (``benchmarks/corpus.py``) draws its groups with too.

:mod:`~frpqp.instances.shapes`
    Point clouds of drone shows (``show_shape``: sphere, grid, ring, logo), the ends of
    shape-to-shape transitions; imported from the module.

The paper's own instance is :mod:`frpqp.paper`. This layer sits above ``qp/``, ``plan/``
and ``api``: a generator may solve (to draw limits from an unconstrained solution, say),
the planner never imports a generator.
"""

from __future__ import annotations

from .swarm import PROTOCOL, protocol_problem, random_points, random_transition

__all__ = ["PROTOCOL", "protocol_problem", "random_points", "random_transition"]
