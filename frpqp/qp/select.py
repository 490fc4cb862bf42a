"""Which backend solves a QP: the ``"auto"`` rule, and the chain of fallbacks should one fail."""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
import scipy.sparse as sp

from ..arrays import Array
from ..errors import BackendError, BackendFallbackWarning, FrpqpError, SolverError
from . import make_backend, persistent_backends
from .base import QPBackend, SOCBlocks

__all__ = ["BackendFallbackWarning", "BackendChain", "auto_backend", "backend_names"]


# "auto" picks DAQP for QPs of up to DAQP_VARIABLES variables (slacks included), and of up to
# DAQP_MAX_VARIABLES whose rows couple DAQP_ROW_ENTRIES coefficients or more on average (both while
# A fits DAQP's dense storage).
DAQP_VARIABLES = 300
DAQP_MAX_VARIABLES = 600
DAQP_ROW_ENTRIES = 30


class BackendChain:
    """The requested backend, and the next installed ones should it fail (in setup, update or solve).

    The problem lives in the current backend (:class:`~frpqp.qp.QPBackend` keeps its own
    copy, updated in place); a fallback is set up from the failed backend's copy.

    Parameters
    ----------
    names : tuple of str or QPBackend
        The backend first, then its fallbacks in order (names are made with
        :func:`frpqp.qp.make_backend` when their turn comes).
    """

    def __init__(self, names: tuple[str | QPBackend, ...]) -> None:
        first, *self._rest = names
        self.backend: QPBackend = first if isinstance(first, QPBackend) else make_backend(first)
        self._pending: tuple[Any, ...] | None = None  # a problem the backend has not taken yet

    def _problem(self) -> tuple[Any, ...]:
        if self._pending is not None:
            return self._pending
        b = self.backend
        return (b.P, b.q, b.A, b.l, b.u, b.soc)

    def _switch(self, reason: str) -> None:
        failed = self.backend.name
        problem = self._problem()
        soc = problem[5]
        while True:
            if not self._rest:
                raise SolverError(f"QP backend {failed!r} {reason}, and no other backend is left to try")
            nxt = self._rest.pop(0)
            candidate = nxt if isinstance(nxt, QPBackend) else make_backend(nxt)
            if soc is None or candidate.supports_soc:
                break
        self.backend = candidate
        warnings.warn(
            f"QP backend {failed!r} {reason}; falling back to {self.backend.name!r}",
            BackendFallbackWarning,
            stacklevel=5,
        )
        self._setup_current(problem)

    def _setup_current(self, problem: tuple[Any, ...]) -> None:
        self._pending = problem
        try:
            self.backend.setup(*problem)
        except FrpqpError:
            raise
        except Exception as exc:  # a backend's own failure, whatever its type
            self._switch(f"failed in setup ({type(exc).__name__}: {exc})")
            return
        self._pending = None

    def setup(
        self, P: sp.csc_matrix, q: Array, A: sp.csc_matrix, l: Array, u: Array, soc: SOCBlocks | None = None
    ) -> None:
        """Set a new problem up in the current backend (falling back should it fail).

        Parameters
        ----------
        P : scipy.sparse.csc_matrix, shape (n, n)
            The positive semidefinite Hessian (both triangles stored).
        q : ndarray, shape (n,)
            The linear cost.
        A : scipy.sparse.csc_matrix, shape (m, n)
            The rows; their pattern is fixed until the next setup.
        l, u : ndarray, shape (m,)
            Bounds ``l <= A x <= u`` (``-inf`` / ``inf`` where a side is absent).
        soc : SOCBlocks, optional
            Second-order cone rows, for a backend that :attr:`supports_soc`.
        """
        self._setup_current((P, q, A, l, u, soc))

    def update(self, *, Ax: Array, l: Array, q: Array | None = None, Px: Array | None = None) -> None:
        """Update values in the current backend (falling back should it fail).

        Parameters
        ----------
        Ax : ndarray, shape (nnz(A),)
            New values of A, in the order of ``A.data``.
        l : ndarray, shape (m,)
            New lower bounds.
        q : ndarray, shape (n,), optional
            A new linear cost.
        Px : ndarray, shape (nnz(P),), optional
            New values of P.
        """
        try:
            self.backend.update(q=q, Ax=Ax, l=l, Px=Px)
        except FrpqpError:
            raise
        except Exception as exc:
            self._switch(f"failed in update ({type(exc).__name__}: {exc})")

    def solve(self, x0: Array | None) -> Any:
        """Solve, warm-started at x0; a backend that fails or gives no usable point hands over.

        Parameters
        ----------
        x0 : ndarray, shape (n,), optional
            A warm start for the current backend (a fallback starts cold).
        """
        while True:
            try:
                res = self.backend.solve(x0)
                if res.ok and res.x is not None and np.isfinite(res.x).all():
                    return res
                if res.infeasible:
                    return res
                reason = f"returned no usable point (status {res.status!r})"
            except FrpqpError:
                raise
            except Exception as exc:
                reason = f"raised {type(exc).__name__}: {exc}"
            self._switch(reason)
            x0 = None


