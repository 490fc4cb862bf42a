"""Persistent PIQP and ProxQP backends, plugged into frpqp as QPBackend instances.

Both solvers keep a problem and accept new values for the same sparsity pattern
(``piqp.SparseSolver.update``, ``proxsuite.proxqp.sparse.QP.update``), so the SCP's
fixed pattern (frpqp/qp/base.py) maps onto them the way it maps onto OSQP and
Clarabel: ``l <= A x <= u`` is split once into equality rows (l == u) and two-sided
inequality rows, and later ``Ax`` values are scattered into those two matrices
through index maps computed at set-up.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from frpqp.qp.base import QPBackend, QPResult

_INF = 1e20  # ProxQP's "no bound"


def _split(A: sp.csc_matrix, l: np.ndarray, u: np.ndarray):  # noqa: E741
    """Equality and inequality row blocks of A, with maps from A.data to their .data."""
    eq = np.isfinite(l) & np.isfinite(u) & (l == u)
    tagged = sp.csc_matrix((np.arange(1, A.nnz + 1, dtype=float), A.indices, A.indptr), shape=A.shape).tocsr()
    E = sp.csc_matrix(tagged[eq])
    G = sp.csc_matrix(tagged[~eq])
    e_idx = E.data.astype(np.int64) - 1
    g_idx = G.data.astype(np.int64) - 1
    E.data = A.data[e_idx]
    G.data = A.data[g_idx]
    return eq, E, e_idx, G, g_idx


class PIQPBackend(QPBackend):
    """PIQP (proximal interior point), sparse, set up once; values updated in place."""

    name = "piqp(persistent)"
    persistent = True

    def __init__(self, **settings: object) -> None:
        super().__init__()
        import piqp

        self._piqp = piqp
        self._settings = settings

    def _setup(self) -> None:
        self._eq, E, self._e_idx, G, self._g_idx = _split(self.A, self.l, self.u)
        self._E, self._G = E, G
        s = self._piqp.SparseSolver()
        s.settings.verbose = False
        for k, v in self._settings.items():
            setattr(s.settings, k, v)
        ineq = ~self._eq
        s.setup(sp.triu(self.P, format="csc"), self.q, E, self.l[self._eq], G, self.l[ineq], self.u[ineq])
        self._solver = s

    def _update(self, *, q, Ax, l, u, Px) -> None:  # noqa: E741
        kw: dict[str, object] = {}
        if Px is not None:
            kw["P"] = sp.triu(self.P, format="csc")
        if q is not None:
            kw["c"] = self.q
        if Ax is not None:
            self._E.data = self.A.data[self._e_idx]
            self._G.data = self.A.data[self._g_idx]
            kw["A"] = self._E
            kw["G"] = self._G
        if l is not None or u is not None:
            ineq = ~self._eq
            kw["b"] = self.l[self._eq]
            kw["h_l"] = self.l[ineq]
            kw["h_u"] = self.u[ineq]
        if kw:
            self._solver.update(**kw)

    def solve(self, x0=None) -> QPResult:
        status = self._solver.solve()
        ok = status == self._piqp.PIQP_SOLVED
        infeasible = status == self._piqp.PIQP_PRIMAL_INFEASIBLE
        x = np.array(self._solver.result.x) if ok else None
        return QPResult(x=x, ok=ok, status=str(status), infeasible=infeasible)


class ProxQPBackend(QPBackend):
    """ProxQP (proximal augmented Lagrangian), sparse, set up once, warm-started from the previous result."""

    name = "proxqp(persistent)"
    persistent = True

    def __init__(self, eps_abs: float = 1e-9, **settings: object) -> None:
        super().__init__()
        from proxsuite import proxqp

        self._proxqp = proxqp
        self._settings = {"eps_abs": eps_abs, "eps_rel": 0.0, **settings}

    def _bounds(self):
        ineq = ~self._eq
        lo = np.where(np.isfinite(self.l[ineq]), self.l[ineq], -_INF)
        up = np.where(np.isfinite(self.u[ineq]), self.u[ineq], _INF)
        return self.l[self._eq], lo, up

    def _setup(self) -> None:
        self._eq, E, self._e_idx, G, self._g_idx = _split(self.A, self.l, self.u)
        self._E, self._G = E, G
        n = self.A.shape[1]
        qp = self._proxqp.sparse.QP(n, E.shape[0], G.shape[0])
        qp.settings.verbose = False
        for k, v in self._settings.items():
            setattr(qp.settings, k, v)
        qp.settings.initial_guess = self._proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        b, lo, up = self._bounds()
        qp.init(sp.csc_matrix(self.P), self.q, E, b, G, lo, up)
        self._qp = qp
        self._first = True

    def _update(self, *, q, Ax, l, u, Px) -> None:  # noqa: E741
        kw: dict[str, object] = {}
        if Px is not None:
            kw["H"] = sp.csc_matrix(self.P)
        if q is not None:
            kw["g"] = self.q
        if Ax is not None:
            self._E.data = self.A.data[self._e_idx]
            self._G.data = self.A.data[self._g_idx]
            kw["A"] = self._E
            kw["C"] = self._G
        if l is not None or u is not None:
            kw["b"], kw["l"], kw["u"] = self._bounds()
        if kw:
            self._qp.update(**kw)

    def solve(self, x0=None) -> QPResult:
        self._qp.solve()
        info = self._qp.results.info
        st = self._proxqp.QPSolverOutput
        ok = info.status == st.PROXQP_SOLVED
        infeasible = info.status == st.PROXQP_PRIMAL_INFEASIBLE
        x = np.array(self._qp.results.x) if ok else None
        return QPResult(x=x, ok=ok, status=str(info.status), infeasible=infeasible)
