"""The ``"auto"`` backend: DAQP or Clarabel by the QP's size, and a second opinion before a QP is called infeasible.

DAQP (dense, dual active set) solves the small QPs of formation-size problems in tens of
microseconds, where OSQP's operator splitting needs hundreds of iterations on the
near-parallel separation rows; beyond dense sizes Clarabel's sparse interior point (OSQP where
Clarabel is not installed). Which one is decided at every :meth:`setup` (a new pattern) by
:func:`frpqp.qp.select.auto_backend`.
An active-set method can stall or report infeasibility on degenerate rows where an interior
point method finds the optimum: a failed or "infeasible" answer of the chosen backend is
checked by Clarabel on the same data before it is passed on; a backend whose answer Clarabel
had to replace is in trouble and left: Clarabel solves every later QP of this backend, new
patterns included (measured on the corpus: DAQP failing only after 2-4 s of retries where
Clarabel certifies in 0.2-0.4 s).
"""

from __future__ import annotations

import scipy.sparse as sp

from ..arrays import Array
from .base import QPBackend, QPResult, SOCBlocks, refuse_unknown_settings

__all__ = ["AutoBackend"]


class AutoBackend(QPBackend):
    """DAQP or Clarabel, chosen per pattern; Clarabel as the second opinion of a DAQP failure.

    Parameters
    ----------
    **settings
        None are taken: the backends it picks take different settings (DAQP none), so any one is a
        TypeError; name the backend (``make_backend("clarabel", ...)``) to pass settings.
    """

    persistent = True

    def __init__(self, **settings: object) -> None:
        super().__init__()
        refuse_unknown_settings("auto", settings, set())
        self._settings = settings
        self._inner: QPBackend | None = None
        self._checked: QPBackend | None = None  # Clarabel, set up on demand for the current data
        self.left: str | None = None  # the backend left after a failure Clarabel answered (then Clarabel only)

    @property
    def name(self) -> str:  # type: ignore[override]
        """``"auto"`` before the first setup, then the name of the backend it chose."""
        return "auto" if self._inner is None else self._inner.name

    def setup(
        self, P: sp.csc_matrix, q: Array, A: sp.csc_matrix, l: Array, u: Array, soc: SOCBlocks | None = None
    ) -> None:
        """Choose the backend for this pattern and set it up; its copy of the problem is this one's (no second copy).

        Parameters
        ----------
        P : scipy.sparse.csc_matrix, shape (n, n)
            The positive semidefinite Hessian (both triangles stored).
        q : ndarray, shape (n,)
            The linear cost.
        A : scipy.sparse.csc_matrix, shape (m, n)
            The rows; their pattern is fixed until the next setup.
        l, u : ndarray, shape (m,)
            Bounds ``l <= A x <= u``.
        soc : SOCBlocks, optional
            Refused (the backends it picks take no cones here).
        """
        from . import make_backend
        from .select import auto_backend

        if soc is not None:
            raise ValueError(f"backend {self.name!r} takes no second-order cones")
        m, n = A.shape
        name = "clarabel" if self.left is not None else auto_backend((m, n), A.nnz)
        if self._inner is None or self._inner.name != name:  # the same backend takes the new pattern itself
            self._inner = make_backend(name, **self._settings)
        self._inner.setup(P, q, A, l, u)
        self._share()
        self._ready = True
        self._checked = None

    def _setup(self) -> None:  # setup() is overridden: the inner backend keeps the problem
        raise NotImplementedError

    def update(
        self,
        *,
        q: Array | None = None,
        Ax: Array | None = None,
        l: Array | None = None,
        u: Array | None = None,
        Px: Array | None = None,
    ) -> None:
        """Replace values in the chosen backend (the one copy of the problem).

        Parameters
        ----------
        q : ndarray, shape (n,), optional
            A new linear cost.
        Ax : ndarray, shape (nnz(A),), optional
            New values of A, in the order of ``A.data``.
        l, u : ndarray, shape (m,), optional
            New bounds.
        Px : ndarray, shape (nnz(P),), optional
            New values of P.
        """
        if not self._ready or self._inner is None:
            raise RuntimeError("QPBackend.update before setup")
        self._inner.update(q=q, Ax=Ax, l=l, u=u, Px=Px)
        self._share()
        self._checked = None

    def _share(self) -> None:
        inner = self._inner
        assert inner is not None
        self.P, self.q, self.A, self.l, self.u, self.soc = inner.P, inner.q, inner.A, inner.l, inner.u, None

    def solve(self, x0: Array | None = None) -> QPResult:
        """Solve with the chosen backend; a failure or an infeasibility is checked by Clarabel first.

        Parameters
        ----------
        x0 : ndarray, shape (n,), optional
            A warm start, passed to the chosen backend (not to Clarabel's second opinion).
        """
        assert self._inner is not None
        res = self._inner.solve(x0)
        if res.ok and res.x is not None:
            return res
        from . import make_backend, persistent_backends

        if "clarabel" not in persistent_backends() or self._inner.name == "clarabel":
            return res
        if self._checked is None:
            self._checked = make_backend("clarabel")
            self._checked.setup(self.P, self.q, self.A, self.l, self.u)
        second = self._checked.solve()
        if second.ok and second.x is not None:
            self.left, self._inner, self._checked = self._inner.name, self._checked, None  # leave it
            self._share()
            return second
        return second if second.infeasible else res
