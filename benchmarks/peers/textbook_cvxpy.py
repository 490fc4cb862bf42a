"""Peer: the textbook sampled SCP, written in CVXPY the way a careful user would write it.

This is the baseline a reader of an SCP tutorial would implement for the FRP problem
(issue 10): no continuous-time reasoning, no persistent solver, no slack machinery; only
the sampled half-spaces of DESIGN.md section 3, re-linearised at every iterate.

Model
-----
Decision variables: the monomial acceleration coefficients in *normalised* time
``s = t / T`` (better conditioned than powers of t, whose columns scale like ``T**k``),
one CVXPY variable ``X`` of shape (K+1, N*D), column ``i*D + d`` for vehicle i, axis d::

    a_id(t) = sum_k X[k, i*D + d] s**k,
    p_id(t) = p_id(0) + v_id(0) t + T**2 sum_k X[k, i*D + d] s**(k+2) / ((k+1)(k+2)).

- p(0), v(0) are the integration constants (fixed); a(0), a(T), v(T), p(T) are equality
  constraints (one vectorised constraint for a(0), one for the other three rows).
- Cost ``J = sum_i (1/T) int_0^T a_i(t)^T W_i a_i(t) dt = sum_c W_c int_0^1 a_c(s)^2 ds``,
  written as ``cp.sum_squares`` of the input at the K+1 Gauss-Legendre nodes of [0, 1]
  weighted by the square roots of the quadrature weights and of W: exact for the degree-2K
  integrand, and no Cholesky factor of the (Hilbert) Gram matrix is needed.
- Separation: for every pair (i, j) and each of M uniform sample times t_m (``linspace(0,
  T, M)``), ``n_ijm^T (p_i(t_m) - p_j(t_m)) >= eps`` with ``n_ijm`` the unit direction of
  ``p_i - p_j`` at the previous iterate, all pairs in one vectorised constraint (a constant
  pair-difference matrix, the directions, a constant block-sum matrix).  Where the previous
  iterate puts two vehicles on top of each other at a sample (0/0), the direction falls back
  to the pair's initial offset turned by 90 degrees in the first two axes (deterministic).
- Region boxes: ``lower <= p_r(t_m) <= upper`` at the same samples.

Iteration: the first iterate is the minimum-energy trajectory (the same QP without the
separation rows, region boxes kept); then re-linearise and re-solve until the iterate is
feasible at the samples (every sampled distance >= eps (1 - 1e-6)) and the relative cost
change ``|J_k - J_(k-1)| / J_(k-1)`` is below ``tol`` (1e-4), at most ``max_iter`` (50)
iterations.  The *change* (not the signed decrease) is tested because the first iterates
are infeasible and the cost rises until the samples are reached.

CVXPY use
---------
``parameters=True`` (the default) is what a careful CVXPY user writes for a loop that
re-solves a problem whose structure is fixed and whose data change: the directions are a
``cp.Parameter`` and the problem is built once per call, so CVXPY's DPP canonicalisation
is compiled on the first solve and later solves only substitute values (CVXPY's
documented way to re-solve fast; warm start is CVXPY's default).  This is the stronger,
fairer peer.  ``parameters=False`` rebuilds the ``cp.Problem`` at every iteration with the
directions as constants, as a first-draft tutorial loop does; the benchmark reports both.
The QP solver is whatever CVXPY picks for this QP when none is named (``solver=None``);
its name is recorded from ``problem.solver_stats``.  CVXPY 1.9.3 picks OSQP, with its own
OSQP defaults (eps_abs = eps_rel = 1e-5, max_iter 10000, polishing, warm start from the
cached solver when only parameter values change); ``solver="CLARABEL"`` goes through
CVXPY's conic path.  The user's view of the answer is CVXPY's: ``optimal_inaccurate`` (OSQP
at its iteration limit) is accepted as a solution, as ``X.value`` is set.

The answer is returned as monomial coefficients in t, ready for
:func:`frpqp.basis.from_paper`, and is *not* certified here: the benchmark hands it to
:func:`frpqp.certify`, which is where the sampled answer's dips between samples show.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

Array = np.ndarray


@dataclass
class TextbookResult:
    """What :func:`solve_textbook` returns.

    Attributes
    ----------
    accel_coeffs : ndarray, shape (N, D, K+1)
        ``a_i(t) = sum_k accel_coeffs[i, :, k] t**k`` (t in seconds, ascending powers).
    coeffs_s : ndarray, shape (N, D, K+1)
        The same input in normalised time: ``a_i(t) = sum_k coeffs_s[i, :, k] (t/T)**k``.
    cost : float
        J of the returned iterate (the peer's own quadratic form).
    iterations : int
        Separation QPs solved (the minimum-energy QP not counted; a failed one counted).
    time : float
        Wall-clock seconds of the whole call (model building, CVXPY compilation, solves).
    converged : bool
        The stopping rule was met (feasible at the samples, relative cost change < tol).
    status : str
        ``"converged"``, ``"max_iter"`` or ``"solver: <cvxpy status>"``.
    solver : str
        The QP solver CVXPY used.
    min_sampled_separation : float
        Smallest pairwise distance at the M samples of the returned iterate.
    M : int
        Number of samples.
    history : list of dict
        Per iteration: cost, min sampled separation, CVXPY's solve and compile times.
    """

    accel_coeffs: Array
    coeffs_s: Array
    cost: float
    iterations: int
    time: float
    converged: bool
    status: str
    solver: str
    min_sampled_separation: float
    M: int
    history: list[dict[str, Any]] = field(default_factory=list)


def _model_matrices(problem: Any, M: int) -> dict[str, Array]:
    """The constant matrices of the model (numpy only)."""
    K, T = int(problem.K), float(problem.T)
    n, d = problem.n_vehicles, problem.dim
    k = np.arange(K + 1)
    s = np.linspace(0.0, 1.0, M)
    t = s * T
    integ = (k + 1.0) * (k + 2.0)
    phi = T**2 * s[:, None] ** (k + 2) / integ  # (M, K+1): position from X
    p0 = problem.initial.p.reshape(-1)
    v0 = problem.initial.v.reshape(-1)
    offset = p0[None, :] + t[:, None] * v0[None, :]  # (M, N*D)
    # boundary rows at s = 1: a(T), v(T) - v0, p(T) - p0 - v0 T
    bmat = np.stack([np.ones(K + 1), T / (k + 1.0), T**2 / integ])
    rhs = np.stack(
        [
            problem.final.a.reshape(-1),
            problem.final.v.reshape(-1) - v0,
            problem.final.p.reshape(-1) - p0 - v0 * T,
        ]
    )
    # exact energy: Gauss-Legendre on [0, 1] with K+1 nodes (degree 2K+1)
    x, w = np.polynomial.legendre.leggauss(K + 1)
    xq, wq = 0.5 * (x + 1.0), 0.5 * w
    quad = np.sqrt(wq)[:, None] * xq[:, None] ** k  # (K+1, K+1)
    sqrt_w = np.sqrt(np.asarray(problem.W, dtype=float).reshape(-1))
    # pairs: difference matrix (N*D, P*D) and block sum (P*D, P)
    iu, ju = np.triu_indices(n, 1)
    n_pairs = iu.size
    dmat = np.zeros((n * d, n_pairs * d))
    cols = np.arange(n_pairs)[:, None] * d + np.arange(d)[None, :]
    dmat[iu[:, None] * d + np.arange(d), cols] = 1.0
    dmat[ju[:, None] * d + np.arange(d), cols] -= 1.0
    bsum = np.kron(np.eye(n_pairs), np.ones((d, 1)))
    return dict(
        phi=phi,
        offset=offset,
        bmat=bmat,
        rhs=rhs,
        a0=problem.initial.a.reshape(-1),
        quad=quad,
        sqrt_w=sqrt_w,
        dmat=dmat,
        bsum=bsum,
        iu=iu,
        ju=ju,
        t=t,
    )


def _directions(pos: Array, problem: Any, iu: Array, ju: Array) -> Array:
    """Unit directions p_i - p_j at the samples, (M, P*D); 0/0 replaced deterministically."""
    diff = pos[:, iu, :] - pos[:, ju, :]  # (M, P, D)
    norm = np.linalg.norm(diff, axis=-1, keepdims=True)
    tiny = norm[..., 0] <= 1e-9 * problem.eps
    if np.any(tiny):
        d0 = problem.initial.p[iu] - problem.initial.p[ju]  # (P, D)
        perp = d0.copy()
        perp[:, 0], perp[:, 1] = -d0[:, 1], d0[:, 0]
        perp /= np.linalg.norm(perp, axis=-1, keepdims=True)
        diff = np.where(tiny[..., None], perp[None], diff)
        norm = np.linalg.norm(diff, axis=-1, keepdims=True)
    return (diff / norm).reshape(pos.shape[0], -1)


def solve_textbook(
    problem: Any,
    M: int,
    *,
    tol: float = 1e-4,
    max_iter: int = 50,
    parameters: bool = True,
    solver: str | None = None,
    feas_tol: float = 1e-6,
    margin: float = 0.0,
) -> TextbookResult:
    """Solve an FRP problem with the textbook sampled SCP in CVXPY.

    Parameters
    ----------
    problem : frpqp.Problem
        The instance (boundary states, T, eps, K, W, regions; speed and acceleration limits
        are not modelled, the paper's reconfigurations have none).
    M : int
        Number of uniform sample times on [0, T], end points included.
    tol : float
        Relative cost change that stops the iteration (once feasible at the samples).
    max_iter : int
        Maximum number of separation QPs.
    parameters : bool
        Build the problem once with the directions as a ``cp.Parameter`` (DPP, compiled once)
        if True; rebuild the whole ``cp.Problem`` at every iteration if False.
    solver : str or None
        A CVXPY solver name; None lets CVXPY choose (the default a user gets).
    feas_tol : float
        Relative tolerance of the sampled feasibility test (solver accuracy).
    margin : float
        Metres added to eps in the sampled rows (and in the feasibility test); 0 is the
        textbook peer. The benchmark's certify-and-inflate variant raises it.

    Returns
    -------
    TextbookResult
    """
    import cvxpy as cp

    if problem.a_max is not None or problem.v_max is not None:
        raise NotImplementedError("the textbook peer models separation and regions only")
    t_start = time.perf_counter()
    K, T, eps = int(problem.K), float(problem.T), float(problem.eps) + float(margin)
    n, d = problem.n_vehicles, problem.dim
    mats = _model_matrices(problem, M)
    phi, offset = mats["phi"], mats["offset"]
    n_pairs = mats["iu"].size

    X = cp.Variable((K + 1, n * d), name="accel_coeffs_s")
    pos = offset + phi @ X  # (M, N*D) affine
    energy = cp.sum_squares(cp.multiply(mats["quad"] @ X, mats["sqrt_w"][None, :]))
    base: list[Any] = [X[0, :] == mats["a0"], mats["bmat"] @ X == mats["rhs"]]
    for r in problem.regions:
        cols = slice(r.vehicle * d, (r.vehicle + 1) * d)
        base += [pos[:, cols] >= r.lower[None, :], pos[:, cols] <= r.upper[None, :]]

    def sampled(xv: Array) -> Array:
        return (offset + phi @ xv).reshape(M, n, d)

    def separation(nbar: Any) -> Any:
        return cp.multiply(nbar, pos @ mats["dmat"]) @ mats["bsum"] >= eps

    history: list[dict[str, Any]] = []
    used = ""

    def run(prob: Any) -> tuple[Array | None, str]:
        nonlocal used
        prob.solve(solver=solver)
        used = prob.solver_stats.solver_name
        history.append(
            dict(
                status=prob.status,
                solve_time=prob.solver_stats.solve_time,
                compile_time=getattr(prob, "compilation_time", None),
            )
        )
        if prob.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) or X.value is None:
            return None, str(prob.status)
        return np.array(X.value), str(prob.status)

    def min_sep(xv: Array) -> float:
        p = sampled(xv)
        return float(np.min(np.linalg.norm(p[:, mats["iu"]] - p[:, mats["ju"]], axis=-1)))

    def cost_of(xv: Array) -> float:
        return float(np.sum((mats["sqrt_w"][None, :] * (mats["quad"] @ xv)) ** 2))

    xv, status = run(cp.Problem(cp.Minimize(energy), base))
    if xv is None:
        raise RuntimeError(f"textbook peer: the minimum-energy QP failed ({status})")
    cost, sep = cost_of(xv), min_sep(xv)
    history[-1].update(cost=cost, min_sampled_separation=sep)
    status, converged, qps = "max_iter", False, 0
    nbar_par = cp.Parameter((M, n_pairs * d), name="directions") if parameters else None
    prob_par = cp.Problem(cp.Minimize(energy), [*base, separation(nbar_par)]) if parameters else None
    while qps < max_iter:
        qps += 1
        nbar = _directions(sampled(xv), problem, mats["iu"], mats["ju"])
        if parameters:
            nbar_par.value = nbar
            prob = prob_par
        else:
            prob = cp.Problem(cp.Minimize(energy), [*base, separation(nbar)])
        x_new, st = run(prob)
        if x_new is None:
            status = f"solver: {st}"
            break
        cost_new, sep = cost_of(x_new), min_sep(x_new)
        history[-1].update(cost=cost_new, min_sampled_separation=sep)
        change = abs(cost - cost_new) / max(abs(cost), 1e-300)
        xv, cost = x_new, cost_new
        if sep >= eps * (1.0 - feas_tol) and change < tol:
            status, converged = "converged", True
            break
    coeffs_s = xv.T.reshape(n, d, K + 1)
    accel = coeffs_s / T ** np.arange(K + 1)
    return TextbookResult(
        accel_coeffs=accel,
        coeffs_s=coeffs_s,
        cost=cost,
        iterations=qps,
        time=time.perf_counter() - t_start,
        converged=converged,
        status=status,
        solver=used,
        min_sampled_separation=min_sep(xv),
        M=M,
        history=history,
    )
