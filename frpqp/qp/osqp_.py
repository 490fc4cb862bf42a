"""Persistent OSQP backend: set up once, then ``update`` values and warm start."""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import numpy as np

from ..arrays import Array
from .base import QPBackend, QPResult, refuse_unknown_settings, upper_triangle

__all__ = ["OSQPBackend"]

_SETTINGS = dict(
    verbose=False,
    eps_abs=1e-6,
    eps_rel=1e-6,
    eps_prim_inf=1e-7,
    eps_dual_inf=1e-7,
    max_iter=4000,
    polishing=True,
    polish_refine_iter=10,
    warm_starting=True,
    check_termination=10,
    adaptive_rho_interval=25,
)


@lru_cache(maxsize=1)
def _default_algebra(osqp: Any) -> str | None:
    """OSQP's own default linear-algebra backend, found once.

    OSQP looks for it at every ``OSQP()``, trying to import the CUDA and MKL modules
    first, which takes longer than a small solve.
    """
    try:
        from osqp.interface import default_algebra
    except ImportError:  # an OSQP without the helper: let it choose
        return None
    return str(default_algebra())


@lru_cache(maxsize=1)
def _osqp_settings() -> set[str]:
    """The settings OSQP's setup takes (read from a 1 x 1 problem's settings, once)."""
    import osqp
    import scipy.sparse as sp

    probe = osqp.OSQP()
    one = sp.csc_matrix(np.ones((1, 1)))
    probe.setup(P=one, q=np.zeros(1), A=one, l=np.zeros(1), u=np.ones(1), verbose=False)
    return {k for k in dir(probe.settings) if not k.startswith("_")}


class OSQPBackend(QPBackend):
    """OSQP 1.x, kept alive across SCP iterations (numeric refactorisation only).

    Parameters
    ----------
    **settings
        OSQP settings (``eps_abs=1e-8``, ``max_iter=10000``, ...), passed to ``OSQP.setup`` over this
        backend's defaults; a name OSQP does not take is a TypeError here.
    """

    name = "osqp"
    persistent = True

    def __init__(self, **settings: object) -> None:
        super().__init__()
        import osqp

        self._osqp = osqp
        if settings:  # the probe of OSQP's names runs only when there is something to check
            refuse_unknown_settings("osqp", settings, _osqp_settings())
        self._settings = {**_SETTINGS, **settings}
        self._solver: Any = None
        self._y: Array | None = None

    def _setup(self) -> None:
        self._y = None
        algebra = _default_algebra(self._osqp)
        self._solver = self._osqp.OSQP(**({} if algebra is None else {"algebra": algebra}))
        self._solver.setup(P=upper_triangle(self.P), q=self.q, A=self.A, l=self.l, u=self.u, **self._settings)

    def _update(self, *, q: Array | None, Ax: Array | None, l: Array | None, u: Array | None, Px: Array | None) -> None:
        # P is diagonal here, so its upper triangle is P itself.
        kwargs = {k: v for k, v in (("q", q), ("Ax", Ax), ("l", l), ("u", u), ("Px", Px)) if v is not None}
        if kwargs:
            self._solver.update(**kwargs)

    def solve(self, x0: Array | None = None) -> QPResult:
        """Solve, warm-started at x0.

        Parameters
        ----------
        x0 : ndarray, shape (n,), optional
            A warm start: the primal point, with the previous solve's duals; None: OSQP's own start.
        """
        if x0 is not None:
            # Duals too: between SCP iterations the active set barely moves.
            self._solver.warm_start(x=x0, y=self._y) if self._y is not None else self._solver.warm_start(x=x0)
        res = self._solver.solve(raise_error=False)
        status = self._osqp.SolverStatus
        val = res.info.status_val
        # At the iteration limit ADMM's point is still a usable SCP step: the continuous-time
        # certificate, not the QP solver, decides what is returned.
        ok = val in (status.OSQP_SOLVED, status.OSQP_SOLVED_INACCURATE, status.OSQP_MAX_ITER_REACHED)
        ok = ok and res.x is not None and bool(np.all(np.isfinite(res.x)))
        infeasible = val in (status.OSQP_PRIMAL_INFEASIBLE, status.OSQP_PRIMAL_INFEASIBLE_INACCURATE)
        x = np.array(res.x) if ok else None
        self._y = np.array(res.y) if ok else None
        return QPResult(x=x, ok=ok, status=str(res.info.status), infeasible=infeasible)
