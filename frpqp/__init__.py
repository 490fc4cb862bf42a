"""frpqp: certified formation reconfiguration planning by sequential convex QPs.

>>> import frpqp
>>> sol = frpqp.solve(initial, final, T=30, eps=10)   # doctest: +SKIP

The main path of a solve: :func:`frpqp.solve` (:mod:`frpqp.api`) builds a
:class:`~frpqp.problem.Problem` and calls :func:`~frpqp.plan.scp.run_scp`, which runs the
attempts :mod:`frpqp.plan.policy` orders; each iteration takes a step
(:mod:`frpqp.plan.central`, :mod:`frpqp.plan.split`, ...) on the rows of
:mod:`frpqp.plan.rows`, solved by a QP backend of :mod:`frpqp.qp`, and
:func:`~frpqp.plan.certificate.certify` checks every iterate over all of [0, T] before
a :class:`~frpqp.Solution` leaves. The hybrid system (:mod:`frpqp.hybrid`: formations,
library, graph, controller, automaton, simulator, replanning) builds on ``solve``;
:mod:`frpqp.io` reads and writes documents and exports. The layers, bottom first, are
drawn in the README ("How it works") and held by ``tests/test_architecture.py``.
"""

from __future__ import annotations

from . import paper
from .api import certify, solve, solve_problem
from .errors import (
    BackendError,
    BackendNotInstalledError,
    FrpqpError,
    InfeasibleError,
    InputError,
    SeparationError,
    ShapeError,
    SolverError,
)
from .hybrid.controller import time_scale
from .hybrid.mintime import solve_min_time
from .hybrid.replan import Replan, replan
from .obstacles import Cylinder, Obstacle, Sphere
from .problem import Configuration, Problem, Region
from .qp import available_backends
from .solution import Certificate, Solution
from .version import __version__

__all__ = [
    "solve",
    "solve_problem",
    "solve_min_time",
    "replan",
    "Replan",
    "time_scale",
    "Configuration",
    "Problem",
    "Region",
    "Solution",
    "Certificate",
    "certify",
    "available_backends",
    "paper",
    "FrpqpError",
    "InputError",
    "ShapeError",
    "SeparationError",
    "BackendError",
    "BackendNotInstalledError",
    "SolverError",
    "InfeasibleError",
    "__version__",
    "Sphere",
    "Cylinder",
    "Obstacle",
]
