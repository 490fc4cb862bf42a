"""frpqp: certified formation reconfiguration planning by sequential convex QPs.

>>> import frpqp
>>> sol = frpqp.solve(initial, final, T=30, eps=10)   # doctest: +SKIP

The layers, each importing only from those before it: basis -> problem ->
trajectory -> certificate -> qp -> scp -> solve; the hybrid system (formations,
library, graph, controller, automaton, simulator) builds on ``solve``.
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
