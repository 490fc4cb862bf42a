"""The consensus step: the central QP by consensus ADMM across the separation rows, then a split sweep.

The central QP (:mod:`frpqp.plan.central`) couples vehicles only through separation rows.
Row r of pair (i, j) reads ``g_r^T z_i - g_r^T z_j + s_ij >= b_r`` (``g_r = n_r (x) psi(s_r)``, one
slack per pair at the exact-penalty price ``rho s + rho s^2 / (2 eps)``). Consensus ADMM gives each
row two scalar copies, ``y_r^i = g_r^T z_i`` and ``y_r^j = -g_r^T z_j``, coupled only by
``y_r^i + y_r^j + s_ij >= b_r``, each with a scaled dual u (Boyd et al. 2011, section 7; Bento et
al. 2013). One iteration is

- per vehicle, batched: ``(2 W_i + beta sum_r g_r g_r^T) z_i = beta sum_r (+-g_r) (y_r - u_r)``,
  a (D (K-3))-square system per vehicle with the same matrix while beta and the rows stay (a
  vehicle's own speed, acceleration, region and obstacle rows make it a small QP instead, solved
  by :func:`frpqp.qp.batched.solve_each`);
- per pair, in closed form: the copies projected onto their rows' half-planes together with the
  pair's slack (the exact-penalty prox, :func:`slack_prox`: not a cap, so an inconsistent first
  linearisation keeps its rows at the penalty's price);
- the duals: ``u += g^T z - y``.

At a fixed point the copies agree, the two duals of a row are equal, and z is the central QP's
optimum. The ADMM carries only the rows that may bind (within a fraction of eps at the
linearisation point, or with a multiplier kept): a row's copies pull its vehicles back like a
proximal term whether the row binds or not, so far rows only slow it. Rows its point breaks join
and it goes on; at a fixed point that keeps every row left out, those rows' multipliers are zero
and z is still the central optimum. Duals carry over between SCP iterations keyed by row identity (static row index, or
constrained pair and moving slot), and beta by residual balancing.

Then, from an ADMM point within :data:`_SWEEP_FROM` eps of every row, one sweep of per-vehicle QPs
restores every row whatever the ADMM residual (a farther point is the iterate itself, rows short,
to be linearised at again; see :meth:`ConsensusStep.solve` for when the iterates are ADMM points and
when the step polishes, sweeps only): each row is
split between its two vehicles at the ADMM point, ``+-g_r^T z_i >= a_r^i + theta_r / 2`` with a
the ADMM point's values and theta the row's residual there, so the two halves sum to the row. A
converged ADMM point satisfies its halves with the central multipliers and is the sweep's own
optimum (the sweep then changes nothing); an unconverged one is moved until its rows hold. The
certificate keeps the last word.

Longer than 500 lines: the ADMM, its choice of rows and the sweep share the copies' arrays and
the kept multipliers; split apart, each would take all of them as arguments.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp

from ..arrays import Array
from ..qp.batched import solve_each, solve_rows
from .rows import MARGIN, SPREAD, Rows
from .screening import Screen
from .variables import Variables

__all__ = ["ConsensusStep", "slack_prox"]


_BALANCE = 10.0  # residual balancing: beta moves when one residual is this many times the other
_SWEEP_PRICE = 1e3  # a sweep slack costs this many times the pair's: halves give way only where they conflict
_SHARE_PASSES = 3  # passes that share a row still short; later ones give each vehicle all of it
_PASSES = 12  # sweep passes at most (the second and later only for rows still short)
_BETA = 3.0  # the first beta: this many times the cost's curvature over the rows' (measured on the swarm protocol)
_MARGIN = 1e-3  # rows ask eps (1 + margin): an ADMM iterate moves a little between linearisations, and the
# dips between its rows with it (measured: certificates then fail by 1e-7 to 3e-5 m at eps 0.35 m)
_RELAX = 1.6  # over-relaxation factor
_CHECK = 10  # ADMM iterations between residual checks
_NEAR = 0.25  # the ADMM's rows: within this many eps of their bound at z_lin, or with a multiplier (measured on
# the swarm protocol once iterates settle: 99 % of the binding rows lie within 0.1 eps there, half of all rows)
_JOIN = 4  # ADMM runs at most per QP, each after the rows its point broke joined
_POLISH = 1e-4  # the ADMM points' cost changed by less than this (relative) between QPs: polish (see solve)
# (measured at N = 1024 on the swarm protocol, seeds 0 and 2: 3e-4 polished at QPs 46-47 and ended at J / LB
# 1.506-1.507, the sweep from ADMM points still descending; 1e-4 polished at QPs 58-60, the guard (polish_by) on seed 0,
# J / LB 1.489-1.497, for about the same time)
_FINAL = 5  # the ADMM point polished from: this many times the iterations, the tolerance over its square
_SWEEP_FROM = 0.1  # the sweep runs from ADMM points within this many eps of every row; a farther one is the iterate
# itself (measured at N = 1024 on the swarm protocol: sweeps from points 0.4 to 1.5 m short took J from 116 to 324
# at the first QP and from 82 to 998 at the second, and the swept iterates needed 100 QPs to come where the ADMM
# points came in 20; at N <= 256 every ADMM point was within it, so nothing changed there)


def _norm(x: Array) -> float:
    """Euclidean norm without BLAS (whose threads cost more than the sum on a shared machine)."""
    return float(np.sqrt(np.einsum("i,i->", x, x)))


def slack_prox(e: Array, owner: Array, n_owners: int, price: float, quad: float, beta: float) -> Array:
    """Per owner (pair), the slack s >= 0 minimising ``price s + quad s^2 / 2 + beta / 4 sum_r (e_r - s)_+^2``.

    ``e_r`` is how far row r's two copies fall short of its bound (b_r - v_r^i - v_r^j); a
    row's copies each move by ``(e_r - s)_+ / 2`` after. The derivative is piecewise linear
    and increasing in s: with the rows of an owner sorted by e descending, the slack lies on
    the segment where the k largest are active. Only owners whose rows ask more than the price
    (most have s = 0) are sorted.

    Parameters
    ----------
    e : ndarray, shape (R,)
        How far each row's two copies fall short of its bound.
    owner : ndarray of int, shape (R,)
        The owner (pair) of each row.
    n_owners : int
        Number of owners.
    price : float
        The slack's linear price.
    quad : float
        The slack's quadratic weight.
    beta : float
        The ADMM penalty.
    """
    s = np.zeros(n_owners)
    short = np.bincount(owner, weights=np.maximum(e, 0.0), minlength=n_owners)
    pos = np.flatnonzero(0.5 * beta * short > price)
    if not pos.size:
        return s
    sel = np.flatnonzero(np.isin(owner, pos) & (e > 0))
    o, ev = owner[sel], e[sel]
    order = np.lexsort((-ev, o))
    o, ev = o[order], ev[order]
    start = np.searchsorted(o, o, side="left")  # first row of each row's owner
    k = np.arange(len(o)) - start + 1.0  # rank within the owner
    csum = np.cumsum(ev)
    before = np.where(start > 0, csum[np.maximum(start - 1, 0)], 0.0)
    top = csum - before  # sum of the k largest
    cand = (0.5 * beta * top - price) / (quad + 0.5 * beta * k)
    nxt = np.append(ev[1:], 0.0)
    last = np.append(o[1:] != o[:-1], True)
    nxt = np.where(last, 0.0, nxt)  # below the owner's smallest positive e: s >= 0 bounds it
    ok = (cand <= ev * (1.0 + 1e-12)) & (cand >= nxt * (1.0 - 1e-12)) & (cand > 0)
    s[o[ok]] = cand[ok]
    return s


class ConsensusStep:
    """The central QP of each iteration by consensus ADMM over the vehicles, then a split sweep.

    Parameters
    ----------
    var : Variables
        The solve's free coefficients.
    max_iter : int
        ADMM iterations per QP at most.
    tol : float
        Relative primal and dual residual at which the ADMM stops.
    margin : float
        Relative margin of the rows: they ask eps (1 + margin).
    polish_by : int
        QPs after which the step polishes whether or not the ADMM points settled. The polish needs
        QPs of its own to reach a certified iterate (5-8 at N = 1024), and points that never settle
        would otherwise leave the attempt nothing certified; the loop passes a share of its
        ``max_iter``.
    """

    name = "consensus"
    spread = SPREAD
    supports_soc = False  # limits as the vehicles' own polytope rows
    rejects_steps = False  # measured: rejected ADMM steps double the SCP iterations (their cost noise)
    penalty_capped = True  # a row the sweep's passes leave short is no reason to end the iteration
    settles_always = True  # rows at the violating grid dips of every infeasible iterate, not only settled ones
    # Beyond the sizes where a symmetric swap turns central, the first point keeps the plain eps/4 bend: at
    # N = 1024 on the swarm protocol half the vehicles meet another one by chance at the straight lines,
    # which the loop would take for a symmetric swap and bend every path by up to 8 eps (J / LB 2700 at the
    # first iterate, measured).
    roundabout = False

    def __init__(
        self, var: Variables, max_iter: int = 200, tol: float = 3e-3, margin: float = _MARGIN, polish_by: int = 60
    ) -> None:
        self.var = var
        self.polish_by = polish_by
        self.max_iter = max_iter
        self.tol = tol
        self.margin = margin
        self.split_at_copies = False
        self._copies: Array | None = None
        self.relax = _RELAX
        self.beta_factor = _BETA
        pr = var.problem
        self._h = 2.0 * np.repeat(pr.W, var.basis.n_free, axis=1)  # (N, m): the cost's Hessian diagonal
        self.beta: float | None = None
        self.admm_point: Array | None = None  # the last ADMM point, before the sweep
        self._lam_static = np.zeros((0, 2))  # row multipliers kept across iterations, by row identity
        self._lam_moving = np.zeros((0, 0, 2))
        self.tols: list[float] = []  # the ADMM tolerance of every solve
        self.iterations: list[int] = []  # ADMM iterations of every solve
        self.residuals: list[float] = []  # relative primal residual at the end of every solve
        self.admm_rows: list[list[int]] = []  # rows in each ADMM run of every solve (rows broken join)
        self._pair_slack = np.zeros(0)  # the pairs' exact-penalty slacks at the last ADMM point
        self._cost = np.inf  # the last ADMM point's cost
        self.sweeping = True  # ADMM points within reach are swept (False: ADMM points are the iterates)
        self.polishing = False  # split sweeps at the linearisation point, no ADMM (see solve)
        self._final = False  # the next QP's ADMM point is the one to polish from

    @property
    def penalty_factor(self) -> float:
        """10 while the ADMM left a pair's exact-penalty slack positive; 1 (rho kept) otherwise.

        A shortfall the sweep's passes left is no pair's slack: raising rho then only raised the
        sweep's prices, and on the swarm protocol at N = 1024, where the first sweeps leave rows
        short with no pair slack, the iteration diverged (the CHANGELOG has the figures).
        """
        return 10.0 if float(np.max(self._pair_slack, initial=0.0)) > 0.0 else 1.0

    def reset(self, rows: Rows) -> None:
        """The rows' pattern changed: nothing to set up again (rows keep their identity).

        Parameters
        ----------
        rows : Rows
            The QP's rows, after the change.
        """

    def observe(self, screen: Screen) -> None:
        """Nothing to adapt to the grid's view of the iterate.

        Parameters
        ----------
        screen : Screen
            The grid's view of the last iterate (:meth:`frpqp.plan.screening.Grid.screen`).
        """

    def _warm_duals(self, rows: Rows) -> Array:
        """Multipliers (R, 2) of the current rows from the last solve; zero for new rows."""
        n_static, n_pairs, n_mov = rows.sep.owner.size, len(rows.pairs), rows.n_moving
        st = np.zeros((n_static, 2))
        k = min(n_static, len(self._lam_static))
        st[:k] = self._lam_static[:k]
        mv = np.zeros((n_pairs, n_mov, 2))
        if self._lam_moving.shape[1] == n_mov:
            p = min(n_pairs, len(self._lam_moving))
            mv[:p] = self._lam_moving[:p]
        return np.concatenate([st, mv.reshape(-1, 2)])

    def _keep_duals(self, rows: Rows, lam: Array) -> None:
        n_static = rows.sep.owner.size
        self._lam_static = lam[:n_static].copy()
        self._lam_moving = lam[n_static:].reshape(len(rows.pairs), rows.n_moving, 2).copy()

    def solve(self, rows: Rows, z_lin: Array, moving: Array, rho: float) -> tuple[Array, float]:
        """Free coefficients (N, D, nz) after ADMM and the sweep, and the largest row violation (the slack).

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
        N, D, nz = z_lin.shape
        m = D * nz
        psi, dbase, d, _ = rows.separation(z_lin, moving)
        n = rows.normals(d)
        R = len(n)
        g = (n[:, :, None] * psi[:, None, :]).reshape(R, m)
        b = pr.eps * (1.0 + self.margin) - np.einsum("rd,rd->r", n, dbase)
        owner = rows.sep.row_pair
        n_pairs = len(rows.pairs)
        veh = np.concatenate([rows.sep_I, rows.sep_J])  # copy k < R: vehicle i of row k; k >= R: vehicle j
        G = np.concatenate([g, -g])  # (2R, m): each copy's row of its own vehicle's coefficients
        Bt = _copy_matrix(G, veh, N)
        own = self._own_rows(rows, z_lin)
        if self.polishing:
            polished = self._sweep(z_lin, G, Bt, b, veh, owner, n_pairs, rho, own)
            return polished, self._slack(polished, Bt, b, own)
        tol = self.tol
        self.tols.append(tol)
        lam = self._warm_duals(rows)
        # The ADMM works on the rows that may bind: those within a fraction of eps at z_lin or with a kept
        # multiplier. A row left out costs nothing at a point that keeps it, while in the ADMM each of its
        # copies pulls its vehicle back like a proximal term; those the ADMM point breaks join, and the
        # ADMM goes on from there (its iterations in all at most max_iter). The sweep then has every row.
        a0 = Bt @ z_lin.ravel()
        use = (a0[:R] + a0[R:] - b < _NEAR * pr.eps) | (np.abs(lam).sum(axis=1) > 0)
        z: Array = z_lin.reshape(N, m)
        budget, used = self.max_iter * (_FINAL if self._final else 1), 0
        if self._final:
            tol = tol / _FINAL**2
        y = a0
        s_pair = np.zeros(n_pairs)
        r_rel = 0.0
        runs: list[int] = []
        for _ in range(_JOIN):
            k = np.flatnonzero(use)
            runs.append(len(k))
            kk = np.concatenate([k, R + k])
            Gk = G[kk]
            Btk = _copy_matrix(Gk, veh[kk], N)
            incidence = sp.csr_matrix((np.ones(2 * len(k)), (veh[kk], np.arange(2 * len(k)))), shape=(N, 2 * len(k)))
            gram = np.asarray(incidence @ (Gk[:, :, None] * Gk[:, None, :]).reshape(-1, m * m)).reshape(N, m, m)
            z, lam_k, y_k, s_pair, it, r_rel = self._admm(
                z, Gk, Btk.T.tocsr(), Btk, gram, b[k], owner[k], n_pairs, veh[kk], lam[k], rho, own, tol, budget - used
            )
            used += it
            lam[k] = lam_k
            a = Bt @ z.ravel()
            y = a.copy()
            y[kk] = y_k
            broken = ~use & (a[:R] + a[R:] < b)
            if not broken.any() or used >= budget:
                break
            use |= broken
        self.iterations.append(used)
        self.admm_rows.append(runs)
        self.residuals.append(r_rel)
        self._pair_slack = s_pair if self.max_iter else np.zeros(n_pairs)
        self._copies = y
        self._keep_duals(rows, lam)
        self._lam_vehicle = np.bincount(veh, weights=np.abs(np.concatenate([lam[:, 0], lam[:, 1]])), minlength=N)
        z = z.reshape(z_lin.shape)
        self.admm_point = z
        # The sweep keeps the rows less the pairs' slacks the ADMM settled on: where the linearisation is
        # inconsistent (the first one of a dense swarm), the penalty, not the sweep, decides what gives. An ADMM
        # point farther than _SWEEP_FROM from its rows is returned as it is: the sweep would move its vehicles
        # far (each against its partners' old values), and the loop linearises again at a point nearer the
        # central QP's optimum. Its shortfall is the slack. From then on the ADMM points are the iterates until
        # their cost settles (_POLISH; at the latest by polish_by QPs); then the step polishes: the next ADMM
        # point, given _FINAL times the iterations (measured at N = 1024: J / LB 1.520 -> 1.506 on seed 0), is
        # swept, and every later QP is one split sweep at its linearisation point (no ADMM), which keeps a
        # feasible point where it is and moves only the vehicles of rows it breaks, so the iterates settle and
        # the certificate can accept one. (Sweeping ADMM points that keep moving left 8 to 16 pairs below eps on
        # the grid at every one of 40 iterations at N = 1024: their dips move between the rows.)
        a = Bt @ z.ravel()
        cost, last = var.cost(z), self._cost
        self._cost = cost
        if float(np.max(b - self._pair_slack[owner] - a[:R] - a[R:], initial=0.0)) > _SWEEP_FROM * pr.eps:
            self.sweeping = False
        else:
            if self._final:
                self.sweeping = self.polishing = True
            elif not self.sweeping and (abs(last - cost) <= _POLISH * cost or len(self.iterations) >= self.polish_by):
                self._final = True  # the next QP's ADMM, given more iterations, is swept
            if self.sweeping:
                z = self._sweep(z, G, Bt, b - self._pair_slack[owner], veh, owner, n_pairs, rho, own)
        return z, self._slack(z, Bt, b, own)

    def _slack(self, z: Array, Bt: sp.csr_matrix, b: Array, own: tuple[Any, ...] | None) -> float:
        """The largest row violation at z (N, D, nz), less what the rows' margin covers."""
        N = z.shape[0]
        R = len(b)
        a = Bt @ z.ravel()
        slack = float(np.max(b - a[:R] - a[R:], initial=0.0))
        if own is not None and own[4].size:
            ov, oc, ol = own[3], own[4], own[5]
            slack = max(slack, float(np.max(ol - np.einsum("rk,rk->r", oc, z.reshape(N, -1)[ov]), initial=0.0)))
        # Rows ask eps (1 + margin): a shortfall within that margin (a compiled solve's last digits, or what the
        # sweep's passes left, measured up to 6e-4 m at N = 1024) still keeps eps at the row, and counts as kept.
        return max(slack - max(self.margin, 0.5 * MARGIN) * self.var.problem.eps, 0.0)

    def _own_rows(self, rows: Rows, z_lin: Array) -> tuple[Any, ...] | None:
        """A vehicle's own rows: limits and regions (two-sided, hard), obstacles (one-sided, soft); None without."""
        cveh, ccoef, clo, chi = rows.vehicle_rows
        if rows.n_obstacle_rows:
            ov, oc, ol = rows.obstacle_rows(z_lin)
        else:
            ov, oc, ol = np.empty(0, dtype=np.int64), np.empty((0, ccoef.shape[1])), np.empty(0)
        if not (cveh.size or ov.size):
            return None
        return cveh, ccoef, (clo, chi), ov, oc, ol

    def _admm(
        self,
        z0: Array,
        G: Array,
        B: sp.csr_matrix,
        Bt: sp.csr_matrix,
        gram: Array,
        b: Array,
        owner: Array,
        n_pairs: int,
        veh: Array,
        lam: Array,
        rho: float,
        own: tuple[Any, ...] | None,
        tol: float,
        budget: int,
    ) -> tuple[Array, Array, Array, Array, int, float]:
        """Consensus ADMM from z0 (N, m) and the multipliers lam (R, 2) of its rows, ``budget`` iterations at most.

        Returns the ADMM point z (N, m), the rows' multipliers (R, 2), the copies (2R,), the pairs'
        slacks, the iterations run and the relative primal residual at the end.
        """
        N, m = z0.shape
        R = len(b)
        eps = self.var.problem.eps
        if self.beta is None and len(G):  # the cost's curvature over the rows' curvature
            per = float(np.mean(np.einsum("rk,rk->r", G, G)))
            self.beta = self.beta_factor * float(np.mean(self._h)) / max(per, 1e-300)
        beta = self.beta if self.beta is not None else 1.0  # no rows: beta is moot
        u = np.concatenate([lam[:, 0], lam[:, 1]]) / beta
        z = z0.copy()
        a = Bt @ z.ravel()
        y = a.copy()
        H = np.zeros((N, m, m))
        idx = np.arange(m)

        def factor(beta: float) -> Array:
            H[:] = beta * gram
            H[:, idx, idx] += self._h
            return np.linalg.inv(H)

        Minv = factor(beta)
        it = 0
        r_rel = 0.0
        s = np.zeros(n_pairs)
        relax = self.relax
        for it in range(1, budget + 1):
            a_r = relax * a + (1.0 - relax) * y  # over-relaxation (Boyd et al. 2011, 3.4.3)
            v = a_r + u
            e = b - v[:R] - v[R:]
            s = slack_prox(e, owner, n_pairs, rho, rho / eps, beta)
            shift = 0.5 * np.maximum(e - s[owner], 0.0)
            y_old = y
            y = v + np.concatenate([shift, shift])
            u = v - y  # u + a_r - y
            rhs = (B @ (beta * (y - u))).reshape(N, m)
            z = self._vehicle_update(rhs, Minv, H, own) if own is not None else np.einsum("nij,nj->ni", Minv, rhs)
            a = Bt @ z.ravel()
            if it % _CHECK == 0 or it == budget:
                r_pri = _norm(a - y)
                r_dual = beta * _norm(B @ (y - y_old))
                scale_p = max(_norm(a), _norm(y), 1e-300)
                scale_d = max(beta * _norm(B @ u), 1e-300)
                r_rel = r_pri / scale_p
                if r_rel <= tol and r_dual / scale_d <= tol:
                    break
                if r_pri / scale_p > _BALANCE * r_dual / scale_d:
                    beta, u = beta * 2.0, u / 2.0
                    Minv = factor(beta)
                elif r_dual / scale_d > _BALANCE * r_pri / scale_p:
                    beta, u = beta / 2.0, u * 2.0
                    Minv = factor(beta)
        if len(G):
            self.beta = beta
        return z, np.stack([u[:R], u[R:]], axis=1) * beta, y, s, it, r_rel

    def _vehicle_update(self, rhs: Array, Minv: Array, H: Array, own: tuple[Any, ...]) -> Array:
        """The vehicle update with own rows: the batched small QPs of the vehicles that have some."""
        z = np.einsum("nij,nj->ni", Minv, rhs)
        cveh, ccoef, (clo, chi), ov, oc, ol = own
        vehs, A, c, soft = _stack_own(cveh, ccoef, clo, chi, ov, oc, ol)
        if not vehs.size:
            return z
        n_b, _, m = A.shape
        # Obstacle rows are soft: one slack per vehicle, at a price far above the ADMM's scale.
        price = 1e6 * float(np.max(np.abs(rhs), initial=1.0))
        Hb = np.zeros((n_b, m + 1, m + 1))
        Hb[:, :m, :m] = H[vehs]
        Hb[:, m, m] = price * 1e-6
        f = np.concatenate([-rhs[vehs], np.full((n_b, 1), price)], axis=1)
        Ab = np.concatenate([A, soft[:, :, None]], axis=2)
        Ab = np.concatenate([Ab, np.zeros((n_b, 1, m + 1))], axis=1)
        Ab[:, -1, m] = 1.0
        cb = np.concatenate([c, np.zeros((n_b, 1))], axis=1)
        x, ok = solve_each(Hb, f, Ab, cb)
        z[vehs[ok]] = x[ok, :m]
        return z

    def _sweep(
        self,
        z_a: Array,
        G: Array,
        Bt: sp.csr_matrix,
        b: Array,
        veh: Array,
        owner: Array,
        n_pairs: int,
        rho: float,
        own: tuple[Any, ...] | None,
    ) -> Array:
        """A Jacobi sweep of per-vehicle QPs with every row split at the ADMM point z_a.

        Where a vehicle's halves conflict (it is pushed from two sides; its slack then takes
        them), its partners take the whole of those rows in a second pass, which re-solves the
        vehicles of the rows still short only (at most :data:`_PASSES` passes).
        """
        N, D, nz = z_a.shape
        m = D * nz
        R = len(b)
        z = z_a.reshape(N, m).copy()
        z[np.setdiff1d(np.arange(N), veh)] = 0.0  # vehicles without rows: their unconstrained optimum
        a = Bt @ z.ravel()
        # Only the vehicles of rows the ADMM point breaks move; the others keep their point, which keeps
        # their halves (a row's share of a negative residual is below the point's own value).
        short = b - a[:R] - a[R:]
        bad = short > 0.25 * MARGIN * self.var.problem.eps
        todo = np.unique(np.concatenate([veh[:R][bad], veh[R:][bad]]))
        weight = np.full(2 * R, 0.5)  # each copy's share of its row's residual
        table = self._vehicle_table(G, veh, own, N)
        for k in range(_PASSES):
            if not todo.size:
                break
            theta = b - a[:R] - a[R:]
            half = a + weight * np.concatenate([theta, theta])  # the two shares sum to b
            if k == 0 and self.split_at_copies and self._copies is not None and len(self._copies) == 2 * R:
                half = self._copies
            sigma = self._solve_vehicles(z, todo, half, table, rho)
            a = Bt @ z.ravel()
            short = b - a[:R] - a[R:]
            bad = short > 0.25 * MARGIN * self.var.problem.eps  # within the margin's rounding (see solve)
            if not bad.any():
                break
            # Rows still short: the copy whose vehicle kept its slack yields, its partner takes the rest.
            yielded = sigma[veh] > 0
            both = np.concatenate([bad, bad])
            pair_yield = np.concatenate([yielded[R:], yielded[:R]])  # the partner's copy yielded
            weight = np.where(both & yielded & ~pair_yield, 0.0, np.where(both & pair_yield & ~yielded, 1.0, 0.5))
            if k >= _SHARE_PASSES:  # chains of conflicts: both vehicles of a row still short take all of it
                weight = np.where(both, 1.0, weight)
            todo = np.unique(np.concatenate([veh[:R][bad], veh[R:][bad]]))
        return z.reshape(z_a.shape)

    def _vehicle_table(self, G: Array, veh: Array, own: tuple[Any, ...] | None, n_vehicles: int) -> _Table:
        """Every vehicle's sweep rows, built once per sweep (a pass fills in the halves and takes its vehicles')."""
        m = G.shape[1]
        if own is not None:
            cveh, ccoef, (clo, chi), ov, oc, ol = own
        else:
            cveh = ov = np.empty(0, dtype=np.int64)
            ccoef = oc = np.empty((0, m))
            clo = chi = ol = np.empty(0)
        # One-sided rows A x >= c per vehicle, stacked by vehicle: limits and regions (hard, both sides), the
        # halves and obstacle rows (soft: the vehicle's slack, the last column, takes them), the slack >= 0.
        lo_ok, hi_ok = np.isfinite(clo), np.isfinite(chi)
        hard = int(lo_ok.sum() + hi_ok.sum())
        rv = np.concatenate([cveh[lo_ok], cveh[hi_ok], veh, ov, np.arange(n_vehicles)])
        A = np.zeros((len(rv), m + 1))
        A[:, :m] = np.concatenate([ccoef[lo_ok], -ccoef[hi_ok], G, oc, np.zeros((n_vehicles, m))])
        A[hard:, m] = 1.0
        c = np.concatenate([clo[lo_ok], -chi[hi_ok], np.zeros(len(veh)), ol, np.zeros(n_vehicles)])
        order = np.argsort(rv, kind="stable")
        at = np.empty(len(rv), dtype=np.int64)
        at[order] = np.arange(len(rv))
        start = np.searchsorted(rv[order], np.arange(n_vehicles + 1))
        return _Table(A[order], c[order], at[hard : hard + len(veh)], start)

    def _solve_vehicles(self, z: Array, todo: Array, half: Array, table: _Table, rho: float) -> Array:
        """Per-vehicle QPs of the vehicles ``todo`` (sorted, in place in z (N, m)); every vehicle's sweep slack (N,)."""
        N, m = z.shape
        eps = self.var.problem.eps
        sigma = np.zeros(N)
        if not todo.size:
            return sigma
        table.c[table.copy_at] = half
        lo, count = table.start[todo], np.diff(table.start)[todo]
        begin = np.concatenate([[0], np.cumsum(count)])
        rows = np.repeat(lo - begin[:-1], count) + np.arange(begin[-1])  # each todo vehicle's rows, in turn
        n_b = len(todo)
        # Each vehicle's slack priced well above the sum of its rows' ADMM multipliers, what a converged
        # ADMM point's halves need (see above): the slack stays zero there, and numbers stay moderate.
        price = _SWEEP_PRICE * (self._lam_vehicle[todo] + 1e-3 * rho)
        Hb = np.zeros((n_b, m + 1, m + 1))
        Hb[:, np.arange(m), np.arange(m)] = self._h[todo]
        Hb[:, m, m] = price / eps
        f = np.concatenate([np.zeros((n_b, m)), price[:, None]], axis=1)
        x, ok = solve_rows(Hb, f, table.A[rows], table.c[rows], begin)
        z[todo[ok]] = x[ok, :m]  # a vehicle DAQP fails on keeps its point
        sigma[todo[ok]] = x[ok, m]
        return sigma