def auto_backend(shape: tuple[int, int], nnz: int) -> str:
    """The backend of ``backend="auto"`` for a QP whose A is ``shape`` with ``nnz`` entries: DAQP, Clarabel or OSQP.

    DAQP up to :data:`DAQP_VARIABLES` QP variables (free coefficients and slacks), and up to
    :data:`DAQP_MAX_VARIABLES` when A's rows hold :data:`DAQP_ROW_ENTRIES` entries or more on
    average, while A (separation, limit and region rows alike) fits dense storage; beyond,
    Clarabel's interior point (sparse, with no ADMM iterations to run out on the near-parallel
    separation rows), and OSQP where Clarabel is not installed. No room to grow is kept: the
    ``"auto"`` backend chooses again at every new pattern.

    The bounds are measured per QP (every QP of a solve replayed on both backends): DAQP's dual
    active set costs about (active rows) x m x n, while Clarabel's factorisations grow with how
    many coefficients each row couples (a separation row: 2 D (K - 3) and its slack). Below the
    first bound DAQP was the faster one on nearly every QP; between the bounds, on most QPs whose
    rows couple 30 or more (3-D at K >= 9, 2-D at K >= 11), and not on the others (2-D swaps of
    many vehicles at K <= 10, 3-D at K <= 7), whose solves DAQP also led to other local optima.
    The second bound, on the held-out corpus draw (``bench_corpus.py --seed 7``): DAQP was the
    faster on weights-07's central QPs (580 variables, 43 entries a row) and the slower on
    weights-13's (850 variables, 37 a row); the figures are in benchmarks/notes/head.md.

    Parameters
    ----------
    shape : tuple of int
        ``(m, n)``, the shape of the QP's A (n: its variables, slacks included).
    nnz : int
        The entries stored in A.
    """
    from .daqp_ import DAQPBackend

    m, n = shape
    installed = persistent_backends()
    fits = n <= DAQP_VARIABLES or (n <= DAQP_MAX_VARIABLES and nnz >= DAQP_ROW_ENTRIES * m)
    dense = fits and m * n <= DAQPBackend.max_dense
    if dense and "daqp" in installed:
        return "daqp"
    return "clarabel" if "clarabel" in installed else "osqp"


def backend_names(backend: Any) -> tuple[str | QPBackend, ...]:
    """The requested backend(s), then the other installed persistent ones as fallbacks.

    A single name brings the other installed persistent backends as fallbacks; a sequence
    is taken as it is. A :class:`~frpqp.qp.QPBackend` instance is used as it is (no
    fallbacks): the way to plug in a solver of one's own. ``"auto"`` is a backend like
    the others (:class:`~frpqp.qp.auto.AutoBackend`).

    Parameters
    ----------
    backend : str, QPBackend or sequence of them
        What the user asked for (``backend=`` of :func:`frpqp.solve`).
    """
    if isinstance(backend, QPBackend):
        return (backend,)
    if not isinstance(backend, (str, tuple, list)) or (
        not isinstance(backend, str) and not all(isinstance(b, (str, QPBackend)) for b in backend)
    ):
        raise BackendError(f"backend: expected a solver name, a QPBackend or a sequence of them, got {backend!r}")
    if isinstance(backend, str):
        first = backend.strip().lower()
        others = [b for b in persistent_backends() if b not in (first, "auto")]
        return (backend, *others)
    names = tuple(backend)
    if not names:
        raise SolverError("backend: no backend given")
    return names
