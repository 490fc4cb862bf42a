"""The split step: one small QP per vehicle, separation half-spaces shared between the two of a pair."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ..arrays import Array
from ..qp.clarabel_ import ClarabelBackend
from ..qp.daqp_ import NO_BOUND
from .rows import SPLIT_SPREAD, Rows
from .screening import Screen
from .variables import Variables

__all__ = ["SplitStep", "SPLIT_MARGIN"]


SPLIT_MARGIN = 1e-3  # split QPs ask more: their iterates move more between linearisations


class SplitStep:
    """One small QP per vehicle: separation half-spaces split between the two vehicles of a pair.

    At iterate p̄, the row ``n̄ᵀ(p_i - p_j) >= eps`` is replaced by ``n̄ᵀ(p_i - c) >= eps/2``
    for vehicle i and ``n̄ᵀ(c - p_j) >= eps/2`` for vehicle j, with c the midpoint of p̄_i and
    p̄_j: the two halves sum to the original row, so every answer stays inside the non-convex
    set, and p̄ itself satisfies both halves when it is feasible (the cost still does not
    rise). The QP then falls apart into N independent QPs of D (K-3) variables and one
    slack, each solved by DAQP: the work grows with N, not with the coupled KKT system's
    fill-in. Until the group is feasible the vehicles are swept Gauss-Seidel style
    (:attr:`sequential`): against a partner already solved in this sweep a vehicle takes
    the whole row, linearised at the partner's new trajectory, and the sweep order
    alternates. The price is energy: on dense crossing traffic the split answers cost
    several times the central QP's (benchmarks/RESULTS.md gives J / LB for both). The
    loop over vehicles dispatches one compiled solve per vehicle; the row geometry is
    computed vectorised before it.

    Parameters
    ----------
    scp : Variables
        The solve's free coefficients.
    sequential : bool, default True
        Start with Gauss-Seidel sweeps (see :attr:`sequential`).
    """

    name = "split+daqp"
    spread = SPLIT_SPREAD
    supports_soc = False
    rejects_steps = False  # measured on the swarm protocol: rejecting split steps raised J/LB from 3 to 7-57
    penalty_factor = 2.0  # a boxed-in vehicle keeps a slack until its neighbours' midpoints move
    penalty_capped = True

    def __init__(self, scp: Variables, sequential: bool = True) -> None:
        import daqp

        self._daqp = daqp
        self.scp = scp
        self.sequential = sequential
        self.sweeps = 0
        self.kept = 0  # vehicle QPs that failed in DAQP and Clarabel (the vehicle kept its iterate)

    def observe(self, screen: Screen) -> None:
        """Gauss-Seidel sweeps until the group is feasible on the grid, midpoint (Jacobi) splits after.

        The first untangles crossings, the second then lowers the cost without raising it.

        Parameters
        ----------
        screen : Screen
            The grid's view of the last iterate (:meth:`frpqp.plan.screening.Grid.screen`).
        """
        self.sequential = not screen.feasible

    def reset(self, rows: Rows) -> None:
        """The rows' pattern changed: nothing to do (every split QP is built anew).

        Parameters
        ----------
        rows : Rows
            The QP's rows, after the change.
        """

    def solve(self, rows: Rows, z_lin: Array, moving: Array, rho: float) -> tuple[Array, float]:
        """Free coefficients (N, D, nz) after one sweep of per-vehicle QPs, and the largest slack.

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
        scp = self.scp
        pr = scp.problem
        N, D, nz = pr.n_vehicles, pr.dim, scp.basis.n_free
        m = D * nz
        eps_qp = pr.eps * (1.0 + SPLIT_MARGIN)
        share = 0.5
        psi, dbase, d, s_rows = rows.separation(z_lin, moving)
        n = rows.normals(d)
        sum_base = rows.pair_sum_base(s_rows)
        I, J = rows.sep_I, rows.sep_J
        mid = 0.5 * (sum_base + np.einsum("rk,rdk->rd", psi, z_lin[I] + z_lin[J]))
        a = (n[:, :, None] * psi[:, None, :]).reshape(-1, m)
        nc = np.einsum("rd,rd->r", n, mid)
        b_i = nc + share * eps_qp - np.einsum("rd,rd->r", n, 0.5 * (sum_base + dbase))
        b_j = -nc + (1.0 - share) * eps_qp + np.einsum("rd,rd->r", n, 0.5 * (sum_base - dbase))
        cveh, ccoef, clo, chi = rows.vehicle_rows
        csoft = np.zeros(len(cveh))
        if rows.n_obstacle_rows:  # obstacle half-spaces: one vehicle's each, no splitting, soft like separation rows
            ov, oc, ol = rows.obstacle_rows(z_lin)
            cveh, ccoef = np.concatenate([cveh, ov]), np.concatenate([ccoef, oc])
            clo, chi = np.concatenate([clo, ol]), np.concatenate([chi, np.full(len(ov), np.inf)])
            csoft = np.concatenate([csoft, np.ones(len(ov))])
        n_c = len(cveh)
        veh = np.concatenate([I, J, cveh])
        A = np.concatenate([a, -a, ccoef])
        lo = np.concatenate([b_i, b_j, clo])
        hi = np.concatenate([np.full(2 * len(a), np.inf), chi])
        soft = np.concatenate([np.ones(2 * len(a)), csoft])
        # Per row, for the sequential sweep: the partner, and both boundary parts seen from the owner.
        partner = np.concatenate([J, I, np.full(n_c, -1)])
        base_i, base_j = 0.5 * (sum_base + dbase), 0.5 * (sum_base - dbase)
        base_own = np.concatenate([base_i, base_j, np.zeros((n_c, D))])
        base_other = np.concatenate([base_j, base_i, np.zeros((n_c, D))])
        psi2 = np.concatenate([psi, psi, np.zeros((n_c, nz))])
        order = np.argsort(veh, kind="stable")
        veh, A, lo, hi, soft = (
            veh[order],
            A[order],
            np.maximum(lo[order], -NO_BOUND),
            np.minimum(hi[order], NO_BOUND),
            soft[order],
        )
        partner, base_own, base_other, psi2 = partner[order], base_own[order], base_other[order], psi2[order]
        A = np.concatenate([A, soft[:, None]], axis=1)  # the slack column
        starts = np.searchsorted(veh, np.arange(N + 1))
        w = 2.0 * np.repeat(pr.W, nz, axis=1)  # (N, m)
        simple_lo = np.concatenate([np.full(m, -NO_BOUND), [0.0]])
        simple_hi = np.full(m + 1, NO_BOUND)
        f = np.concatenate([np.zeros(m), [rho]])
        hdiag = np.concatenate([w, np.full((N, 1), rho / pr.eps)], axis=1)
        z = z_lin.reshape(N, m).copy()
        done = np.zeros(N, dtype=bool)
        slacks = np.zeros(N)
        todo = np.flatnonzero(np.diff(starts))
        self.sweeps += 1
        if self.sequential and self.sweeps % 2 == 0:
            todo = todo[::-1]  # alternate the sweep order, so no vehicle always yields last
        for v in todo:  # one compiled QP per vehicle with rows
            k = slice(starts[v], starts[v + 1])
            Ak, lok = A[k], lo[k]
            if self.sequential:
                # Gauss-Seidel: against a partner already solved in this sweep the whole row is
                # this vehicle's, linearised at (own iterate, partner's new trajectory).
                pk = partner[k]
                new = np.flatnonzero((pk >= 0) & done[np.maximum(pk, 0)])
                if new.size:
                    Ak, lok = Ak.copy(), lok.copy()
                    ps = psi2[k][new]
                    own = base_own[k][new] + np.einsum("rk,dk->rd", ps, z_lin[v])
                    other = base_other[k][new] + np.einsum("rk,rdk->rd", ps, z[pk[new]].reshape(-1, D, nz))
                    dn = (own - other) * rows.metric  # in the separation norm's coordinates (ellipsoid)
                    nn = np.linalg.norm(dn, axis=1, keepdims=True)
                    keep = nn[:, 0] > 1e-12 * scp.length_scale  # else the split row's normal stays
                    old_n = Ak[new, :m].reshape(-1, D, nz)[:, :, 0] / rows.metric
                    old_n /= np.maximum(np.linalg.norm(old_n, axis=1, keepdims=True), 1e-300)
                    nv = np.where(keep[:, None], dn / np.where(nn > 0, nn, 1.0), old_n) * rows.metric
                    Ak[new, :m] = (nv[:, :, None] * ps[:, None, :]).reshape(-1, m)
                    lok[new] = eps_qp + np.einsum("rd,rd->r", nv, other - base_own[k][new])
            H = np.diag(hdiag[v])
            up, low = np.concatenate([simple_hi, hi[k]]), np.concatenate([simple_lo, lok])
            x, _, flag, _ = self._daqp.solve(H, f, Ak, up, low)
            if flag not in (1, 2):  # dual active sets can stall on near-parallel rows: interior point then
                x = self._fallback(H, f, Ak, low[m + 1 :], up[m + 1 :], z_lin[v].ravel())
            z[v] = x[:m]
            done[v] = True
            slacks[v] = x[m]
        z[np.diff(starts) == 0] = 0.0  # vehicles without rows: their unconstrained optimum
        return z.reshape(N, D, nz), float(slacks.max(initial=0.0))

    def _fallback(self, H: Array, f: Array, A: Array, lo: Array, hi: Array, keep: Array) -> Array:
        """The vehicle's QP by Clarabel; should that fail too, the vehicle keeps its iterate ``keep``.

        Kept, the vehicle's slack is what its rows then need: the certificate, not one
        vehicle's QP, decides what the solve returns, so a stalled QP never ends it.
        """
        n = H.shape[0]
        bound = sp.eye(n, format="csr")[n - 1 :]  # slack >= 0
        backend = ClarabelBackend()
        try:
            backend.setup(
                sp.csc_matrix(H),
                f,
                sp.vstack([sp.csr_matrix(A), bound], format="csc"),
                np.where(np.abs(np.append(lo, 0.0)) >= NO_BOUND, -np.inf, np.append(lo, 0.0)),
                np.where(np.append(hi, NO_BOUND) >= NO_BOUND, np.inf, np.append(hi, NO_BOUND)),
            )
            res = backend.solve()
        except Exception:  # a solver's own failure, whatever its type: the vehicle keeps its iterate
            res = None
        if res is not None and res.ok and res.x is not None and np.isfinite(res.x).all():
            return res.x
        self.kept += 1
        short = lo - A[:, :-1] @ keep  # what each row lacks at the kept iterate; soft rows take it as slack
        soft = A[:, -1] > 0
        return np.append(keep, max(0.0, float(np.max(short[soft], initial=0.0))))
