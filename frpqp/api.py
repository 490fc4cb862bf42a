"""The user's first contact: ``frpqp.solve(initial, final, T=30, eps=10)``."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import Any

from numpy.typing import ArrayLike

from .errors import InputError
from .numbers import flag as _flag
from .options import SolverOptions
from .plan.assignment import assign_goals
from .plan.certificate import certify as _certify
from .plan.scp import SCPOptions, run_scp
from .problem import Configuration, Problem, check_magnitudes
from .solution import Certificate, Solution
from .trajectory import Trajectory

__all__ = ["solve", "solve_problem", "certify"]


def solve_problem(
    problem: Problem,
    *,
    backend: str | tuple[str, ...] = SolverOptions.backend,
    tol: float = SolverOptions.tol,
    max_iter: int = SolverOptions.max_iter,
    assign: bool = False,
    method: str = SolverOptions.method,
    callback: Callable[[int, Any], object] | None = None,
    warm_start: Trajectory | None = None,
) -> Solution:
    """Solve a validated :class:`~frpqp.problem.Problem`; :func:`solve` builds one and calls this.

    Parameters
    ----------
    problem : Problem
        The instance (configurations, T, eps, K, weights, limits, regions, obstacles).
    backend : str or tuple of str, default "auto"
        QP backend, or a chain tried in turn (as in :func:`solve`).
    tol : float, default 1e-4
        Relative cost decrease, in (0, 1), below which a certified iterate stops the iteration.
    max_iter : int, default 100
        QPs at most.
    assign : bool, default False
        Reassign the goals first (the final slot of each vehicle is in ``sol.permutation``).
    method : {"auto", "central", "split", ...}, default "auto"
        The step of each iteration (as in :func:`solve`).
    callback : callable or None
        ``callback(iteration, trajectory)`` after every QP.
    warm_start : Trajectory or None
        Trajectories of the same N, D and K (e.g. the rest of a plan,
        :meth:`frpqp.trajectory.Trajectory.tail`) whose input, in normalised time and corrected to
        this problem's boundary conditions by the minimum-energy correction, is the first
        linearisation point instead of the unconstrained optimum (:func:`frpqp.replan` uses it).

    Returns
    -------
    Solution
        Certified over all of [0, T].

    Raises
    ------
    InputError
        A keyword out of range; :class:`InfeasibleError` and :class:`SolverError` as in :func:`solve`.
    """
    if not isinstance(problem, Problem):
        raise InputError(f"problem: expected a frpqp.Problem, got {type(problem).__name__}")
    solver = SolverOptions(backend=backend, tol=tol, max_iter=max_iter, method=method)
    assign = _flag(assign, "assign")
    check_magnitudes(problem)
    start = None
    if warm_start is not None:
        if not isinstance(warm_start, Trajectory):
            raise InputError(f"warm_start: expected a frpqp Trajectory or Solution, got {type(warm_start).__name__}")
        want = (problem.n_vehicles, problem.dim, problem.K + 1)
        if warm_start.coef.shape != want:
            raise InputError(
                f"warm_start: expected trajectories of shape (N, D, K+1) = {want} (as the problem), "
                f"got {warm_start.coef.shape}"
            )
        start = warm_start.coef
    options = SCPOptions(solver, callback=callback, start=start)
    if not assign:
        return run_scp(problem, options)
    assigned, perm = assign_goals(problem)
    sol = run_scp(assigned, options)
    return replace(sol, permutation=perm)


def solve(
    initial: Configuration | ArrayLike,
    final: Configuration | ArrayLike,
    T: float,
    eps: float,
    *,
    K: int = 4,
    W: Any = None,
    a_max: float | None = None,
    v_max: float | None = None,
    regions: Any = None,
    samples: int | None = None,
    ellipsoid: Any = None,
    obstacles: Any = None,
    backend: str | tuple[str, ...] = SolverOptions.backend,
    tol: float = SolverOptions.tol,
    max_iter: int = SolverOptions.max_iter,
    assign: bool = False,
    method: str = SolverOptions.method,
    callback: Callable[[int, Any], object] | None = None,
) -> Solution:
    """Plan certified minimum-energy trajectories from one group configuration to another.

    Parameters
    ----------
    initial, final : Configuration or array_like, shape (N, D)
        Configurations at t = 0 and t = T; a plain array means rest (zero velocity
        and acceleration) at those positions.
    T : float
        Duration (s).
    eps : float
        Minimum separation between every pair, for all t in [0, T] (m).
    K : int, default 4
        Order of the input (acceleration) polynomial, >= 4.
    W : None, float, array_like (N,) or (N, D)
        Diagonal input weights; default identity.
    a_max, v_max : float, optional
        Bounds on ||a_i(t)|| and ||v_i(t)|| for all t.
    regions : sequence of Region, dict or (vehicle, lower, upper), optional
        Axis-aligned boxes that vehicles must not leave, for all t.
    samples : int, optional
        Uniform sample times before lazy refinement (default ``max(16, 4 (K + 2))``).
    ellipsoid : sequence of D positive floats, optional
        Axis scales of the separation norm: ``||(p_i(t) - p_j(t)) / ellipsoid|| >= eps`` for all t
        (elementwise; e.g. ``(1, 1, 2)`` keeps vehicles twice as far apart vertically). ``None``: a sphere.
    obstacles : sequence of frpqp.Sphere, frpqp.Cylinder or dict, optional
        Keep-out zones: every vehicle stays at least ``radius`` from each (a sphere's center, a vertical
        cylinder's axis), for all t; certified exactly (``certificate.obstacle_clearance``).
    backend : str or tuple of str, default "auto"
        ``"auto"``, ``"osqp"``, ``"clarabel"``, ``"daqp"`` or any qpsolvers solver name; a tuple
        gives fallbacks, tried in order (``"auto"`` may stand in it). ``"auto"`` picks by the
        QP's size (see :func:`frpqp.qp.select.auto_backend`).
    tol : float, default 1e-4
        Relative cost decrease below which a certified iterate stops the iteration.
    max_iter : int, default 100
        QPs at most.
    assign : bool, default False
        Reassign the final slots first to minimise the sum of squared distances
        (:func:`frpqp.plan.assignment.optimal_assignment`: dense up to 1024 vehicles, a sparse
        candidate graph proven optimal by its dual beyond, coarse to fine between clouds of
        different shapes, within a stated gap); ``solution.permutation[i]`` is the
        slot of ``final`` that vehicle i goes to, and the solution's problem carries the
        permuted final configuration.
    method : {"auto", "central", "split", "consensus"}, default "auto"
        ``"central"``: one QP over all vehicles per iteration; ``"split"``: one small QP per
        vehicle; ``"consensus"``: the central QP by consensus ADMM across the separation rows
        (batched per-vehicle solves), then a split sweep that keeps every row; ``"auto"``:
        central for formation-size groups, consensus beyond (split where vehicles have limits,
        regions or obstacles), falling back to central if that iteration does not certify.
    callback : callable, optional
        ``callback(iteration, trajectory)`` after every QP, e.g. to drive a progress bar.

    Returns
    -------
    Solution
        With ``accel_coeffs``, ``pos_coeffs``, ``position(t)``, ``cost``, and a
        ``certificate`` that holds over continuous time.

    Raises
    ------
    InputError, ShapeError, SeparationError
        Bad input, named by argument.
    BackendError, BackendNotInstalledError
        Unknown or missing QP backend.
    InfeasibleError
        No certified solution; names the pair, the time and the violation left.

    Examples
    --------
    >>> import frpqp
    >>> sol = frpqp.solve([[0.0, 0.0], [20.0, 0.0]], [[20.0, 0.0], [0.0, 0.0]], T=30, eps=10)
    >>> bool(sol.certificate.holds)
    True
    """
    problem = Problem(  # Problem coerces arrays to configurations, its validation names each argument
        initial=initial,  # type: ignore[arg-type]
        final=final,  # type: ignore[arg-type]
        T=T,
        eps=eps,
        K=K,
        W=W,
        a_max=a_max,
        v_max=v_max,
        regions=regions,
        samples=samples,
        ellipsoid=ellipsoid,
        obstacles=obstacles,
    )
    return solve_problem(
        problem, backend=backend, tol=tol, max_iter=max_iter, assign=assign, method=method, callback=callback
    )


def certify(traj: Any) -> Certificate:
    """Certify trajectories (a solution, a library entry's trajectory, ...) over all of [0, T].

    A :class:`~frpqp.hybrid.controller.ScaledTrajectory` is certified as the motion it is (its
    ``as_trajectory()``: the stored problem flown in ``T / tau``, against the same limits).

    Every pair is covered: exactly where the swept boxes of :mod:`frpqp.plan.culling` cannot prove
    the pair farther apart than the minimum found, by those boxes elsewhere; small groups are
    checked pair by pair.

    Parameters
    ----------
    traj : Trajectory
        A :class:`~frpqp.Solution`, a library edge, or any :class:`~frpqp.trajectory.Trajectory`.

    Returns
    -------
    Certificate
        The exact extrema over [0, T] and whether every bound holds.
    """
    if not isinstance(traj, Trajectory):
        as_trajectory = getattr(traj, "as_trajectory", None)  # a scaled motion: its own problem and trajectory
        if not callable(as_trajectory):
            raise InputError(
                f"traj: expected a frpqp Trajectory, Solution or ScaledTrajectory, got {type(traj).__name__}"
            )
        traj = as_trajectory()
    return _certify(traj)
