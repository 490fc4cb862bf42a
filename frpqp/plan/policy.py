"""The one home of ``"auto"``: which method and QP backend to try, in which order, and when to move on.

:func:`attempts` turns a problem and the requested method and backend into an ordered tuple of
:class:`Plan`; :func:`frpqp.plan.scp.run_scp` runs them in order until one certifies and records
each on the solution (:attr:`Solution.attempts <frpqp.solution.Solution.attempts>`). Every
threshold of the choice is written here once.

For ``method="auto"``, ``backend="auto"``:

1. With speed or acceleration limits: Clarabel first, whose exact second-order cones are a few
   rows where DAQP's and OSQP's polytopes are many.
2. The group's own attempt: one central QP while the free coefficients fit dense storage
   (:data:`CENTRAL_MAX`), its QPs by the ``"auto"`` QP backend (DAQP while the QP is dense-sized,
   Clarabel beyond: :func:`frpqp.qp.select.auto_backend`, with Clarabel's second opinion on a
   DAQP failure: :class:`frpqp.qp.auto.AutoBackend`); beyond, the consensus step (the central QP
   by consensus ADMM, :mod:`frpqp.plan.consensus`), or per-vehicle split QPs where vehicles have
   limits, regions or obstacles; the central QP after them should they not certify.
   From :data:`~frpqp.plan.clusters.CLUSTER_MIN` vehicles without limits, regions or obstacles,
   before all that: the loop on the sub-problem of the vehicles whose straight paths conflict,
   the others kept on them (:mod:`frpqp.plan.clusters`; skipped when half the group conflicts).
3. Before calling a formation-size problem infeasible (separation or iterations), one more
   central solve with Clarabel: an active set's iterates can settle in a corner an interior
   point avoids. Not where the problem is proved to have no solution: on a line (D = 1), two
   vehicles whose order differs at t = 0 and t = T must meet (:func:`swap_on_a_line`); there
   the second opinion took 3 to 5 s to agree (the corpus's ``oned`` category). Nor after an
   attempt whose QP chain had already handed its QPs to Clarabel (:meth:`Plan.repeats`).

An explicit method or backend is tried as asked (a split solve falls back on the central one
only for ``method="auto"``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..problem import Problem
from ..qp import QPBackend
from .clusters import CLUSTER_MIN

__all__ = [
    "Plan",
    "attempts",
    "CENTRAL_MAX",
    "CENTRAL_SYMMETRIC_MAX",
    "CLUSTERS",
    "is_auto",
    "backend_label",
    "swap_on_a_line",
]

CENTRAL_MAX = 300  # free coefficients up to which method="auto" solves one central QP
CENTRAL_SYMMETRIC_MAX = 1200  # the same, when the first point is the roundabout (symmetric swaps)
CLUSTERS = "clusters"  # the plan that solves the conflicting vehicles only (:mod:`frpqp.plan.clusters`)
_SECOND_OPINION = ("separation", "max_iter")  # the verdicts Clarabel's central solve checks first


@dataclass(frozen=True)
class Plan:
    """One attempt to run: a method (a registered step) and a QP backend, and when it runs.

    Attributes
    ----------
    method : str
        A step of :data:`frpqp.plan.step.STEPS`, or :data:`CLUSTERS`.
    backend : str, QPBackend or tuple of them
        As :class:`~frpqp.plan.scp.SCPOptions` takes it.
    reason : str
        Why it is tried (recorded on the solution).
    after : tuple of str or None
        Runs only when the attempt before it failed with one of these kinds (an
        :class:`~frpqp.errors.InfeasibleError`'s ``kind``, ``"solver"`` for a
        :class:`~frpqp.errors.SolverError`, ``"*"`` for any); None: after any infeasibility. The
        first plan always runs.
    verdict : bool
        Its failure is the solve's verdict; False for a second opinion, whose failure leaves the
        earlier verdict standing.
    centralise : bool
        A split attempt whose first point is the roundabout of a symmetric swap solves central QPs
        instead (midpoint splits pull every vehicle towards the centre at once and oscillate).
    """

    method: str
    backend: str | QPBackend | tuple[str | QPBackend, ...]
    reason: str
    after: tuple[str, ...] | None = None
    verdict: bool = True
    centralise: bool = False

    def runs_after(self, kind: str) -> bool:
        """Whether this plan runs after an attempt that failed with ``kind``.

        Parameters
        ----------
        kind : str
            The kind of the failure (an :class:`~frpqp.errors.InfeasibleError`'s ``kind``, or ``"solver"``).
        """
        if self.after is None:
            return kind != "solver"
        return "*" in self.after or kind in self.after

    def repeats(self, used: str) -> bool:
        """Whether this plan is a second opinion from the backend whose QPs already gave the verdict.

        Its QP backend chain had moved on to that backend during the attempt that failed (a DAQP
        failure hands the QP to Clarabel): a second opinion from it repeats the verdict (the corpus's
        ``oned-03``: as many QPs again, the same answer).

        Parameters
        ----------
        used : str
            The backend that solved the failed attempt's last QPs (:attr:`Step.name
            <frpqp.plan.step.Step.name>`).
        """
        return not self.verdict and isinstance(self.backend, str) and self.backend == used


def is_auto(backend: Any) -> bool:
    """Whether ``backend`` is the plain ``"auto"``.

    Parameters
    ----------
    backend : object
        The backend asked for.
    """
    return isinstance(backend, str) and backend.strip().lower() == "auto"


def backend_label(backend: Any) -> str:
    """A backend request as text: a name, an instance's name, or names joined by commas.

    Parameters
    ----------
    backend : str, QPBackend or sequence of them
        The backend asked for.
    """
    if isinstance(backend, QPBackend):
        return backend.name or type(backend).__name__
    if isinstance(backend, (tuple, list)):
        return ",".join(backend_label(b) for b in backend)
    return str(backend)


def swap_on_a_line(problem: Problem) -> tuple[int, int] | None:
    """A pair of vehicles on a line (D = 1) whose order at t = T is not their order at t = 0, or None.

    Their difference is continuous and changes sign, so it is zero at some time: no trajectory keeps
    them eps apart, whatever the backend. Any such pair has one that is adjacent in the start order.

    Parameters
    ----------
    problem : Problem
        The problem (only D = 1 can have such a pair).
    """
    if problem.dim != 1 or problem.n_vehicles < 2:
        return None
    order = np.argsort(problem.initial.p[:, 0], kind="stable")
    end = problem.final.p[order, 0]
    k = np.flatnonzero(end[1:] < end[:-1])  # end points at distance >= eps > 0: no ties
    if not k.size:
        return None
    i, j = int(order[k[0]]), int(order[k[0] + 1])
    return (min(i, j), max(i, j))


def _n_free(problem: Problem) -> int:
    return problem.n_vehicles * problem.dim * (problem.K - 3)


def _group(problem: Problem, method: str, backend: Any, why: str) -> list[Plan]:
    """The group's own attempt: central for formation sizes, split beyond (the central one after it)."""
    n_z = _n_free(problem)
    if method == "central" or (method == "auto" and n_z <= CENTRAL_MAX):
        reason = why or ("asked for" if method == "central" else f"{n_z} free coefficients <= {CENTRAL_MAX}: one QP")
        return [Plan("central", backend, reason)]
    if method != "auto":
        return [Plan(method, backend, why or "asked for")]
    if not (problem.v_max is not None or problem.a_max is not None or problem.regions or problem.obstacles):
        # The consensus step reaches the central optimum (measured J / LB 1.2-1.4 on the swarm protocol,
        # where split QPs give 3-9). Vehicles with rows of their own (limits, regions, obstacles) would
        # make its vehicle update a QP per ADMM iteration: split QPs for those.
        consensus = Plan(
            "consensus",
            backend,
            why or f"{n_z} free coefficients > {CENTRAL_MAX}: consensus ADMM",
            centralise=n_z <= CENTRAL_SYMMETRIC_MAX,  # symmetric swaps: the roundabout's few pairs, central
        )
        return [consensus, Plan("central", backend, "the consensus iteration did not certify")]
    split = Plan(
        "split",
        backend,
        why or f"{n_z} free coefficients > {CENTRAL_MAX}: one QP per vehicle",
        centralise=n_z <= CENTRAL_SYMMETRIC_MAX,
    )
    return [split, Plan("central", backend, "the split iteration did not certify")]


def attempts(problem: Problem, method: str, backend: Any, clusters: bool = True) -> tuple[Plan, ...]:
    """The ordered attempts for ``problem`` with the requested ``method`` and ``backend``.

    Parameters
    ----------
    problem : Problem
        The problem to solve.
    method : str
        ``"auto"`` or a registered step.
    backend : str, QPBackend or sequence of them
        The backend asked for.
    clusters : bool, default True
        ``False`` leaves out the clustered attempt (for the sub-problems it solves).
    """
    auto = is_auto(backend)
    limits = problem.v_max is not None or problem.a_max is not None
    plans: list[Plan] = []
    if clusters and method == "auto" and _n_free(problem) > CENTRAL_MAX and problem.n_vehicles >= CLUSTER_MIN:
        if not (limits or problem.regions or problem.obstacles):
            n = problem.n_vehicles
            plans.append(Plan(CLUSTERS, backend, f"{n} vehicles >= {CLUSTER_MIN}: the conflicting ones first"))
            rest = _group(problem, method, backend, "")
            return (*plans, replace(rest[0], after=("*",)), *rest[1:])  # the whole group, however that failed
    if auto and limits:
        # Speed and acceleration limits: Clarabel's exact cones (the corpus's limits category:
        # Clarabel certifies 25 of 25 at a median of 66 ms, auto's polytopes 20 with 5 timeouts).
        plans += _group(problem, method, "clarabel", "speed or acceleration limits: Clarabel's exact cones")
        rest = _group(problem, method, backend, "")
        plans += [Plan(rest[0].method, backend, "the cones did not certify: polytopes", after=("*",))]
        plans += rest[1:]
        return tuple(plans)
    plans += _group(problem, method, backend, "")
    if auto and _n_free(problem) <= CENTRAL_SYMMETRIC_MAX and swap_on_a_line(problem) is None:
        # "auto" never gives up where another backend certifies (the corpus: 10 instances DAQP
        # calls infeasible and OSQP and Clarabel certify).
        plans.append(
            Plan(
                "central",
                "clarabel",
                "Clarabel's second opinion before calling the problem infeasible",
                after=_SECOND_OPINION,
                verdict=False,
            )
        )
    return tuple(plans)