@dataclass
class _Table:
    """A sweep's rows ``A x >= c`` (x: a vehicle's coefficients and its slack), stacked by vehicle.

    Attributes
    ----------
    A : ndarray, shape (M, m + 1)
    c : ndarray, shape (M,)
        The halves' entries are a pass's (:meth:`ConsensusStep._solve_vehicles` fills them in).
    copy_at : ndarray of int, shape (2R,)
        Where each copy's half lies in A and c.
    start : ndarray of int, shape (N + 1,)
        Vehicle v's rows are ``start[v]:start[v + 1]``.
    """

    A: Array
    c: Array
    copy_at: Array
    start: Array


def _copy_matrix(G: Array, veh: Array, n_vehicles: int) -> sp.csr_matrix:
    """B^T (2R, N m), one copy per row: B^T z gives every copy's value g^T z_veh, B w sums copies per vehicle."""
    n_copies, m = G.shape
    return sp.csr_matrix(
        (G.ravel(), (veh[:, None] * m + np.arange(m)).ravel(), np.arange(0, n_copies * m + 1, m)),
        shape=(n_copies, n_vehicles * m),
    )


def _stack_own(
    cveh: Array,
    ccoef: Array,
    clo: Array,
    chi: Array,
    ov: Array,
    oc: Array,
    ol: Array,
    soft_two: Array | None = None,
) -> tuple[Array, Array, Array, Array]:
    """Rows per vehicle as padded one-sided arrays: vehicles (V,), A (V, r, m), c (V, r), soft (V, r).

    Two-sided rows ``lo <= C z <= hi`` become ``C z >= lo`` and ``-C z >= -hi`` (infinite sides
    dropped); obstacle rows ``o z >= l`` are soft. Padded rows are ``0 >= -1``.
    """
    m = ccoef.shape[1] if ccoef.ndim == 2 else oc.shape[1]
    st = np.zeros(len(cveh)) if soft_two is None else soft_two
    lo_ok, hi_ok = np.isfinite(clo), np.isfinite(chi)
    v = np.concatenate([cveh[lo_ok], cveh[hi_ok], ov])
    A = np.concatenate([ccoef[lo_ok], -ccoef[hi_ok], oc])
    c = np.concatenate([clo[lo_ok], -chi[hi_ok], ol])
    soft = np.concatenate([st[lo_ok], st[hi_ok], np.ones(len(ov))])
    if not v.size:
        return np.empty(0, dtype=np.int64), np.empty((0, 0, m)), np.empty((0, 0)), np.empty((0, 0))
    order = np.argsort(v, kind="stable")
    v, A, c, soft = v[order], A[order], c[order], soft[order]
    vehs, start, count = np.unique(v, return_index=True, return_counts=True)
    slot = np.arange(len(v)) - np.repeat(start, count)
    k = np.repeat(np.arange(len(vehs)), count)
    width = int(count.max())
    Ap = np.zeros((len(vehs), width, m))
    cp = np.full((len(vehs), width), -1.0)
    sp_ = np.zeros((len(vehs), width))
    Ap[k, slot], cp[k, slot], sp_[k, slot] = A, c, soft
    return vehs, Ap, cp, sp_
