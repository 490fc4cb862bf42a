"""A replan's solve that cannot certify: its iterate has stopped moving, or converges short of eps.

A replan's solve from a state no plan starts from (a pair closing too fast to turn apart with the
polynomials' order) keeps its slacks however the penalty rises: its iterates converge to a point
that breaks eps, ever more slowly. :class:`Stall` tells it from the iterates, so that the brake is
the answer at once rather than at the deadline:

- **no move**: :data:`STALLED` QPs in a row return the same iterate (to 1e-9);
- **short of eps**: the iterate's moves shrink geometrically (by :data:`CONTRACTION` or more per QP,
  three in a row), so that all it can still move adds up to a bound ``rest`` (a geometric series),
  and its certified minimum separation plus twice ``rest`` stays below eps: no later iterate comes
  to eps. Every move is bounded over the whole interval (the changes of the position's Legendre
  series, ``|P_k| <= 1`` on [-1, 1], in the separation's norm), so only the series' ratio is
  extrapolated. The iterate is certified once the rest is small (below 1e-3 eps) and again once it
  has fallen below half the separation still missing then: at most twice per solve.
"""

from __future__ import annotations

import numpy as np

from ..plan.certificate import certify
from ..problem import Problem
from ..trajectory import Trajectory

__all__ = ["STALLED", "CONTRACTION", "Stall"]

STALLED = 4  # QPs in a row that return the same iterate: the solve is stuck

CONTRACTION = 0.5  # moves shrinking by this factor or more per QP, three in a row: converging geometrically

_SMALL = 1e-3  # of eps: the rest below which a converging iterate is first certified


class Stall:
    """Watches a solve's iterates for a stall (see the module): call it with every new iterate.

    Parameters
    ----------
    problem : Problem
        The problem solved (its eps and ellipsoid; its bounds certify an iterate).
    """

    def __init__(self, problem: Problem) -> None:
        self.problem = problem
        self.unmoved = 0  # QPs in a row that returned the same iterate
        self.moves: list[float] = []  # bounds of the last moves of any vehicle, in the separation's norm
        self.missing: float | None = None  # eps less a converging iterate's certified minimum separation
        self.certified = 0  # certificates made

    def __call__(self, prev: Trajectory, traj: Trajectory) -> str:
        """Why the solve has stalled at ``traj`` (after ``prev``), or "" when it has not.

        Parameters
        ----------
        prev : Trajectory
            The iterate before.
        traj : Trajectory
            The new iterate.
        """
        self.unmoved = self.unmoved + 1 if np.allclose(prev.coef, traj.coef, rtol=1e-9, atol=1e-12) else 0
        if self.unmoved >= STALLED:
            return f"{STALLED} QPs without a move"
        pr = self.problem
        scale = 1.0 if pr.ellipsoid is None else 1.0 / np.asarray(pr.ellipsoid)
        change = np.abs(traj.series[0] - prev.series[0]).sum(axis=-1) * scale  # (N, D): |change| bounds per axis
        self.moves = [*self.moves[-2:], float(np.max(np.linalg.norm(change, axis=-1)))]
        if len(self.moves) < 3 or pr.n_vehicles < 2 or min(self.moves[:2]) <= 0.0:
            return ""
        m0, m1, m2 = self.moves
        q = max(m1 / m0, m2 / m1)
        if not q <= CONTRACTION:
            return ""
        rest = 2.0 * m2 * q / (1.0 - q)  # what any pair's distance can still change by, at this rate
        if rest > (_SMALL * pr.eps if self.missing is None else 0.5 * self.missing):
            return ""
        self.certified += 1
        self.missing = pr.eps - certify(Trajectory(pr, traj.coef)).min_separation
        if self.missing > rest:
            return f"converging {self.missing:.3g} short of eps"
        return ""
