"""Sample rows of the central QP: separation half-spaces, limits and regions, on a fixed sparse pattern.

Longer than 500 lines: one class assembles every kind of row on one sparse pattern.

Separation rows are *static* (uniform samples, plus refinements where a certificate
found a violation) or *moving*: rows per constrained pair whose times follow the
current iterate's lowest dips, so their values change between iterations and the
sparsity pattern does not. Speed and acceleration bounds are exact second-order cones
for a backend that takes them, else an inner polytope; regions are box rows.

With an ellipsoid a separation row is the half-space in scaled coordinates: with
S = diag(1 / ellipsoid) and n̄ = S d̄ / ||S d̄||, ``n̄ᵀ S (p_i - p_j) >= eps``, i.e. the effective
normal ``S n̄`` (:meth:`Rows.normals`). Obstacle rows, per (vehicle i, obstacle k) pair and time,
are ``n̄ᵀ (p_i(s) - c_k) >= r_k`` with n̄ the unit vector from the center to the iterate in the
obstacle's axes; like pairs they have moving rows at each obstacle pair's dips, static rows where a
certificate found a violation, and one slack per constrained obstacle pair.
"""

from __future__ import annotations

from functools import lru_cache
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from ..errors import InputError
from ..qp.base import SOCBlocks, csc_with_values
from .geometry import geometry, obstacle_normals
from .screening import Grid, Screen

if TYPE_CHECKING:
    from .variables import Variables

__all__ = ["Rows", "norm_directions", "MARGIN", "DIPS", "SPREAD", "SPLIT_SPREAD"]

Array = NDArray[Any]  # float arrays, and int index arrays alike

MARGIN = 1e-5  # rows ask eps (1 + margin): the QP's rounding stays on the safe side
DIPS = 2  # dips per pair followed by moving rows (3 rows each)
SPREAD = (-0.25, 0.0, 0.25)  # moving rows per dip, in grid steps around it (central QP)
SPLIT_SPREAD = (-0.5, 0.0, 0.5)  # wider for split QPs: their iterates move more between linearisations
_TABLE_MAX = 512  # up to this many vehicles, constrained pairs are found in an (N, N) table
_OBSTACLE_NEAR = 1.0  # obstacle pairs closer than this many max(radius, eps) to the surface get rows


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
    raise InputError(f"a_max / v_max: polyhedral norm bounds are implemented for D <= 3, got D = {dim}")


