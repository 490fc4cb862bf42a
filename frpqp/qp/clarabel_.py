"""Persistent Clarabel backend (interior point): data updates without a new solver."""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.sparse as sp

from ..arrays import Array
from .base import (
    QPBackend,
    QPResult,
    bound_masks,
    refuse_unknown_settings,
    split_bounds,
    stacked_rhs,
    take_values,
    upper_triangle,
)

__all__ = ["ClarabelBackend"]


class ClarabelBackend(QPBackend):
    """Clarabel; ``l <= A x <= u`` becomes zero- and nonnegative-cone rows once, then values update.

    Parameters
    ----------
    **settings
        Attributes of ``clarabel.DefaultSettings`` (e.g. ``tol_gap_abs=1e-12``), set over this
        backend's defaults; a name Clarabel does not have is a TypeError here.
    """

    name = "clarabel"
    persistent = True
    supports_soc = True

    def __init__(self, **settings: object) -> None:
        super().__init__()
        import clarabel

        self._clarabel = clarabel
        if settings:
            refuse_unknown_settings(
                "clarabel", settings, {k for k in dir(clarabel.DefaultSettings()) if not k.startswith("_")}
            )
        self._settings = settings
        self._solver: Any = None

    def _make_settings(self) -> object:
        st = self._clarabel.DefaultSettings()
        st.verbose = False
        st.presolve_enable = False  # data updates need the whole problem kept
        st.input_sparse_dropzeros = False
        st.tol_gap_abs = 1e-10
        st.tol_gap_rel = 1e-10
        st.tol_feas = 1e-10
        for k, v in self._settings.items():
            setattr(st, k, v)
        return st

    def _setup(self) -> None:
        G, h, E, b = split_bounds(self.A, self.l, self.u)
        self._masks = bound_masks(self.l, self.u)  # which sides are finite stays fixed
        blocks = [E, G]
        soc = self.soc
        self._soc_b = np.empty(0)
        if soc is not None:  # constant cone rows, tagged after A's own entries
            S = sp.csc_matrix(soc.G)
            blocks.append(
                sp.csc_matrix((self.A.nnz + 1 + np.arange(S.nnz, dtype=float), S.indices, S.indptr), shape=S.shape)
            )
            self._soc_values = S.data.copy()
            self._soc_b = soc.b
        tagged = sp.vstack(blocks, format="csc")
        self._tags = tagged.data.copy()
        M = sp.csc_matrix((take_values(self._tags, self._values()), tagged.indices, tagged.indptr), shape=tagged.shape)
        cones = []
        if E.shape[0]:
            cones.append(self._clarabel.ZeroConeT(E.shape[0]))
        if G.shape[0]:
            cones.append(self._clarabel.NonnegativeConeT(G.shape[0]))
        if soc is not None:
            cones += [self._clarabel.SecondOrderConeT(d) for d in soc.dims]
        self._solver = self._clarabel.DefaultSolver(
            upper_triangle(self.P), self.q, M, np.concatenate([b, h, self._soc_b]), cones, self._make_settings()
        )

    def _values(self) -> Array:
        """A's values, then the constant cone rows' values (what the tags index)."""
        return self.A.data if self.soc is None else np.concatenate([self.A.data, self._soc_values])

    def _update(self, *, q: Array | None, Ax: Array | None, l: Array | None, u: Array | None, Px: Array | None) -> None:
        kwargs: dict[str, object] = {}
        if Px is not None:
            kwargs["P"] = upper_triangle(self.P).data
        if q is not None:
            kwargs["q"] = self.q
        if Ax is not None:
            kwargs["A"] = take_values(self._tags, self._values())
        if l is not None or u is not None:
            kwargs["b"] = np.concatenate([stacked_rhs(self.l, self.u, self._masks), self._soc_b])
        if kwargs:
            self._solver.update(**kwargs)

    def solve(self, x0: Array | None = None) -> QPResult:
        """Solve (interior point: no warm start).

        Parameters
        ----------
        x0 : ndarray, shape (n,), optional
            Ignored (Clarabel starts from its own central point).
        """
        sol = self._solver.solve()
        st = self._clarabel.SolverStatus
        ok = sol.status in (st.Solved, st.AlmostSolved)
        infeasible = sol.status in (st.PrimalInfeasible, st.AlmostPrimalInfeasible)
        return QPResult(x=np.array(sol.x) if ok else None, ok=ok, status=str(sol.status), infeasible=infeasible)
