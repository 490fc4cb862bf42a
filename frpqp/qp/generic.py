"""Generic backend: any solver qpsolvers knows, rebuilt at every call (qpsolvers has no update)."""

from __future__ import annotations

import warnings

import numpy as np
import scipy.sparse as sp

from ..arrays import Array
from .base import QPBackend, QPResult, bound_masks, split_bounds, stacked_rhs, take_values

__all__ = ["QpsolversBackend"]


class QpsolversBackend(QPBackend):
    """``qpsolvers.solve_problem`` with the named solver; sparse where the solver takes sparse input.

    Parameters
    ----------
    solver : str
        A solver name qpsolvers knows (``qpsolvers.available_solvers``).
    **settings
        Passed to ``qpsolvers.solve_problem`` at every solve, which passes them on to that
        solver (qpsolvers documents each solver's own).
    """

    persistent = False

    def __init__(self, solver: str, **settings: object) -> None:
        super().__init__()
        import qpsolvers

        self._qpsolvers = qpsolvers
        self.name = solver
        self._settings = settings

    def _setup(self) -> None:
        G, _, E, _ = split_bounds(self.A, self.l, self.u)
        self._split = (G, E)
        self._masks = bound_masks(self.l, self.u)

    def solve(self, x0: Array | None = None) -> QPResult:
        """Build the qpsolvers problem from the stored data and solve it.

        Parameters
        ----------
        x0 : ndarray, shape (n,), optional
            Passed to qpsolvers as ``initvals`` (solvers that take no warm start ignore it).
        """
        G_tag, E_tag = self._split
        G = sp.csc_matrix((take_values(G_tag.data, self.A.data), G_tag.indices, G_tag.indptr), shape=G_tag.shape)
        E = sp.csc_matrix((take_values(E_tag.data, self.A.data), E_tag.indices, E_tag.indptr), shape=E_tag.shape)
        rhs = stacked_rhs(self.l, self.u, self._masks)
        b, h = rhs[: E.shape[0]], rhs[E.shape[0] :]
        P = self.P
        dense = self.name in self._qpsolvers.dense_solvers and self.name not in self._qpsolvers.sparse_solvers
        if dense:
            P, G, E = P.toarray(), G.toarray(), E.toarray()
        problem = self._qpsolvers.Problem(
            P,
            self.q,
            G if G.shape[0] else None,
            h if G.shape[0] else None,
            E if E.shape[0] else None,
            b if E.shape[0] else None,
        )
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            sol = self._qpsolvers.solve_problem(problem, solver=self.name, initvals=x0, **self._settings)  # type: ignore[arg-type]
        ok = bool(sol.found) and sol.x is not None and bool(np.all(np.isfinite(sol.x)))
        return QPResult(x=np.asarray(sol.x) if ok else None, ok=ok, status="found" if ok else "not found")
