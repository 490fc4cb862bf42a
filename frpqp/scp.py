"""Sequential convexification of the FRP problem (DESIGN.md 3).

Variables are the free input coefficients ``z`` (N, D, K-3) left once the boundary
conditions are eliminated (:mod:`frpqp.basis`), plus one slack per constrained pair.
With the energy-orthonormal elimination the cost is ``sum W ||z||^2`` + a constant,
so ``z = 0`` is the unconstrained optimum and the Hessian is diagonal.

At iterate z̄, each separation row (pair i, j at normalised time s) is the half-space
``n̄^T (p_i(s) - p_j(s)) + slack_ij >= eps`` with ``n̄`` the unit vector of the iterate's
separation: it lies inside ``||p_i - p_j|| >= eps``, so once an iterate is feasible
at the rows every later one is, and the cost does not rise. Slacks carry an exact
L1 penalty raised tenfold while they stay positive. Most rows *move*: they sit at the
previous iterate's dips of each pair's distance, so their times change values, not
the sparsity pattern; between pattern changes a persistent backend refactorises
numerically only.

The first linearisation point is the unconstrained optimum itself (returned without a QP
when it certifies), or, where vehicles nearly coincide there, that optimum bent to each
vehicle's right (:meth:`_SCP.perturbed_start`).

Only pairs that come near get rows (swept-box culling, :mod:`frpqp.culling`), added
as the iteration finds them. Every candidate answer is certified in continuous time
(:mod:`frpqp.certificate`); where the certificate still finds a violation, its worst
times become static rows (lazy constraint generation). Beyond ``_CENTRAL_MAX`` free
coefficients the QP is split into one small QP per vehicle (:class:`_SplitStep`).
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, replace
from functools import cached_property, lru_cache
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from .basis import basis
from .certificate import Certificate, Checks, all_pairs, certificate_from, certify, check, pair_dips
from .culling import near_pairs, swept_boxes
from .errors import BackendError, FrpqpError, InfeasibleError, InputError, SolverError
from .problem import Problem
from .qp import QPBackend, available_backends, make_backend
from .qp.base import SOCBlocks, csc_with_values, diagonal_csc
from .screening import Grid
from .solution import Solution
from .trajectory import Trajectory

__all__ = ["SCPOptions", "run_scp", "certify_all", "check_all", "near_pairs_of", "BackendFallbackWarning"]

Array = NDArray[Any]  # float arrays, and int index arrays alike

_MARGIN = 1e-5  # rows ask eps (1 + margin): the QP's rounding stays on the safe side
_SPLIT_MARGIN = 1e-3  # split QPs ask more: their iterates move more between linearisations
_SAMPLE_TOL = 1e-7  # relative: an iterate this close to the rows counts as feasible there
_DIPS = 2  # dips per pair followed by moving rows (3 rows each)
_SPREAD = (-0.25, 0.0, 0.25)  # moving rows per dip, in grid steps around it (central QP)
_SPLIT_SPREAD = (-0.5, 0.0, 0.5)  # wider for split QPs: their iterates move more between linearisations
_NEAR = 0.5  # pairs closer than eps (1 + near) at an iterate get rows
_ALL_PAIRS = 4096  # up to this many pairs every pair is screened; beyond, swept-box culling decides
_TABLE_MAX = 512  # up to this many vehicles, constrained pairs are found in an (N, N) table
_CENTRAL_MAX = 300  # free coefficients up to which method="auto" solves one central QP
_BIG = 1e30  # "no bound" for DAQP
_PERTURB = 0.25  # the perturbed start passes every vehicle eps/4 to its right
_START_MIN = 0.25  # below this many eps apart at z = 0, the first linearisation uses the perturbed start


class BackendFallbackWarning(UserWarning):
    """A QP backend failed mid-iteration and the next installed one took over."""


@dataclass(frozen=True)
class SCPOptions:
    """Settings of the iteration.

    Attributes
    ----------
    backend : str, QPBackend or sequence of them
        QP backend name(s) or instance(s); after a failure the next one takes over (with a
        warning). A single name also brings the other installed persistent backends as fallbacks.
        ``"auto"`` picks DAQP for QPs small enough to keep dense (formation-size problems,
        where its active set beats ADMM) and OSQP beyond.
    tol : float
        Stop when a certified iterate lowers the cost by less than ``tol`` (relative).
    max_iter : int
        QPs at most.
    callback : callable, optional
        Called as ``callback(iteration, trajectory)`` after every QP (for progress
        displays and tests); its return value is ignored.
    method : {"auto", "central", "split"}
        "central": one QP over all vehicles, solved by ``backend``; "split": one QP per
        vehicle with every separation half-space split at the pair's midpoint (see
        :class:`_SplitStep`); "auto": central up to 300 free coefficients, split beyond.
    """

    backend: str | QPBackend | tuple[str | QPBackend, ...] = "osqp"
    tol: float = 1e-4
    max_iter: int = 100
    callback: Callable[[int, Trajectory], object] | None = None
    method: str = "auto"


@lru_cache(maxsize=8)
def norm_directions(dim: int) -> tuple[Array, float]:
    """Unit directions U (n, D) and factor h: ``U a <= h r`` for all rows implies ``||a|| <= r``.

    The polytope is an inner approximation of the ball: h = cos(covering angle of U).
    """
    if dim == 1:
        return np.array([[1.0], [-1.0]]), 1.0
    if dim == 2:
        n = 16
        ang = 2 * np.pi * np.arange(n) / n
        return np.stack([np.cos(ang), np.sin(ang)], axis=1), float(np.cos(np.pi / n))
    if dim == 3:
        from scipy.spatial import SphericalVoronoi

        n = 48
        k = np.arange(n) + 0.5
        phi = np.arccos(1 - 2 * k / n)
        theta = np.pi * (1 + 5**0.5) * k
        u = np.stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)], axis=1)
        sv = SphericalVoronoi(u)
        # Covering angle: the farthest Voronoi vertex from its nearest direction.
        cosines = np.max(sv.vertices @ u.T, axis=1)
        return u, float(np.min(cosines))
    from .errors import InputError

    raise InputError(f"a_max / v_max: polyhedral norm bounds are implemented for D <= 3, got D = {dim}")


def _lateral(chord: Array) -> Array:
    """Deterministic unit vector to the right of each chord (N, D); zero where undefined."""
    n, d = chord.shape
    out = np.zeros_like(chord)
    if d == 2:
        out = np.stack([chord[:, 1], -chord[:, 0]], axis=1)
    elif d >= 3:  # to the right in the (x, y, z) subspace
        out = np.zeros_like(chord)
        out[:, :3] = np.cross(chord[:, :3], np.array([0.0, 0.0, 1.0]))
        flat = np.linalg.norm(out, axis=1) < 1e-12 * (1 + np.linalg.norm(chord, axis=1))
        out[flat, :3] = np.cross(chord[flat, :3], np.array([1.0, 0.0, 0.0]))
    norm = np.sqrt(np.einsum("nd,nd->n", out, out))[:, None]
    return np.divide(out, norm, out=np.zeros_like(out), where=norm > 0)


class _Rows:
    """Sample rows of the QP and the fixed sparse pattern they give.

    Separation rows are *static* (uniform samples, plus refinements) or *moving*:
    ``n_moving`` rows per constrained pair whose time follows the current iterate's
    lowest dips. A moving row changes values only, never the pattern, and puts a
    half-space exactly where the next violation would be.
    """

    def __init__(self, scp: _SCP, grid: Grid, pairs: Array,
                 spread: tuple[float, ...] = _SPREAD, use_soc: bool = False) -> None:
        self.scp = scp
        self.grid = grid
        self.use_soc = use_soc  # speed/acceleration bounds as exact cones instead of polytopes
        self.soc: SOCBlocks | None = None
        pr = scp.problem
        m = pr.n_samples
        self.samples = (np.arange(m) + 1.0) / (m + 1.0)
        self.s_range = (self.samples[0], self.samples[-1])  # rows stay off the fixed end points
        self.n_moving = _DIPS * len(spread)
        self.spread = grid.h * np.asarray(spread)  # moving-row offsets around each dip, per dip
        self.pairs = np.empty((0, 2), dtype=np.int64)  # constrained pairs, in the order they came
        self._keys = np.empty(0, dtype=np.int64)  # sorted keys i * N + j of self.pairs
        self._table: Array | None = None  # (N, N) index of each constrained pair, small N only
        self.sep_pair = np.empty(0, dtype=np.int64)
        self.sep_s = np.empty(0)
        n = pr.n_vehicles
        lim = pr.v_max is not None or pr.a_max is not None
        self.lim_vehicle = np.repeat(np.arange(n), m) if lim else np.empty(0, dtype=int)
        self.lim_s = np.tile(self.samples, n) if lim else np.empty(0)
        self.reg_index = np.arange(len(pr.regions)).repeat(m)
        self.reg_s = np.concatenate([self.samples] * len(pr.regions)) if pr.regions else np.empty(0)
        self.add_pairs(pairs)
        self.build()

    def index_of(self, pairs: Array) -> Array:
        """Position in :attr:`pairs` of each given pair (i < j), -1 where it is not constrained."""
        if not self._keys.size:
            return np.full(len(pairs), -1, dtype=np.int64)
        if self._table is not None:
            return self._table[pairs[:, 0], pairs[:, 1]]
        keys = pairs[:, 0] * self.scp.problem.n_vehicles + pairs[:, 1]
        pos = np.minimum(np.searchsorted(self._keys, keys), self._keys.size - 1)
        return np.where(self._keys[pos] == keys, self._order[pos], -1)

    def add_pairs(self, pairs: Array) -> int:
        """Constrain new pairs (ignoring known ones); they start with moving rows only.

        Static rows come later, where a settled iterate still breaks the pair's bound.
        """
        pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
        if len(self.pairs):
            pairs = pairs[self.index_of(pairs) < 0]
        if not len(pairs):
            return 0
        start = len(self.pairs)
        self.pairs = np.concatenate([self.pairs, pairs])
        n = self.scp.problem.n_vehicles
        keys = self.pairs[:, 0] * n + self.pairs[:, 1]
        self._order = np.argsort(keys)
        self._keys = keys[self._order]
        if n <= _TABLE_MAX:  # small groups: a dense (N, N) lookup table instead of a search
            if self._table is None:
                self._table = np.full((n, n), -1, dtype=np.int64)
            self._table[pairs[:, 0], pairs[:, 1]] = np.arange(start, start + len(pairs))
        return len(pairs)

    def add(self, kind: str, index: Array, s: Array) -> int:
        """Add static rows (skipping times within 1e-9 of a row of the same owner)."""
        owner_attr, s_attr = {"sep": ("sep_pair", "sep_s"), "lim": ("lim_vehicle", "lim_s"),
                              "reg": ("reg_index", "reg_s")}[kind]
        owner, times = getattr(self, owner_attr), getattr(self, s_attr)
        new_o = np.asarray(np.atleast_1d(index), dtype=owner.dtype)
        new_s = np.clip(np.asarray(np.atleast_1d(s), dtype=float), *self.s_range)
        # One sorted key per row, owner * 4 + time (times lie in [0, 1]): a new row is a repeat
        # when an existing or earlier new key lies within 1e-9 of its own.
        old = np.sort(owner * 4.0 + times)
        key = new_o * 4.0 + new_s
        pos = np.searchsorted(old, key)
        near_old = np.zeros(key.size, dtype=bool)
        if old.size:
            for nb in (np.minimum(pos, old.size - 1), np.maximum(pos - 1, 0)):
                near_old |= np.abs(old[nb] - key) <= 1e-9
        order = np.argsort(key, kind="stable")
        near_new = np.zeros(key.size, dtype=bool)
        near_new[order[1:]] = np.diff(key[order]) <= 1e-9
        keep = ~(near_old | near_new)
        if keep.any():
            setattr(self, owner_attr, np.concatenate([owner, new_o[keep]]))
            setattr(self, s_attr, np.concatenate([times, new_s[keep]]))
        return int(keep.sum())

    def _geometry(self, owner: Array, s: Array, dfeat: Array | None = None) -> tuple[Array, Array]:
        """Psi (R, nz) and base separation (R, D) of separation rows (``dfeat``: their pairs' base features)."""
        X = self.scp.basis.position_features(s)
        if dfeat is None:
            dfeat = self._pair_dfeat[owner]
        return X @ self.scp.psi_feat, (X[:, None, :] @ dfeat)[:, 0, :]

    def build(self) -> None:
        """Precompute static row geometry and the CSC pattern of A."""
        scp = self.scp
        pr, b = scp.problem, scp.basis
        D, nz = pr.dim, b.n_free
        Z = b.nullspace
        col = scp.col  # (N, D, nz) column of each free coefficient
        n_z = scp.n_z
        rows: list[Array] = []
        cols: list[Array] = []
        vals: list[Array] = []
        lo: list[Array] = []
        hi: list[Array] = []

        # Separation rows, static then moving (values change every iteration).
        P = len(self.pairs)
        i, j = self.pairs[:, 0], self.pairs[:, 1]
        self._pair_dfeat = scp.base_feat[i] - scp.base_feat[j]  # (P, K+3, D): base of p_i - p_j
        self._pair_sfeat = scp.base_feat[i] + scp.base_feat[j]
        veh_rows: list[tuple[Array, Array, Array, Array]] = []  # per-vehicle constant rows, for split QPs
        self.dyn_pair = np.repeat(np.arange(P), self.n_moving)
        self._dyn_dfeat = self._pair_dfeat[self.dyn_pair]
        if self.sep_pair.size:
            self.static_psi, self.static_dbase = self._geometry(self.sep_pair, self.sep_s)
        else:
            self.static_psi, self.static_dbase = np.empty((0, nz)), np.empty((0, D))
        owner = np.concatenate([self.sep_pair, self.dyn_pair])
        self.sep_I, self.sep_J = self.pairs[owner, 0], self.pairs[owner, 1]
        R = len(owner)
        rr = np.arange(R)
        block = D * nz
        rows += [np.repeat(rr, block), np.repeat(rr, block), rr]
        cols += [col[self.sep_I].reshape(R, block).ravel(), col[self.sep_J].reshape(R, block).ravel(), n_z + owner]
        vals += [np.zeros(2 * R * block + R)]
        lo.append(np.zeros(R))
        hi.append(np.full(R, np.inf))
        r0 = R

        # Slacks are nonnegative.
        rows.append(r0 + np.arange(P))
        cols.append(n_z + np.arange(P))
        vals.append(np.ones(P))
        lo.append(np.zeros(P))
        hi.append(np.full(P, np.inf))
        r0 += P

        # Speed and acceleration: cones ||y|| <= limit, or the polytope U y <= h limit, at each
        # (vehicle, time), y = v or a.
        self.soc = None
        if self.lim_vehicle.size and self.use_soc:
            self.soc = self._cones()
        elif self.lim_vehicle.size:
            U, h = norm_directions(D)
            _, phi_v, phi_a = b.input_matrices(self.lim_s)
            V = self.lim_vehicle
            L = len(V)
            nu = len(U)
            for limit, phi, base in (
                (pr.v_max, phi_v, scp.base_velocity(V, phi_v)),
                (pr.a_max, phi_a, scp.base_accel(V, phi_a)),
            ):
                if limit is None:
                    continue
                coef = U[None, :, :, None] * (phi @ Z)[:, None, None, :]  # (L, nu, D, nz)
                veh_rows.append((np.repeat(V, nu), coef.reshape(L * nu, block), np.full(L * nu, -np.inf),
                                 (h * limit - base @ U.T).ravel()))
                rows.append(np.repeat(r0 + np.arange(L * nu), block))
                cols.append(np.broadcast_to(col[V][:, None], (L, nu, D, nz)).ravel())
                vals.append(coef.ravel())
                lo.append(np.full(L * nu, -np.inf))
                hi.append((h * limit - base @ U.T).ravel())
                r0 += L * nu

        # Regions: lower <= p <= upper per axis at each (region, time).
        region_rows: tuple[Array, Array, Array, Array] | None = None
        if self.reg_index.size:
            grid = self.grid
            veh = grid.region_vehicle[self.reg_index]
            lower, upper = grid.region_lower[self.reg_index, 0], grid.region_upper[self.reg_index, 0]
            shrink = _MARGIN * (upper - lower)  # rows keep this much inside the box
            lower, upper = lower + shrink, upper - shrink
            X = b.position_features(self.reg_s)
            psi = X @ scp.psi_feat  # (G, nz)
            base = (X[:, None, :] @ scp.base_feat[veh])[:, 0, :]  # (G, D)
            G = len(veh)
            lo_r, hi_r = (lower - base).ravel(), (upper - base).ravel()
            region_rows = (veh, psi, lo_r, hi_r)
            rows.append(np.repeat(r0 + np.arange(G * D), nz))
            cols.append(col[veh].ravel())
            vals.append(np.repeat(psi, D, axis=0).ravel())  # (G, D, nz): psi for every axis
            lo.append(lo_r)
            hi.append(hi_r)
            r0 += G * D

        r = np.concatenate(rows)
        c = np.concatenate(cols)
        self.const_vals = np.concatenate(vals[1:])
        self._ones_const = np.concatenate([np.ones(R), self.const_vals])  # slack coefficients, constant rows
        self.perm = np.lexsort((r, c))
        n_var = n_z + P
        indptr = np.zeros(n_var + 1, dtype=np.int64)
        np.cumsum(np.bincount(c, minlength=n_var), out=indptr[1:])
        self.indices = r[self.perm].astype(np.int32)
        self.indptr = indptr
        self.shape = (r0, n_var)
        self._pattern: sp.csc_matrix | None = None  # A's pattern, validated once, for matrix()
        self.l = np.concatenate(lo)
        self.u = np.concatenate(hi)
        self.n_sep = R
        self._vehicle_parts = (veh_rows, region_rows)
        self._vehicle_rows: tuple[Array, Array, Array, Array] | None = None

    @property
    def vehicle_rows(self) -> tuple[Array, Array, Array, Array]:
        """Constant rows (limits, regions) per vehicle, for split QPs: vehicle, coefficients (r, D nz), lo, hi."""
        if self._vehicle_rows is None:
            parts, region_rows = self._vehicle_parts
            D, nz = self.scp.problem.dim, self.scp.basis.n_free
            if region_rows is not None:
                veh, psi, lo_r, hi_r = region_rows
                axis_coef = np.einsum("de,gk->gdek", np.eye(D), psi).reshape(len(veh) * D, D * nz)
                parts = [*parts, (np.repeat(veh, D), axis_coef, lo_r, hi_r)]
            if parts:
                cv, cc, cl, ch = (np.concatenate(p) for p in zip(*parts, strict=True))
            else:
                cv, cc, cl, ch = np.empty(0, dtype=np.int64), np.empty((0, D * nz)), np.empty(0), np.empty(0)
            self._vehicle_rows = (cv, cc, cl, ch)
        return self._vehicle_rows

    def _cones(self) -> SOCBlocks:
        """``(limit, y(t))`` in SOC(D+1) for every limit row: ``b - G z`` with b = (limit, base)."""
        scp = self.scp
        pr, b = scp.problem, scp.basis
        D, nz = pr.dim, b.n_free
        _, phi_v, phi_a = b.input_matrices(self.lim_s)
        V = self.lim_vehicle
        L = len(V)
        rows, cols, vals, rhs, dims = [], [], [], [], []
        r0 = 0
        for limit, phi, base in ((pr.v_max, phi_v, scp.base_velocity(V, phi_v)),
                                 (pr.a_max, phi_a, scp.base_accel(V, phi_a))):
            if limit is None:
                continue
            psi = phi @ b.nullspace  # (L, nz)
            cone = r0 + (D + 1) * np.arange(L)  # first row of each cone
            rows.append((cone[:, None, None] + 1 + np.arange(D)[None, :, None]) + 0 * psi[:, None, :])
            cols.append(scp.col[V])
            vals.append(-np.broadcast_to(psi[:, None, :], (L, D, nz)))
            rhs.append(np.concatenate([np.full((L, 1), limit), base], axis=1).ravel())
            dims += [D + 1] * L
            r0 += (D + 1) * L
        G = sp.csc_matrix((np.concatenate([v.ravel() for v in vals]),
                           (np.concatenate([r.ravel() for r in rows]).astype(np.int64),
                            np.concatenate([c.ravel() for c in cols]))), shape=(r0, scp.n_z + len(self.pairs)))
        return SOCBlocks(G=G, b=np.concatenate(rhs), dims=tuple(dims))

    def separation(self, z: Array, moving_s: Array) -> tuple[Array, Array, Array, Array]:
        """Geometry of every separation row at iterate z: psi (R, nz), base difference (R, D), d (R, D), times.

        ``base`` is the boundary-condition part of p_i(s) - p_j(s); ``d`` the iterate's p_i - p_j.
        """
        s_dyn = np.minimum(np.maximum(moving_s.ravel(), self.s_range[0]), self.s_range[1])
        psi, dbase = self._geometry(self.dyn_pair, s_dyn, self._dyn_dfeat)
        times = s_dyn
        if self.sep_s.size:  # static rows first
            psi = np.concatenate([self.static_psi, psi])
            dbase = np.concatenate([self.static_dbase, dbase])
            times = np.concatenate([self.sep_s, s_dyn])
        d = dbase + ((z[self.sep_I] - z[self.sep_J]) @ psi[:, :, None])[..., 0]
        return psi, dbase, d, times

    def normals(self, d: Array) -> Array:
        """Unit normals of separation vectors d (R, D), with the deterministic tie break at d = 0."""
        scp = self.scp
        norm = np.sqrt((d * d).sum(axis=1))
        tiny = norm <= 1e-12 * scp.length_scale
        if not tiny.any():
            return d / norm[:, None]
        n = np.divide(d, norm[:, None], out=np.zeros_like(d), where=~tiny[:, None])
        n[tiny] = scp.tie_direction(self.sep_I[tiny], self.sep_J[tiny])
        return n

    def pair_sum_base(self, s: Array) -> Array:
        """Boundary-condition part of p_i(s) + p_j(s) at every separation row: (R, D)."""
        owner = np.concatenate([self.sep_pair, self.dyn_pair])
        return np.einsum("rj,rjd->rd", self.scp.basis.position_features(s), self._pair_sfeat[owner])

    def linearise(self, z: Array, moving_s: Array) -> tuple[Array, Array]:
        """A values (CSC order) and lower bounds at iterate z, moving rows at times ``moving_s``.

        Parameters
        ----------
        z : ndarray, shape (N, D, nz)
        moving_s : ndarray, shape (P, n_moving)
            Normalised times of the moving rows.
        """
        eps_qp = self.scp.problem.eps * (1.0 + _MARGIN)
        psi, dbase, d, _ = self.separation(z, moving_s)
        n = self.normals(d)
        coef = (n[:, :, None] * psi[:, None, :]).ravel()  # (R, D, nz)
        Ax = np.concatenate([coef, -coef, self._ones_const])[self.perm]
        l = self.l.copy()
        l[: len(d)] = eps_qp - (n * dbase).sum(axis=1)
        return Ax, l

    def matrix(self, Ax: Array) -> sp.csc_matrix:
        """A as CSC with the fixed pattern (explicit zeros kept)."""
        if self._pattern is None:
            self._pattern = sp.csc_matrix((np.zeros(len(self.indices)), self.indices, self.indptr), shape=self.shape)
            self._pattern.indices.setflags(write=False)  # shared by every matrix made from it
            self._pattern.indptr.setflags(write=False)
        return csc_with_values(self._pattern, Ax)


class _SCP:
    """State of one sequential-convexification solve."""

    def __init__(self, problem: Problem, options: SCPOptions) -> None:
        self.problem = problem
        self.options = options
        self.basis = b = basis(problem.K, problem.T)
        N, D, nz = problem.n_vehicles, problem.dim, b.n_free
        init, fin = problem.initial, problem.final
        r = b.boundary_data(init.p, init.v, init.a, fin.p, fin.v, fin.a)  # (N, D, 4)
        self.c_part = r @ b.particular.T  # (N, D, K+1)
        self.cost_const = float(np.vdot(problem.W, (self.c_part**2) @ b.energy_diag))
        self._w = np.ascontiguousarray(problem.W[:, :, None])  # (N, D, 1): weights of the free coefficients
        self.n_z = N * D * nz
        self.col = np.arange(self.n_z).reshape(N, D, nz)
        self.length_scale = 1.0 + max(float(np.abs(init.p).max()), float(np.abs(fin.p).max()))
        # Positions in the basis's position features: p(s) = X(s) @ (base_feat + psi_feat z).
        self.psi_feat = b.position_coeffs @ b.nullspace  # (K+3, nz)
        feat = np.einsum("jk,ndk->njd", b.position_coeffs, self.c_part)  # (N, K+3, D)
        feat[:, 0] += init.p + 0.5 * problem.T * init.v
        feat[:, 1] += 0.5 * problem.T * init.v
        self.base_feat = feat

    @cached_property
    def right(self) -> Array:
        """Deterministic unit vector to the right of each vehicle's chord (N, D): the tie break."""
        return _lateral(self.problem.final.p - self.problem.initial.p)

    # ---- iterate geometry --------------------------------------------------------------
    def base_velocity(self, veh: Array, phi_v: Array) -> Array:
        """Velocity of the particular solution at the rows: (R, D)."""
        return self.problem.initial.v[veh] + np.einsum("rk,rdk->rd", phi_v, self.c_part[veh])

    def base_accel(self, veh: Array, phi_a: Array) -> Array:
        """Acceleration of the particular solution at the rows: (R, D)."""
        return np.einsum("rk,rdk->rd", phi_a, self.c_part[veh])

    def tie_direction(self, I: Array, J: Array) -> Array:
        """Deterministic normal where p_i = p_j exactly: their right-hand directions' difference."""
        d = self.right[I] - self.right[J]
        norm = np.linalg.norm(d, axis=1, keepdims=True)
        e0 = np.zeros_like(d)
        e0[:, 0] = 1.0
        return np.where(norm > 1e-12, d / np.where(norm > 0, norm, 1.0), e0)

    def perturbed_start(self) -> Array:
        """The tie-breaking first linearisation point: the unconstrained optimum bent eps/4 to each vehicle's right.

        Used where vehicles come within ``_START_MIN`` eps of each other at the unconstrained optimum.
        """
        b = self.basis
        phi_p, _, _ = b.input_matrices(np.array([0.5]))
        psi = (phi_p @ b.nullspace)[0]
        amp = _PERTURB * self.problem.eps
        return amp * self.right[:, :, None] * (psi / (psi @ psi))[None, None, :]

    def coef(self, z: Array) -> Array:
        """Input coefficients (N, D, K+1) for free coefficients z."""
        return self.c_part + z @ self.basis.nullspace.T

    def cost(self, z: Array) -> float:
        """J for free coefficients z."""
        return self.cost_const + float(np.vdot(z, self._w * z))


class _SplitStep:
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
    two to three times the central QP's (benchmarks/split_vs_central.py; README). The
    loop over vehicles dispatches one compiled solve per vehicle; the row geometry is
    computed vectorised before it.
    """

    name = "split+daqp"

    def __init__(self, scp: _SCP, sequential: bool = True) -> None:
        import daqp

        self._daqp = daqp
        self.scp = scp
        self.sequential = sequential
        self.sweeps = 0

    def solve(self, rows: _Rows, z_lin: Array, moving: Array, rho: float) -> tuple[Array, float]:
        scp = self.scp
        pr = scp.problem
        N, D, nz = pr.n_vehicles, pr.dim, scp.basis.n_free
        m = D * nz
        eps_qp = pr.eps * (1.0 + _SPLIT_MARGIN)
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
        n_c = len(cveh)
        veh = np.concatenate([I, J, cveh])
        A = np.concatenate([a, -a, ccoef])
        lo = np.concatenate([b_i, b_j, clo])
        hi = np.concatenate([np.full(2 * len(a), np.inf), chi])
        soft = np.concatenate([np.ones(2 * len(a)), np.zeros(n_c)])
        # Per row, for the sequential sweep: the partner, and both boundary parts seen from the owner.
        partner = np.concatenate([J, I, np.full(n_c, -1)])
        base_i, base_j = 0.5 * (sum_base + dbase), 0.5 * (sum_base - dbase)
        base_own = np.concatenate([base_i, base_j, np.zeros((n_c, D))])
        base_other = np.concatenate([base_j, base_i, np.zeros((n_c, D))])
        psi2 = np.concatenate([psi, psi, np.zeros((n_c, nz))])
        order = np.argsort(veh, kind="stable")
        veh, A, lo, hi, soft = veh[order], A[order], np.maximum(lo[order], -_BIG), np.minimum(hi[order], _BIG), \
            soft[order]
        partner, base_own, base_other, psi2 = partner[order], base_own[order], base_other[order], psi2[order]
        A = np.concatenate([A, soft[:, None]], axis=1)  # the slack column
        starts = np.searchsorted(veh, np.arange(N + 1))
        w = 2.0 * np.repeat(pr.W, nz, axis=1)  # (N, m)
        simple_lo = np.concatenate([np.full(m, -_BIG), [0.0]])
        simple_hi = np.full(m + 1, _BIG)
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
                    dn = own - other
                    nn = np.linalg.norm(dn, axis=1, keepdims=True)
                    keep = nn[:, 0] > 1e-12 * scp.length_scale  # else the split row's normal stays
                    nv = np.where(keep[:, None], dn / np.where(nn > 0, nn, 1.0), Ak[new, :m].reshape(-1, D, nz)[:, :, 0]
                                  / np.maximum(np.linalg.norm(Ak[new, :m].reshape(-1, D, nz)[:, :, 0], axis=1,
                                                              keepdims=True), 1e-300))
                    Ak[new, :m] = (nv[:, :, None] * ps[:, None, :]).reshape(-1, m)
                    lok[new] = eps_qp + np.einsum("rd,rd->r", nv, other - base_own[k][new])
            H = np.diag(hdiag[v])
            up, low = np.concatenate([simple_hi, hi[k]]), np.concatenate([simple_lo, lok])
            x, _, flag, _ = self._daqp.solve(H, f, Ak, up, low)
            if flag not in (1, 2):  # dual active sets can stall on near-parallel rows: interior point then
                x = self._fallback(H, f, Ak, low[m + 1 :], up[m + 1 :], int(v))
            z[v] = x[:m]
            done[v] = True
            slacks[v] = x[m]
        z[np.diff(starts) == 0] = 0.0  # vehicles without rows: their unconstrained optimum
        return z.reshape(N, D, nz), float(slacks.max(initial=0.0))

    def _fallback(self, H: Array, f: Array, A: Array, lo: Array, hi: Array, vehicle: int) -> Array:
        from .qp.clarabel_ import ClarabelBackend

        n = H.shape[0]
        bound = sp.eye(n, format="csr")[n - 1 :]  # slack >= 0
        backend = ClarabelBackend()
        backend.setup(sp.csc_matrix(H), f, sp.vstack([sp.csr_matrix(A), bound], format="csc"),
                      np.where(np.abs(np.append(lo, 0.0)) >= _BIG, -np.inf, np.append(lo, 0.0)),
                      np.where(np.append(hi, _BIG) >= _BIG, np.inf, np.append(hi, _BIG)))
        res = backend.solve()
        if not res.ok or res.x is None:
            raise SolverError(f"the split QP of vehicle {vehicle} failed in DAQP and Clarabel ({res.status})")
        return res.x


class _BackendChain:
    """The requested backend, and the next installed ones should it fail (in setup, update or solve).

    The problem lives in the current backend (:class:`~frpqp.qp.QPBackend` keeps its own
    copy, updated in place); a fallback is set up from the failed backend's copy.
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
        warnings.warn(f"QP backend {failed!r} {reason}; falling back to {self.backend.name!r}",
                      BackendFallbackWarning, stacklevel=5)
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

    def setup(self, P: sp.csc_matrix, q: Array, A: sp.csc_matrix, l: Array, u: Array,
              soc: SOCBlocks | None = None) -> None:
        self._setup_current((P, q, A, l, u, soc))

    def update(self, *, q: Array, Ax: Array, l: Array, Px: Array) -> None:
        try:
            self.backend.update(q=q, Ax=Ax, l=l, Px=Px)
        except FrpqpError:
            raise
        except Exception as exc:
            self._switch(f"failed in update ({type(exc).__name__}: {exc})")

    def solve(self, x0: Array | None) -> Any:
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


def _auto_backend(n_z: int, shape: tuple[int, int]) -> str:
    """The backend of ``backend="auto"``: DAQP or OSQP.

    DAQP up to ``_CENTRAL_MAX`` free coefficients while A stays well within dense storage
    (room to grow fourfold), OSQP beyond.
    """
    from .qp.daqp_ import DAQPBackend

    m, n = shape
    if n_z <= _CENTRAL_MAX and 4 * m * n <= DAQPBackend.max_dense and "daqp" in available_backends():
        return "daqp"
    return "osqp"


def _backend_names(backend: str | QPBackend | tuple[str | QPBackend, ...]) -> tuple[str | QPBackend, ...]:
    """The requested backend(s), then the other installed persistent ones as fallbacks.

    A :class:`~frpqp.qp.QPBackend` instance is used as it is (no fallbacks): the way to
    plug in a solver of one's own.
    """
    if isinstance(backend, QPBackend):
        return (backend,)
    if not isinstance(backend, (str, tuple, list)) or (
        not isinstance(backend, str) and not all(isinstance(b, (str, QPBackend)) for b in backend)
    ):
        raise BackendError(f"backend: expected a solver name, a QPBackend or a sequence of them, got {backend!r}")
    if isinstance(backend, str):
        others = [b for b in available_backends() if ":" not in b and b != backend.strip().lower()]
        return (backend, *others)
    names = tuple(backend)
    if not names:
        raise SolverError("backend: no backend given")
    return names


def near_pairs_of(traj: Trajectory, radius: float) -> Array:
    """Pairs that may come within ``radius`` (all pairs for small groups, else swept-box culling)."""
    n = traj.n_vehicles
    if n * (n - 1) // 2 <= _ALL_PAIRS:
        return all_pairs(n)
    lower, upper = swept_boxes(traj.series[0])
    return near_pairs(lower, upper, radius)


def certify_all(traj: Trajectory) -> Certificate:
    """The certificate over every pair: those the boxes cannot prove at least min-distance apart.

    Culled pairs are at least the culling radius apart; the radius is raised to the
    exact minimum found until that minimum is no larger than the radius, so the
    reported minimum is the minimum over all pairs.
    """
    return _over_all_pairs(traj, lambda pairs: (None, certify(traj, pairs)))[1]


def check_all(traj: Trajectory, n_local: int = 0) -> tuple[Checks, Certificate]:
    """:func:`certify_all` with the per-pair and per-vehicle :class:`Checks` it is built from."""
    def run(pairs: Array) -> tuple[Checks, Certificate]:
        ch = check(traj, pairs, n_local=n_local)
        return ch, certificate_from(traj.problem, ch)

    return _over_all_pairs(traj, run)


def _over_all_pairs(traj: Trajectory, run: Callable[[Array], tuple[Any, Certificate]]) -> tuple[Any, Certificate]:
    """``run`` on the pairs within the culling radius, widened until the minimum found lies within it."""
    problem = traj.problem
    radius = problem.eps
    n = problem.n_vehicles
    while True:
        pairs = near_pairs_of(traj, radius)
        out = run(pairs)
        cert = out[1]
        if cert.min_separation <= radius or len(pairs) == n * (n - 1) // 2:
            return out
        radius = cert.min_separation * (1.0 + 1e-9) if np.isfinite(cert.min_separation) else 2.0 * radius


def run_scp(problem: Problem, options: SCPOptions | None = None) -> Solution:
    """Solve ``problem`` by sequential convexification and certify the answer.

    With ``method="auto"``, groups beyond 300 free coefficients are solved by split
    (per-vehicle) QPs first; should those not reach a certified answer, the central QP
    takes over from scratch (its time adds to ``solve_time``).

    Returns
    -------
    Solution
        Certified (``solution.certificate.holds``).

    Raises
    ------
    InfeasibleError
        No certified iterate within ``max_iter``, slacks that never vanish, or limits
        that cannot hold; the error names the pair (or vehicle), the time and the
        violation left.
    """
    options = options or SCPOptions()
    if options.method not in ("auto", "central", "split"):
        raise InputError(f"method: expected 'auto', 'central' or 'split', got {options.method!r}")
    n_z = problem.n_vehicles * problem.dim * (problem.K - 3)
    if options.method == "central" or (options.method == "auto" and n_z <= _CENTRAL_MAX):
        return _run(problem, options, split=False)
    t0 = time.perf_counter()
    try:
        return _run(problem, options, split=True)
    except InfeasibleError:
        if options.method == "split":
            raise
    sol = _run(problem, options, split=False)
    return replace(sol, solve_time=time.perf_counter() - t0)


def _run(problem: Problem, options: SCPOptions, split: bool) -> Solution:
    """One sequential-convexification solve, with split (per-vehicle) or central QPs."""
    t_start = time.perf_counter()
    scp = _SCP(problem, options)
    N, D, nz = problem.n_vehicles, problem.dim, scp.basis.n_free
    T, eps = problem.T, problem.eps
    near = eps * (1.0 + _NEAR)
    grid = Grid(problem, scp.basis, scp.c_part, 4 * (problem.n_samples + 1) + 1)
    auto = isinstance(options.backend, str) and options.backend.strip().lower() == "auto"
    chain = _BackendChain(_backend_names(options.backend)) if not split and not auto else None
    step = _SplitStep(scp) if split else None
    rho = 10.0 * max(scp.cost_const, 1e-12) / eps * max(1.0, problem.n_samples / 4)
    rho_max = rho * 1e8

    def objective(n_pairs: int) -> tuple[sp.csc_matrix, Array]:
        # Slack s of a pair costs rho s + (rho / eps) s^2 / 2: the L1 part keeps the penalty exact
        # (s = 0 whenever the row multipliers stay below rho), the small quadratic part keeps the
        # QP strongly convex, which first-order solvers (OSQP) need to converge fast.
        diag = np.concatenate([np.repeat(2.0 * problem.W.ravel(), nz), np.full(n_pairs, rho / eps)])
        return diagonal_csc(diag), np.concatenate([np.zeros(scp.n_z), np.full(n_pairs, rho)])

    few = N * (N - 1) // 2 <= _ALL_PAIRS

    def screen_near(z: Array) -> tuple[Array, Any]:
        cand = all_pairs(N) if few else near_pairs_of(Trajectory(problem, scp.coef(z)), near)
        return cand, grid.screen(z, cand, _DIPS)

    # First linearisation point: the unconstrained optimum z = 0, unless two vehicles come
    # close to coinciding there (normals undefined); then the perturbed start breaks the tie.
    z_lin = np.zeros((N, D, nz))
    cand, screen = screen_near(z_lin)
    if screen.feasible:
        # The unconstrained optimum keeps every bound on the grid: if it certifies, it is the
        # global optimum, found without a QP (iterations 0, empty history).
        first = certify_all(Trajectory(problem, scp.coef(z_lin)))
        if first.holds:
            return Solution(problem=problem, coef=scp.coef(z_lin), certificate=first, iterations=0, history=[],
                            status="converged", solve_time=time.perf_counter() - t_start,
                            backend=step.name if step is not None else chain.backend.name if chain else "none")
    if screen.min_dist < _START_MIN * eps:
        z_lin = scp.perturbed_start()
        cand, screen = screen_near(z_lin)
    use_soc = chain is not None and chain.backend.supports_soc and (problem.v_max is not None
                                                                    or problem.a_max is not None)
    rows = _Rows(scp, grid, cand[screen.pair_min < near], spread=_SPLIT_SPREAD if split else _SPREAD,
                 use_soc=use_soc)
    if auto and not split:
        chain = _BackendChain(_backend_names(_auto_backend(scp.n_z, rows.shape)))
    moving = _moving(rows, cand, screen.dips, np.full((len(rows.pairs), rows.n_moving), 0.5))
    P, q = objective(len(rows.pairs))
    x_prev: Array | None = None
    history: list[dict[str, Any]] = []
    best: Array | None = None
    best_cert: Certificate | None = None
    candidates: list[tuple[float, int, Array]] = []  # grid-feasible iterates, to certify if none was
    closest: tuple[float, Array] | None = None
    prev_cost = np.inf
    stuck = 0
    converged = False
    need_setup = True
    it = 0
    for it in range(1, options.max_iter + 1):
        if step is not None:
            z, slack = step.solve(rows, z_lin, moving, rho)
            x = None
        else:
            assert chain is not None
            Ax, l = rows.linearise(z_lin, moving)
            if need_setup:
                chain.setup(P, q, rows.matrix(Ax), l, rows.u, rows.soc)
                need_setup = False
            else:
                chain.update(Ax=Ax, l=l, q=q, Px=P.data)
            res = chain.solve(x_prev)
            if res.infeasible:
                raise InfeasibleError(
                    "the speed, acceleration or region bounds cannot all hold at the sample times "
                    f"(QP backend {chain.backend.name!r}: {res.status}); relax a_max, v_max, the regions or T",
                    kind="limits",
                )
            x = res.x
            z = x[: scp.n_z].reshape(N, D, nz)
            slack = float(np.max(x[scp.n_z :], initial=0.0))
        cost = scp.cost(z)
        settled = prev_cost - cost <= options.tol * max(abs(cost), 1e-300)
        holds: bool | None = None
        ch: Checks | None = None
        cert: Certificate | None = None
        if settled or it == options.max_iter:
            # A candidate answer: certify it exactly, before the grid screen, which only an
            # iterate that goes on needs.
            traj = Trajectory(problem, scp.coef(z))
            cert = certify_all(traj)
            holds = cert.holds
        if not holds:
            cand, screen = screen_near(z)
            moving = _moving(rows, cand, screen.dips, moving)
            if step is not None:
                # Gauss-Seidel sweeps until the group is feasible, midpoint (Jacobi) splits after:
                # the first untangles crossings, the second then lowers the cost without raising it.
                step.sequential = not screen.feasible
            violation = eps - screen.min_dist
            if screen.feasible:
                candidates.append((cost, it, z))
                if cert is not None:  # certified and failed: every pair's lowest dips, for moving rows and refinement
                    ch, cert = check_all(traj, n_local=_DIPS)
                    moving = _moving(rows, ch.pairs, np.clip(ch.pair_local / T, *rows.s_range), moving)
        if cert is not None and (holds or ch is not None):
            violation = eps - cert.min_separation
        history.append(dict(iteration=it, cost=cost, violation=float(violation), certified=holds,
                            rows=rows.n_sep, pairs=len(rows.pairs), slack=slack,
                            rho=rho))
        if options.callback is not None:
            options.callback(it, Trajectory(problem, scp.coef(z)))
        if holds:
            assert cert is not None
            best, converged, best_cert = z, settled, cert
            break
        if closest is None or violation < closest[0]:
            closest = (float(violation), z)
        grow = rows.add_pairs(cand[screen.pair_min < near])  # pairs that came near
        if slack > _SAMPLE_TOL * eps and step is not None:
            # Split QPs: a boxed-in vehicle keeps a slack until its neighbours' midpoints move;
            # the penalty grows slowly and the iteration goes on.
            rho = min(rho * 2.0, rho_max)
        elif slack > _SAMPLE_TOL * eps:
            if rho < rho_max:
                rho *= 10.0
                q[scp.n_z :] *= 10.0
                P.data[scp.n_z :] *= 10.0
            else:
                stuck += 1
                if stuck >= 5:
                    break
        elif ch is not None:
            # Settled, yet a violation the moving rows do not reach: add static rows there.
            grow += _refine(rows, problem, ch, traj)
        elif settled and not screen.feasible:
            # Settled while still infeasible on the grid: a limit or region broken between
            # samples, or iterates that alternate between linearisations. Rows at the worst
            # grid times (limits, regions) and at the violating dips (pairs) settle both.
            bad = screen.pair_min < eps
            owner = rows.index_of(cand[bad])
            ok = owner >= 0
            grow += rows.add("sep", np.repeat(owner[ok], _DIPS), screen.dips[bad][ok].ravel())
            for kind, owners, times in screen.over:
                grow += rows.add(kind, owners, times)
        if grow:
            n_old = len(moving)
            rows.build()
            P, q = objective(len(rows.pairs))
            fresh = np.full((len(rows.pairs) - n_old, rows.n_moving), 0.5)  # until their dips are seen
            moving = _moving(rows, cand, screen.dips, np.concatenate([moving, fresh]))
            need_setup = True
        x_prev = None if need_setup else x
        z_lin = z
        prev_cost = cost
    if best is None:  # no settled iterate certified: the cheapest grid-feasible one that certifies
        for _, _, z in sorted(candidates, key=lambda c: c[:2])[:20]:
            best_cert = certify_all(Trajectory(problem, scp.coef(z)))
            if best_cert.holds:
                best = z
                break
    elapsed = time.perf_counter() - t_start
    if best is None or best_cert is None:
        raise _infeasible(problem, scp, closest, it)
    return Solution(problem=problem, coef=scp.coef(best), certificate=best_cert, iterations=it, history=history,
                    status="converged" if converged else "max_iter", solve_time=elapsed,
                    backend=step.name if step is not None else chain.backend.name if chain else "")


def _moving(rows: _Rows, pairs: Array, dips: Array, previous: Array) -> Array:
    """Moving-row times (P_rows, n_moving) from dips (P, _DIPS) found for ``pairs``; others keep theirs.

    Each dip gets rows at the dip and at ``rows.spread`` around it, so that a dip
    that shifts a little in the next iterate still meets a half-space.
    """
    out = np.array(previous, dtype=float).reshape(len(rows.pairs), rows.n_moving)
    idx = rows.index_of(pairs)
    ok = idx >= 0
    out[idx[ok]] = (dips[ok][:, :, None] + rows.spread).reshape(-1, rows.n_moving)
    return out


def _refine(rows: _Rows, problem: Problem, ch: Checks, traj: Trajectory) -> int:
    """Add rows where bounds are violated; return how many were added.

    A violating pair gets a row at every dip of its distance below eps (1 + 1e-4),
    not only at its worst one, so one round usually settles it.
    """
    T = problem.T
    added = 0
    bad = np.flatnonzero(ch.pair_dist < problem.eps)
    if bad.size:
        pairs = ch.pairs[bad]
        added += rows.add_pairs(pairs)
        idx, x = pair_dips(traj.series[0], pairs, problem.eps * (1.0 + 1e-4))
        owner = rows.index_of(pairs)
        added += rows.add("sep", np.concatenate([owner, owner[idx]]),
                          np.concatenate([ch.pair_time[bad] / T, (x + 1.0) / 2.0]))
    for limit, val, tt in ((problem.v_max, ch.speed, ch.speed_time), (problem.a_max, ch.accel, ch.accel_time)):
        if limit is not None and np.any(val > limit):
            over = np.flatnonzero(val > limit)
            added += rows.add("lim", over, tt[over] / T)
    reg_bad = np.flatnonzero(ch.region_excess > 0)
    if reg_bad.size:
        added += rows.add("reg", reg_bad, ch.region_time[reg_bad] / T)
    return added


def _infeasible(problem: Problem, scp: _SCP, closest: tuple[float, Array] | None,
                iterations: int) -> InfeasibleError:
    if closest is None:
        return InfeasibleError(f"no QP solution in {iterations} iterations", kind="separation")
    _, z = closest
    traj = Trajectory(problem, scp.coef(z))
    cert = certify_all(traj)
    if cert.min_separation < problem.eps:
        i, j = cert.pair
        left = problem.eps - cert.min_separation
        return InfeasibleError(
            f"no certified solution after {iterations} iterations: vehicles {i} and {j} come within "
            f"{cert.min_separation:.6g} of each other at t = {cert.time:.4g} s, {left:.3g} short of eps = "
            f"{problem.eps:g}; try a larger T, a larger K or a smaller eps",
            kind="separation", pair=(i, j), time=cert.time, violation=left, solution=traj,
        )
    for kind, what, limit_name, limit, value, vehicle, when in (
        ("speed", "speed", "v_max", problem.v_max, cert.max_speed, cert.speed_vehicle, cert.speed_time),
        ("accel", "acceleration", "a_max", problem.a_max, cert.max_accel, cert.accel_vehicle, cert.accel_time),
    ):
        if limit is not None and value > limit:
            return InfeasibleError(
                f"no certified solution: vehicle {vehicle} reaches {what} {value:.6g} > {limit_name} "
                f"{limit:g} at t = {when:.4g} s",
                kind=kind, vehicle=vehicle, time=when, violation=value - limit, solution=traj,
            )
    if cert.region_vehicle >= 0 and cert.region_violation > 0:
        return InfeasibleError(
            f"no certified solution: vehicle {cert.region_vehicle} leaves its region by "
            f"{cert.region_violation:.3g} at t = {cert.region_time:.4g} s",
            kind="region", vehicle=cert.region_vehicle, time=cert.region_time,
            violation=cert.region_violation, solution=traj,
        )
    return InfeasibleError(
        f"no certified solution within {iterations} iterations (the closest iterate: {cert.describe()})",
        kind="max_iter", solution=traj,
    )
