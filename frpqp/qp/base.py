"""What every QP backend offers: set up once, update values, solve.

The QP is ``minimise 1/2 x^T P x + q^T x  subject to  l <= A x <= u`` with P and A
in CSC form. The sparsity pattern of A is fixed at :meth:`QPBackend.setup`; later
calls to :meth:`QPBackend.update` pass ``Ax``, new values in the order of
``A.data`` of that matrix, so a persistent solver refactorises numerically only.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import scipy.sparse as sp

from ..arrays import Array

__all__ = ["QPBackend", "QPResult", "SOCBlocks"]


def refuse_unknown_settings(backend: str, settings: dict[str, object], known: set[str]) -> None:
    """Raise TypeError for solver settings that ``backend``'s solver does not take (before any setup).

    Parameters
    ----------
    backend : str
        The backend's name, for the message.
    settings : dict
        The settings given.
    known : set of str
        The settings the solver takes.
    """
    unknown = sorted(set(settings) - known)
    if unknown:
        took = ", ".join(sorted(known)) or "none"
        raise TypeError(f"backend {backend!r}: unknown solver setting(s) {unknown}; it takes: {took}")


@dataclass(frozen=True)
class SOCBlocks:
    """Second-order cone constraints ``b - G x`` in SOC(d) for consecutive blocks of rows.

    Attributes
    ----------
    G : scipy.sparse.csc_matrix, shape (r, n)
        Constant rows (their values never change between updates).
    b : ndarray, shape (r,)
    dims : tuple of int
        Sizes of the consecutive cones (summing to r); ``(t, y)`` with ``||y|| <= t``.
    """

    G: sp.csc_matrix
    b: Array
    dims: tuple[int, ...]


@dataclass(frozen=True)
class QPResult:
    """Outcome of one QP solve.

    Attributes
    ----------
    x : ndarray, shape (n,) or None
        The primal point (None when the solver gave none).
    ok : bool
        The solver reports an (approximately) optimal point.
    status : str
        The solver's own status text.
    infeasible : bool
        The solver proved the QP primal infeasible.
    """

    x: Array | None
    ok: bool
    status: str
    infeasible: bool = False


class QPBackend(ABC):
    """A QP solver behind one small interface; one subclass per solver."""

    name: str = ""
    persistent: bool = False
    supports_soc: bool = False  # takes second-order cone blocks besides l <= A x <= u

    # The problem as last set up and updated (valid after setup()).
    P: sp.csc_matrix
    q: Array
    A: sp.csc_matrix
    l: Array
    u: Array
    soc: SOCBlocks | None = None

    def __init__(self) -> None:
        self._ready = False

    def setup(
        self, P: sp.csc_matrix, q: Array, A: sp.csc_matrix, l: Array, u: Array, soc: SOCBlocks | None = None
    ) -> None:
        """Take a new problem (and its sparsity pattern); ``soc`` only where :attr:`supports_soc`.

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
        if soc is not None and not self.supports_soc:
            raise ValueError(f"backend {self.name!r} takes no second-order cones")
        self.P, self.q, self.A, self.l, self.u = _copy_csc(P), q.copy(), _copy_csc(A), l.copy(), u.copy()
        self.soc = soc
        self._ready = True
        self._setup()

    def update(
        self,
        *,
        q: Array | None = None,
        Ax: Array | None = None,
        l: Array | None = None,
        u: Array | None = None,
        Px: Array | None = None,
    ) -> None:
        """Replace values; the sparsity patterns of P and A stay.

        Parameters
        ----------
        q : ndarray, shape (n,), optional
            A new linear cost.
        Ax : ndarray, shape (nnz(A),), optional
            New values of A, in the order of ``A.data`` of the matrix given to :meth:`setup`.
        l, u : ndarray, shape (m,), optional
            New bounds.
        Px : ndarray, shape (nnz(P),), optional
            New values of P, in the order of ``P.data``.
        """
        if not self._ready:
            raise RuntimeError("QPBackend.update before setup")
        if Px is not None:
            self.P.data[:] = Px
        if q is not None:
            self.q = q.copy()
        if Ax is not None:
            self.A.data[:] = Ax
        if l is not None:
            self.l = l.copy()
        if u is not None:
            self.u = u.copy()
        self._update(q=q, Ax=Ax, l=l, u=u, Px=Px)

    @abstractmethod
    def _setup(self) -> None: ...

    def _update(self, *, q: Array | None, Ax: Array | None, l: Array | None, u: Array | None, Px: Array | None) -> None:
        # Non-persistent backends read the stored problem at solve time.
        return None

    @abstractmethod
    def solve(self, x0: Array | None = None) -> QPResult:
        """Solve the current problem, warm-started at x0 where the solver can.

        Parameters
        ----------
        x0 : ndarray, shape (n,), optional
            A warm start (primal point); None: a cold start.
        """


def _clone(M: sp.csc_matrix) -> sp.csc_matrix:
    """A new matrix object with M's attributes (arrays shared), as ``copy.copy`` makes it, without its protocol."""
    out = M.__class__.__new__(M.__class__)
    out.__dict__.update(M.__dict__)
    return out


