"""The paper's reference instance, its experiment and its figures.

"Hybrid System Design for Formations of Autonomous Vehicles": 1 real and 3 virtual
helicopters, four planar formations around a stationary group center, switched
line -> diamond -> wedge -> rectangle -> line. The instance's data (formations,
sequence, T, eps, K, UAV1's region, limits, gains) are in :mod:`frpqp.paper.instance`
and re-exported here; :mod:`frpqp.paper.run` flies the experiment and
:mod:`frpqp.paper.figures` draws it.
"""

from __future__ import annotations

from typing import Any

from .instance import (
    K,
    T,
    a_max,
    center,
    data,
    eps,
    eta,
    formation_set,
    formations,
    name,
    omega_n,
    problem,
    reconfigurations,
    region,
    sequence,
    v_max,
    vehicles,
)

__all__ = [
    "name",
    "formations",
    "sequence",
    "center",
    "T",
    "eps",
    "K",
    "region",
    "v_max",
    "a_max",
    "eta",
    "omega_n",
    "vehicles",
    "data",
    "problem",
    "reconfigurations",
    "formation_set",
    "experiment",
]


def experiment(*args: Any, **kwargs: Any) -> Any:
    """Run the paper's experiment; see :func:`frpqp.paper.run.experiment` for the arguments.

    ``frpqp.paper.experiment(seed=0, wind=True, communication="sync")`` returns a record with
    ``t``, ``desired``, ``actual``, ``switches`` and ``modes``. The experiment sits on the
    simulator, a layer above the solver, so it is imported on first use.

    Parameters
    ----------
    *args, **kwargs
        Passed to :func:`frpqp.paper.run.experiment` (``seed``, ``wind``, ``communication``, ...).
    """
    from .run import experiment as run

    return run(*args, **kwargs)