class Rows:
    """Sample rows of the QP and the fixed sparse pattern they give.

    Separation rows are *static* (uniform samples, plus refinements) or *moving*:
    ``n_moving`` rows per constrained pair whose time follows the current iterate's
    lowest dips. A moving row changes values only, never the pattern, and puts a
    half-space exactly where the next violation would be.
    """

    def __init__(
        self,
        scp: Variables,
        grid: Grid,
        pairs: Array,
        spread: tuple[float, ...] = SPREAD,
        use_soc: bool = False,
        screen: Screen | None = None,
    ) -> None:
        self.scp = scp
        self.grid = grid
        self.use_soc = use_soc  # speed/acceleration bounds as exact cones instead of polytopes
        self.soc: SOCBlocks | None = None
        pr = scp.problem
        m = pr.n_samples
        self.samples = (np.arange(m) + 1.0) / (m + 1.0)
        self.s_range = (self.samples[0], self.samples[-1])  # rows stay off the fixed end points
        self.n_moving = DIPS * len(spread)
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
        geo = geometry(pr)
        self.inv_scale = geo.inv_scale  # (D,) or None: the separation norm
        self.metric = np.ones(pr.dim) if geo.inv_scale is None else geo.inv_scale  # S's diagonal
        self.n_obstacles = M = geo.n_obstacles
        self._omask, self._ocenter = geo.mask, geo.center
        self._oradius = np.tile(geo.radius, n)  # (N * M,): radius of each obstacle pair q = i M + k
        self.obs_pairs = np.empty(0, dtype=np.int64)  # constrained obstacle pairs, in the order they came
        self._obs_slot = np.full(n * M, -1, dtype=np.int64)  # their position in obs_pairs
        self._obs_moving = np.full((n * M, self.n_moving), 0.5)  # moving-row times of every obstacle pair
        self.obs_index = np.empty(0, dtype=np.int64)  # static obstacle rows: pair q and time
        self.obs_s = np.empty(0)
        self._chord = pr.final.p - pr.initial.p  # (N, D): each vehicle's chord
        if M and screen is not None:
            self.add_obstacle_pairs(screen)
            self.follow_obstacles(screen.obstacle_dips)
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

    @property
    def n_slacks(self) -> int:
        """Slack variables: one per constrained pair, then one per constrained obstacle pair."""
        return len(self.pairs) + len(self.obs_pairs)

    def add_obstacle_pairs(self, screen: Screen | Array) -> int:
        """Constrain the obstacle pairs (q = i M + k) that come near at a screened iterate, or those given.

        A new obstacle pair gets its slack, moving rows and static rows at the uniform samples (as
        regions do): relinearised every iteration, they keep an iterate that swung around the
        obstacle from swinging back through it.
        """
        if not self.n_obstacles:
            return 0
        if isinstance(screen, Screen):
            eps = self.scp.problem.eps
            q = np.flatnonzero(screen.obstacle_clear < _OBSTACLE_NEAR * np.maximum(self._oradius, eps))
        else:
            q = np.unique(np.asarray(screen, dtype=np.int64))
        q = q[self._obs_slot[q] < 0]
        if q.size:
            self._obs_slot[q] = len(self.obs_pairs) + np.arange(q.size)
            self.obs_pairs = np.concatenate([self.obs_pairs, q])
            self.obs_index = np.concatenate([self.obs_index, np.repeat(q, self.samples.size)])
            self.obs_s = np.concatenate([self.obs_s, np.tile(self.samples, q.size)])
        return int(q.size)

    def follow_obstacles(self, dips: Array) -> None:
        """Moving obstacle rows to the dips (N * M, DIPS) (normalised times) of every obstacle pair."""
        if self.n_obstacles:
            self._obs_moving = (np.asarray(dips)[:, :, None] + self.spread).reshape(-1, self.n_moving)

    def add(self, kind: str, index: Array, s: Array) -> int:
        """Add static rows (skipping times within 1e-9 of a row of the same owner)."""
        owner_attr, s_attr = {
            "sep": ("sep_pair", "sep_s"),
            "lim": ("lim_vehicle", "lim_s"),
            "reg": ("reg_index", "reg_s"),
            "obs": ("obs_index", "obs_s"),
        }[kind]
        grown = self.add_obstacle_pairs(index) if kind == "obs" else 0  # a static obstacle row needs its slack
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
        return int(keep.sum()) + grown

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

        # Obstacle rows, static then moving (values change every iteration), each with its pair's slack.
        n_obs = self._obstacle_pattern(r0, rows, cols, vals, lo, hi)
        r0 += n_obs

        # Slacks are nonnegative.
        n_slack = self.n_slacks
        rows.append(r0 + np.arange(n_slack))
        cols.append(n_z + np.arange(n_slack))
        vals.append(np.ones(n_slack))
        lo.append(np.zeros(n_slack))
        hi.append(np.full(n_slack, np.inf))
        r0 += n_slack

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
                veh_rows.append(
                    (
                        np.repeat(V, nu),
                        coef.reshape(L * nu, block),
                        np.full(L * nu, -np.inf),
                        (h * limit - base @ U.T).ravel(),
                    )
                )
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
            shrink = MARGIN * (upper - lower)  # rows keep this much inside the box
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
        self.const_vals = np.concatenate(vals[1 + (n_obs > 0) :])
        self._ones_const = np.concatenate([np.ones(R), self.const_vals])  # slack coefficients, constant rows
        if n_obs:  # the obstacle rows' values sit between the separation rows' and the constant ones
            self._ones_sep, self._obs_tail = np.ones(R), np.concatenate([np.ones(n_obs), self.const_vals])
        self.perm = np.lexsort((r, c))
        n_var = n_z + n_slack
        indptr = np.zeros(n_var + 1, dtype=np.int64)
        np.cumsum(np.bincount(c, minlength=n_var), out=indptr[1:])
        self.indices = r[self.perm].astype(np.int32)
        self.indptr = indptr
        self.shape = (r0, n_var)
        self._pattern: sp.csc_matrix | None = None  # A's pattern, validated once, for matrix()
        self.l = np.concatenate(lo)
        self.u = np.concatenate(hi)
        self.n_sep = R
        self.n_obstacle_rows = n_obs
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
        for limit, phi, base in (
            (pr.v_max, phi_v, scp.base_velocity(V, phi_v)),
            (pr.a_max, phi_a, scp.base_accel(V, phi_a)),
        ):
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
        G = sp.csc_matrix(
            (
                np.concatenate([v.ravel() for v in vals]),
                (np.concatenate([r.ravel() for r in rows]).astype(np.int64), np.concatenate([c.ravel() for c in cols])),
            ),
            shape=(r0, scp.n_z + self.n_slacks),
        )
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
        """Normals of the separation rows for separation vectors d (R, D), with the deterministic tie break at d = 0.

        Unit normals of d for the sphere; with an ellipsoid, ``S n̄`` with n̄ the unit normal of ``S d``
        (S = diag(1 / ellipsoid)), so that ``(S n̄)ᵀ (p_i - p_j) >= eps`` lies inside ``||S (p_i - p_j)|| >= eps``.
        """
        scp = self.scp
        inv = self.inv_scale
        if inv is not None:
            d = d * inv
        norm = np.sqrt((d * d).sum(axis=1))
        tiny = norm <= 1e-12 * scp.length_scale
        if not tiny.any():
            n = d / norm[:, None]
        else:
            n = np.divide(d, norm[:, None], out=np.zeros_like(d), where=~tiny[:, None])
            n[tiny] = scp.tie_direction(self.sep_I[tiny], self.sep_J[tiny])
        return n if inv is None else n * inv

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
        eps_qp = self.scp.problem.eps * (1.0 + MARGIN)
        psi, dbase, d, _ = self.separation(z, moving_s)
        n = self.normals(d)
        coef = (n[:, :, None] * psi[:, None, :]).ravel()  # (R, D, nz)
        l = self.l.copy()
        l[: len(d)] = eps_qp - (n * dbase).sum(axis=1)
        if not self.n_obstacle_rows:
            return np.concatenate([coef, -coef, self._ones_const])[self.perm], l
        _, ocoef, olo = self.obstacle_rows(z)
        l[len(d) : len(d) + len(olo)] = olo
        return np.concatenate([coef, -coef, self._ones_sep, ocoef.ravel(), self._obs_tail])[self.perm], l

    def _obstacle_pattern(
        self, r0: int, rows: list[Array], cols: list[Array], vals: list[Array], lo: list[Array], hi: list[Array]
    ) -> int:
        """Append the obstacle rows' pattern (from row r0) and precompute their static geometry; how many rows."""
        if not self.n_obstacles or not (self.obs_index.size or self.obs_pairs.size):
            return 0
        scp = self.scp
        M, nz = self.n_obstacles, scp.basis.n_free
        q = np.concatenate([self.obs_index, np.repeat(self.obs_pairs, self.n_moving)])
        self._obs_q, self._obs_veh, self._obs_k = q, q // M, q % M
        self._obs_built = (self.obs_index.size, self.obs_pairs.copy())  # what the pattern holds
        veh = self._obs_veh
        if self.obs_index.size:
            X = scp.basis.position_features(self.obs_s)
            self._obs_static = (X @ scp.psi_feat, (X[:, None, :] @ scp.base_feat[veh[: self.obs_index.size]])[:, 0, :])
        n_obs = len(q)
        block = self.scp.problem.dim * nz
        rr = r0 + np.arange(n_obs)
        rows += [np.repeat(rr, block), rr]
        cols += [scp.col[veh].reshape(n_obs, block).ravel(), scp.n_z + len(self.pairs) + self._obs_slot[q]]
        vals.append(np.zeros(n_obs * block + n_obs))
        lo.append(np.zeros(n_obs))
        hi.append(np.full(n_obs, np.inf))
        return n_obs

    def obstacle_rows(self, z: Array) -> tuple[Array, Array, Array]:
        """Obstacle rows linearised at iterate z (N, D, nz): vehicle (Q,), coefficients (Q, D nz), lower bounds (Q,).

        Row: ``n̄ᵀ (p_i(s) - c_k) >= r_k (1 + MARGIN)``, n̄ the unit vector from the center to the
        iterate's position in the obstacle's axes (across the chord while inside: see
        :func:`~frpqp.plan.geometry.obstacle_normals`).
        """
        scp = self.scp
        n_static, moving = self._obs_built
        veh, k = self._obs_veh, self._obs_k
        s_dyn = np.clip(self._obs_moving[moving].ravel(), *self.s_range)
        X = scp.basis.position_features(s_dyn)
        psi, base = X @ scp.psi_feat, (X[:, None, :] @ scp.base_feat[veh[n_static:]])[:, 0, :]
        if n_static:
            psi, base = np.concatenate([self._obs_static[0], psi]), np.concatenate([self._obs_static[1], base])
        mask = self._omask[k]
        rel = base - self._ocenter[k]  # the boundary-condition part of p_i(s) - c_k
        d = (rel + np.einsum("rk,rdk->rd", psi, z[veh])) * mask
        n = obstacle_normals(
            d, self._oradius[self._obs_q], self._chord[veh], scp.right[veh], mask, 1e-12 * scp.length_scale
        )
        coef = (n[:, :, None] * psi[:, None, :]).reshape(len(n), -1)
        return veh, coef, self._oradius[self._obs_q] * (1.0 + MARGIN) - (n * rel).sum(axis=1)

    def matrix(self, Ax: Array) -> sp.csc_matrix:
        """A as CSC with the fixed pattern (explicit zeros kept)."""
        if self._pattern is None:
            self._pattern = sp.csc_matrix((np.zeros(len(self.indices)), self.indices, self.indptr), shape=self.shape)
            self._pattern.indices.setflags(write=False)  # shared by every matrix made from it
            self._pattern.indptr.setflags(write=False)
        return csc_with_values(self._pattern, Ax)
