"""The central step: one QP over every vehicle's free coefficients and one slack per constrained pair.

The QP is ``min sum W ||z||^2 + sum_pairs (rho s + rho s^2 / (2 eps))`` subject to the rows
of :class:`~frpqp.plan.rows.Rows`. The slack's L1 part keeps the penalty exact (s = 0
whenever the row multipliers stay below rho); the small quadratic part keeps the QP
strongly convex, which first-order solvers (OSQP) need to converge fast. Between pattern
changes the backend keeps its factorisation and is only updated (values, warm start).

The backend sees the QP in natural units: z in units of :attr:`Variables.z_scale` (the step that
moves a position by eps), slacks in units of eps, every row divided by its natural size
(:attr:`Rows.row_scale`: eps for lengths, the limit for speed and acceleration rows) and the
objective by the cost of a z-unit step. The solvers' tolerances are absolute (DAQP's primal
tolerance, Clarabel's gap, OSQP's residuals): in metres and joules they stopped at points that
break the rows (eps = 1 mm) or a cost far from the optimum (costs of 1e-11), and the loop then
cycled or settled there.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.sparse as sp

from ..arrays import Array
from ..errors import InfeasibleError
from ..qp.base import SOCBlocks, diagonal_csc
from ..qp.select import BackendChain, backend_names
from .rows import SPREAD, Rows
from .screening import Screen
from .variables import Variables

__all__ = ["CentralStep"]


class CentralStep:
    """The central QP of each iteration, solved by a backend chain.

    Parameters
    ----------
    var : Variables
        The solve's free coefficients.
    backend : str, QPBackend or sequence of them
        As :class:`~frpqp.plan.scp.SCPOptions` takes it.
    """

    spread = SPREAD
    rejects_steps = True
    penalty_factor = 10.0
    penalty_capped = False

    def __init__(self, var: Variables, backend: Any) -> None:
        self.var = var
        self.chain = BackendChain(backend_names(backend))
        self._energy = (2.0 * var.problem.W)[:, :, None].repeat(var.basis.n_free, axis=2).ravel()  # P's z block
        self._x: Array | None = None
        self._need_setup = True

    @property
    def name(self) -> str:
        """Name of the backend solving the QPs now."""
        return self.chain.backend.name

    @property
    def supports_soc(self) -> bool:
        """Whether the backend takes second-order cones (exact speed and acceleration bounds)."""
        return self.chain.backend.supports_soc

    def observe(self, screen: Screen) -> None:
        """Nothing to adapt: every central QP is the same kind of problem.

        Parameters
        ----------
        screen : Screen
            The grid's view of the last iterate (:meth:`frpqp.plan.screening.Grid.screen`).
        """

    def reset(self, rows: Rows) -> None:
        """The rows' pattern changed: the next solve sets the backend up anew.

        Parameters
        ----------
        rows : Rows
            The QP's rows, after the change.
        """
        self._need_setup = True
        self._x = None

    def _scale(self, rows: Rows) -> None:
        """The variable scales, and each stored entry's factor ``sigma[column] / row_scale[row]``."""
        var = self.var
        n_var = rows.shape[1]
        self._sigma = sigma = np.empty(n_var)
        sigma[: var.n_z], sigma[var.n_z :] = var.z_scale, var.problem.eps
        self._cost_unit = var.z_scale**2
        self._row_scale = rows.row_scale
        self._u = rows.u / rows.row_scale
        self._factor = sigma[rows.cols] / rows.row_scale[rows.indices]
        self._rho: float | None = None  # the penalty P and q were last made for
        self._soc = None
        if rows.soc is not None:
            soc = rows.soc
            G = sp.diags(1.0 / rows.soc_scale) @ soc.G @ sp.diags(sigma)
            self._soc = SOCBlocks(G=sp.csc_matrix(G), b=soc.b / rows.soc_scale, dims=soc.dims)

    def solve(self, rows: Rows, z_lin: Array, moving: Array, rho: float) -> tuple[Array, float]:
        """Free coefficients (N, D, nz) of the QP linearised at ``z_lin``, and the largest slack.

        Parameters
        ----------
        rows : Rows
            The QP's rows.
        z_lin : ndarray, shape (N, D, nz)
            The iterate the rows are linearised at.
        moving : ndarray, shape (P_rows, n_moving)
            The moving rows' normalised times.
        rho : float
            The penalty on the slacks.
        """
        var = self.var
        pr = var.problem
        n_pairs = rows.n_slacks  # one slack per constrained pair and obstacle pair
        if self._need_setup:
            self._scale(rows)
        sigma, unit = self._sigma, self._cost_unit
        new_rho = rho != self._rho
        if new_rho:  # P and q change with the penalty only
            diag = np.empty(var.n_z + n_pairs)
            diag[: var.n_z], diag[var.n_z :] = self._energy, rho / pr.eps
            self._P = diagonal_csc(diag * sigma**2 / unit)
            q = np.zeros(var.n_z + n_pairs)
            q[var.n_z :] = rho
            self._q = q * sigma / unit
            self._rho = rho
        Ax, l = rows.linearise(z_lin, moving)
        Ax *= self._factor
        l /= self._row_scale
        if self._need_setup:
            self.chain.setup(self._P, self._q, rows.matrix(Ax), l, self._u, self._soc)
            self._need_setup = False
            x0 = None
        else:
            if new_rho:
                self.chain.update(Ax=Ax, l=l, q=self._q, Px=self._P.data)
            else:
                self.chain.update(Ax=Ax, l=l)
            x0 = self._x
        res = self.chain.solve(x0)
        if res.infeasible:
            raise InfeasibleError(
                "the speed, acceleration or region bounds cannot all hold at the sample times "
                f"(QP backend {self.chain.backend.name!r}: {res.status}); relax a_max, v_max, the regions or T",
                kind="limits",
            )
        self._x = res.x  # in the backend's units, for the next warm start
        x = res.x * sigma
        z = x[: var.n_z].reshape(z_lin.shape)
        return z, float(x[var.n_z :].max(initial=0.0))
