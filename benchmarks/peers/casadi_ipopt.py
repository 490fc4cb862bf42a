"""Peer: the non-convex FRP problem handed directly to CasADi + IPOPT.

Decision variables: the shifted-Legendre input coefficients c of every (vehicle, axis)
in normalised time, frpqp's own basis (frpqp/basis.py), so the answer is a frpqp
Trajectory without conversion. The model:

- objective J = sum_i,d W_id sum_n c_idn^2 / (2n + 1)  (the paper's eq. (7));
- the four boundary conditions per (vehicle, axis) as equalities E c = r;
- separation ||p_i(t_m) - p_j(t_m)||^2 >= eps^2 at M interior sample times
  (the problem's sample count), for every pair, or, when pairs x samples would exceed
  ``max_rows``, for the pairs whose minimum-energy (straight-line) paths come within
  ``cull * eps`` (the peer's own modelling choice; the certificate checks all pairs);
- start: the minimum-energy solution, bent deterministically by 1e-3 eps to break symmetry.

IPOPT (exact Hessian, MUMPS) solves it to a local optimum; :func:`frpqp.certify` then checks
the answer over continuous time. A worse local optimum, or an answer whose separation dips
below eps between the samples, is a result, reported as such.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp

from frpqp import certify
from frpqp.basis import basis as get_basis
from frpqp.solution import Certificate
from frpqp.trajectory import Trajectory


@dataclass
class IpoptResult:
    """What the peer returns: coefficients, J, the frpqp certificate and IPOPT's own account."""

    trajectory: Trajectory
    cost: float
    certificate: Certificate
    iterations: int
    status: str
    backend: str = "casadi+ipopt"
    n_pairs: int = 0
    n_constraints: int = 0
    build_time: float = 0.0
    history: list[dict[str, Any]] = field(default_factory=list)


def _pairs(problem: Any, phi_p: np.ndarray, base: np.ndarray, c0: np.ndarray, max_rows: int, cull: float) -> np.ndarray:
    n = problem.n_vehicles
    iu, ju = np.triu_indices(n, 1)
    m = phi_p.shape[0]
    if len(iu) * m <= max_rows:
        return np.stack([iu, ju], axis=1)
    from scipy.spatial import cKDTree

    pos = base + np.einsum("mk,ndk->mnd", phi_p, c0)  # (M, N, D)
    near: set[tuple[int, int]] = set()
    for t in range(m):
        near |= cKDTree(pos[t]).query_pairs(cull * problem.eps)
    return np.array(sorted(near), dtype=np.int64).reshape(-1, 2)


def solve_ipopt(
    problem: Any,
    *,
    assign: bool = False,
    max_rows: int = 150_000,
    cull: float = 4.0,
    tol: float = 1e-8,
    max_iter: int = 3000,
    ipopt_options: dict[str, Any] | None = None,
) -> IpoptResult:
    """Model ``problem`` in CasADi, solve it with IPOPT, certify the answer with frpqp."""
    import time

    import casadi as ca

    if assign:
        from frpqp.plan.assignment import assign_goals

        problem, _ = assign_goals(problem)
    t_build = time.perf_counter()
    N, D, K, T = problem.n_vehicles, problem.dim, problem.K, problem.T
    b = get_basis(K, T)
    nk = K + 1
    ini, fin = problem.initial, problem.final
    r = b.boundary_data(ini.p, ini.v, ini.a, fin.p, fin.v, fin.a)  # (N, D, 4)
    c_min = np.einsum("kb,ndb->ndk", b.particular, r)  # minimum-energy coefficients
    rng = np.random.default_rng(0)
    z0 = 1e-3 * problem.eps * rng.standard_normal((N, D, b.n_free))
    c0 = c_min + z0 @ b.nullspace.T

    M = int(problem.n_samples)
    s = np.arange(1, M + 1) / (M + 1)
    phi_p, _, _ = b.input_matrices(s)  # (M, K+1)
    base = ini.p[None] + ini.v[None] * (T * s)[:, None, None]  # (M, N, D)
    pairs = _pairs(problem, phi_p, base, c_min, max_rows, cull)
    P = len(pairs)

    x = ca.SX.sym("c", N * D * nk)
    C = ca.reshape(x, nk, N * D)  # column (i D + d) = coefficients of vehicle i, axis d
    w = (problem.W.reshape(N * D, 1) * b.energy_diag[None, :]).ravel()  # matches x's order
    f = ca.dot(ca.DM(w), x * x)
    eq = ca.mtimes(ca.DM(b.boundary_matrix), C) - ca.DM(r.reshape(N * D, 4).T)
    g_list = [ca.vec(eq)]
    lbg = [np.zeros(4 * N * D)]
    ubg = [np.zeros(4 * N * D)]
    if P:
        pos = ca.DM(base.reshape(M, N * D)) + ca.mtimes(ca.DM(phi_p), C)  # (M, N D)
        rows = np.concatenate([pairs[:, 0:1] * D + np.arange(D), pairs[:, 1:2] * D + np.arange(D)], axis=0).ravel()
        cols = np.tile(np.arange(P * D), 2)
        vals = np.concatenate([np.ones(P * D), -np.ones(P * D)])
        S = sp.csc_matrix((vals, (rows, cols)), shape=(N * D, P * D))
        Q = sp.csc_matrix((np.ones(P * D), (np.arange(P * D), np.repeat(np.arange(P), D))), shape=(P * D, P))
        diff = ca.mtimes(pos, _dm(S))
        sep = ca.mtimes(diff * diff, _dm(Q))  # (M, P)
        g_list.append(ca.vec(sep))
        lbg.append(np.full(M * P, problem.eps**2))
        ubg.append(np.full(M * P, np.inf))
    g = ca.vertcat(*g_list)
    opts = {
        "print_time": False,
        "ipopt": {
            "print_level": 0,
            "sb": "yes",
            "tol": tol,
            "max_iter": max_iter,
            "constr_viol_tol": 1e-9,
            **(ipopt_options or {}),
        },
    }
    solver = ca.nlpsol("frp", "ipopt", {"x": x, "f": f, "g": g}, opts)
    x0 = np.concatenate([c0[i, d] for i in range(N) for d in range(D)])
    build = time.perf_counter() - t_build
    res = solver(x0=x0, lbg=np.concatenate(lbg), ubg=np.concatenate(ubg))
    stats = solver.stats()
    xs = np.asarray(res["x"]).ravel()
    coef = xs.reshape(N, D, nk)
    traj = Trajectory(problem, coef)
    cert = certify(traj)
    return IpoptResult(
        trajectory=traj,
        cost=float(traj.cost),
        certificate=cert,
        iterations=int(stats.get("iter_count", -1)),
        status=str(stats.get("return_status")),
        n_pairs=P,
        n_constraints=int(g.shape[0]),
        build_time=build,
    )


def _dm(A: sp.csc_matrix) -> Any:
    import casadi as ca

    A = A.tocsc()
    A.sort_indices()
    sparsity = ca.Sparsity(A.shape[0], A.shape[1], A.indptr.tolist(), A.indices.tolist())
    return ca.DM(sparsity, A.data.tolist())