def _copy_csc(M: sp.csc_matrix) -> sp.csc_matrix:
    """A copy of a CSC matrix without re-validating its structure (as ``M.copy()`` would, at a small solve's cost)."""
    out = _clone(M)
    out.data, out.indices, out.indptr = M.data.copy(), M.indices.copy(), M.indptr.copy()
    return out


def csc_with_values(template: sp.csc_matrix, data: Array) -> sp.csc_matrix:
    """``template``'s pattern (shared, not copied) with new values, without re-validating it."""
    if data.shape != template.data.shape:
        raise ValueError(f"expected {template.data.shape[0]} values for the pattern, got {data.shape}")
    out = _clone(template)
    out.data = data
    return out


_TEMPLATE = sp.csc_matrix((1, 1))  # never changed: what csc_pattern's matrices are cloned from


def csc_pattern(indices: Array, indptr: Array, shape: tuple[int, int]) -> sp.csc_matrix:
    """A CSC matrix of zeros on a pattern its maker guarantees canonical, not validated again.

    The caller vouches for what scipy would check: ``indptr`` (n + 1,) non-decreasing from 0 to
    ``len(indices)``, row ``indices`` below m and strictly increasing within every column, one index
    dtype (int32 or int64) for both. The arrays are shared (read-only, so that every matrix made from
    the pattern by :func:`csc_with_values` keeps it). A solver's own set-up of a new pattern then
    costs no scipy validation (``scipy.sparse.csc_matrix`` checks every new pattern again).

    Parameters
    ----------
    indices : ndarray of int, shape (nnz,)
        Row of each stored entry, column by column.
    indptr : ndarray of int, shape (n + 1,)
        Where each column's entries start in ``indices``.
    shape : tuple of int
        ``(m, n)``.
    """
    out = _clone(_TEMPLATE)
    indices.setflags(write=False)
    indptr.setflags(write=False)
    out.data, out.indices, out.indptr = np.zeros(len(indices)), indices, indptr
    out._shape = (int(shape[0]), int(shape[1]))
    return out


@lru_cache(maxsize=64)
def _diagonal_pattern(n: int) -> sp.csc_matrix:
    out = sp.csc_matrix((np.ones(n), np.arange(n, dtype=np.int32), np.arange(n + 1, dtype=np.int32)), shape=(n, n))
    out.indices.setflags(write=False)  # shared by every matrix made from it
    out.indptr.setflags(write=False)
    return out


def diagonal_csc(diag: Array) -> sp.csc_matrix:
    """A diagonal CSC matrix (explicit zeros kept), from a cached pattern."""
    return csc_with_values(_diagonal_pattern(len(diag)), np.asarray(diag, dtype=float))


def upper_triangle(P: sp.csc_matrix) -> sp.csc_matrix:
    """The upper triangle of P in CSC, P itself when its pattern is diagonal (the SCP's case)."""
    n = P.shape[0]
    if P.nnz == n and np.array_equal(P.indices, np.arange(n)) and np.array_equal(P.indptr, np.arange(n + 1)):
        return P
    return sp.triu(P, format="csc")


def split_bounds(A: sp.csc_matrix, l: Array, u: Array) -> tuple[sp.csc_matrix, Array, sp.csc_matrix, Array]:
    """Rewrite ``l <= A x <= u`` as ``G x <= h`` (finite sides) and ``E x = b`` (where l == u).

    Returns
    -------
    G, h, E, b
        G and E hold *tags*, not values: each stored entry is the signed 1-based index
        of its source in ``A.data``, so that :func:`take_values` maps any later ``Ax``
        to their values without a rebuild. Rows: G = [A rows with finite u; -A rows
        with finite l], E = A rows with l == u.
    """
    eq, up, lo = bound_masks(l, u)
    tagged = sp.csc_matrix((np.arange(1, A.nnz + 1, dtype=float), A.indices, A.indptr), shape=A.shape).tocsr()
    G = sp.vstack([tagged[up], -tagged[lo]], format="csc")
    E = sp.csc_matrix(tagged[eq])
    return G, np.concatenate([u[up], -l[lo]]), E, l[eq]


def bound_masks(l: Array, u: Array) -> tuple[Array, Array, Array]:
    """Boolean masks of the rows that are equalities, have a finite upper, a finite lower side."""
    eq = np.isfinite(l) & np.isfinite(u) & (l == u)
    return eq, np.isfinite(u) & ~eq, np.isfinite(l) & ~eq


def stacked_rhs(l: Array, u: Array, masks: tuple[Array, Array, Array]) -> Array:
    """Right-hand side ``[b; h]`` of the split of :func:`split_bounds` for new bounds."""
    eq, up, lo = masks
    return np.concatenate([l[eq], u[up], -l[lo]])


def take_values(tags: Array, Ax: Array) -> Array:
    """Values of a tagged matrix (see :func:`split_bounds`) for the values ``Ax`` of A."""
    idx = tags.astype(np.int64)
    return np.sign(idx) * Ax[np.abs(idx) - 1]
