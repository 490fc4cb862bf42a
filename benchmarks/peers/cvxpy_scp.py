"""The same SCP, with every QP modelled in CVXPY.

The sequential convexification (rows, moving rows, slacks, stopping rule, continuous-time
certificate) is frpqp's own; only the QP of each iteration is written as a CVXPY
problem and solved through CVXPY, the way a CVXPY user would write it. The time
difference to frpqp is what the modelling layer costs against a persistent solver.
"""

from __future__ import annotations

import numpy as np

from frpqp.qp.base import QPBackend, QPResult


class CvxpyBackend(QPBackend):
    """Builds ``min 1/2 x'Px + q'x s.t. l <= Ax <= u`` in CVXPY at every solve."""

    persistent = False

    def __init__(self, solver: str = "CLARABEL") -> None:
        super().__init__()
        import cvxpy as cp

        self._cp = cp
        self._solver = solver
        self.name = f"cvxpy+{solver.lower()}"

    def _setup(self) -> None:
        return None

    def solve(self, x0=None) -> QPResult:
        cp = self._cp
        A = self.A.tocsr()
        x = cp.Variable(A.shape[1])
        diag = self.P.diagonal()
        objective = 0.5 * cp.sum(cp.multiply(diag, cp.square(x))) + self.q @ x
        lo, up = np.isfinite(self.l), np.isfinite(self.u)
        constraints = [A[lo] @ x >= self.l[lo]]
        if up.any():
            constraints.append(A[up] @ x <= self.u[up])
        prob = cp.Problem(cp.Minimize(objective), constraints)
        prob.solve(solver=self._solver)
        ok = prob.status in ("optimal", "optimal_inaccurate") and x.value is not None
        return QPResult(
            x=np.asarray(x.value) if ok else None,
            ok=ok,
            status=str(prob.status),
            infeasible=prob.status == "infeasible",
        )
