"""Replanning in flight: a certified plan from the measured state, kept, replanned or a certified brake.

:func:`replan` takes a plan being flown, the time t it has reached and the state the vehicles
are measured in, and returns a certified :class:`~frpqp.solution.Solution` that starts at that
state, with its time 0 at t:

1. **kept**: the rest of the plan (its polynomials shifted exactly in time,
   :meth:`~frpqp.trajectory.Trajectory.tail`), corrected to the measured state by the
   minimum-energy correction, still certifies with the obstacles known now;
2. **replanned**: otherwise a new solve, warm-started from that corrected rest of the plan
   (``warm_start`` of :func:`frpqp.solve_problem`), to the plan's goal or a new one; when it
   corrects the plan to a measured state, with a margin (:data:`MARGIN`, :func:`_tightened`) so
   that the next small deviations keep it certifying;
3. **fallback**: when the solve fails or the deadline comes first, a brake and hold: every vehicle
   comes to rest (the minimum-energy stop from its state, at the point that minimises the energy)
   within a braking time, certified like any solution. Its end configuration is at rest, so
   holding it afterwards keeps the separation and the clearance its certificate states at t = T.

When even the brake cannot be certified (vehicles too close to stop apart, or heading into a
zone too fast to stop outside it), :func:`replan` raises :class:`~frpqp.errors.InfeasibleError`
(kind ``"fallback"``): it never returns an uncertified plan.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..api import solve_problem
from ..arrays import Array
from ..basis import basis
from ..errors import InfeasibleError, InputError, SolverError
from ..obstacles import coerce_obstacles
from ..plan.certificate import certify
from ..poly import legendre_affine
from ..problem import Configuration, Problem, Region, _number
from ..solution import Certificate, Solution
from ..trajectory import Trajectory
from .brake import brake, certify_time, timed_certify
from .margin import loosened, tightened
from .sampled import sampled_breach as _sampled_breach

__all__ = ["Replan", "replan"]


_SOLVE_KEYWORDS = ("backend", "tol", "max_iter", "method")


_STALLED = 4  # QPs in a row that return the same iterate: the replan's solve is stuck (see _solve)


class _OutOfTime(Exception):
    """Raised from the solve's callback when the deadline does not leave time for another QP."""


class _Accepted(Exception):
    """Raised from the solve's callback when its first iterate certifies with the problem's own bounds."""

    def __init__(self, solution: Solution) -> None:
        super().__init__("accepted")
        self.solution = solution


class _Stalled(Exception):
    """Raised from the solve's callback when the iterate has stopped moving without certifying."""


@dataclass(frozen=True, eq=False)
class Replan:
    """The answer of :func:`replan`.

    Attributes
    ----------
    status : {"kept", "replanned", "fallback"}
        The rest of the plan still certifies; a new certified plan; a certified brake and hold.
    solution : Solution
        Certified, starting at the given state; its time 0 is the replan time ``t``. Kept or
        replanned: its T is the time left; a fallback: its T is the braking time, after which
        the vehicles hold at rest.
    solve_time : float
        Wall time of the whole replan (s).
    t : float
        The plan's time at which it was replanned.
    reason : str
        For people: why this status.
    vehicles : ndarray of int
        The plan's vehicles the solution flies (all, unless some left).
    """

    status: str
    solution: Solution
    solve_time: float
    t: float
    reason: str
    vehicles: Array

    @property
    def min_separation(self) -> float:
        """Certified minimum separation of the solution."""
        return float(self.solution.certificate.min_separation)

    @property
    def cost(self) -> float:
        """Input energy J of the solution."""
        return float(self.solution.cost)


def replan(
    plan: Trajectory,
    t: float,
    state: Configuration | ArrayLike | None = None,
    *,
    final: Configuration | ArrayLike | None = None,
    T: float | None = None,
    obstacles: Any = (),
    deadline: float | None = None,
    vehicles: Sequence[int] | ArrayLike | None = None,
    **solve_keywords: Any,
) -> Replan:
    """Replan a plan in flight from the state at its time t.

    Parameters
    ----------
    plan : Solution or Trajectory
        The plan being flown (its problem gives eps, K, W, the limits, regions, ellipsoid and obstacles).
    t : float
        The plan's time now (s), in [0, plan.T]; at plan.T, give ``T``.
    state : Configuration or array_like (N, D), optional
        The measured state (p, v, a) now; default the plan's own state at t. An array means rest.
    final : Configuration or array_like (N, D), optional
        A new goal (a new formation commanded); default the plan's.
    T : float, optional
        Time to reach it (s); default the time left, ``plan.T - t``.
    obstacles : sequence of frpqp.Sphere, frpqp.Cylinder or dict
        Zones known now, kept out of besides the plan's own.
    deadline : float, optional
        Seconds for the replan. The solve stops before a QP it has no time for; then the last
        iterate if it certifies, else the fallback. The fallback's own certification comes on
        top when the deadline leaves no room for it (``solve_time`` says what it took).
    vehicles : sequence of int, optional
        The plan's vehicles that go on (the others have left); ``state`` and ``final`` then give
        only their rows.
    **solve_keywords
        ``backend``, ``tol``, ``max_iter``, ``method`` of :func:`frpqp.solve`.

    Returns
    -------
    Replan

    Raises
    ------
    InputError, SeparationError
        Bad input, or a state no plan can start from (inside a zone, closer than eps).
    InfeasibleError
        Kind ``"fallback"``: neither a plan nor a brake and hold certifies from this state.
    """
    t_start = time.perf_counter()
    unknown = sorted(set(solve_keywords) - set(_SOLVE_KEYWORDS))
    if unknown:
        raise TypeError(f"replan() got unexpected keyword argument(s) {unknown}; it takes {list(_SOLVE_KEYWORDS)}")
    if not isinstance(plan, Trajectory):
        raise InputError(f"plan: expected a frpqp Solution or Trajectory, got {type(plan).__name__}")
    if deadline is not None:
        deadline = _number(deadline, "deadline")
        if deadline < 0:
            raise InputError(f"deadline: expected seconds >= 0, got {deadline:g}")
    t_end = None if deadline is None else t_start + deadline
    t = _number(t, "t")
    if not 0.0 <= t <= plan.T:
        raise InputError(f"t: expected a time of the plan, in [0, {plan.T:g}], got {t:g}")
    rows = _rows(vehicles, plan.n_vehicles)
    problem, warm, same, on_plan = _problem(plan, t, rows, state, final, T, obstacles)
    if same and on_plan:
        kept = _kept_on_plan(plan, warm, t, rows, t_start)
        if kept is not None:
            return kept

    # 1. The rest of the plan, corrected to the state: does it still certify? Samples that break a
    # bound answer "no" at once (a sampled breach is a breach); only a rest they keep is certified.
    # The same goal in another time (after a brake and hold): the rest retimed, checked alike.
    own_goal = plan.problem.final
    same_goal = same or problem.final == Configuration(*(_take(x, rows) for x in (own_goal.p, own_goal.v, own_goal.a)))
    breach = _sampled_breach(warm)
    cert = None
    if same_goal and breach is None:
        cert = timed_certify(warm)
        if cert.holds:
            sol = Solution(problem=problem, coef=warm.coef, certificate=cert, status="converged", backend="none")
            if same:
                return Replan(
                    "kept", sol, time.perf_counter() - t_start, t, "the rest of the plan still certifies", rows
                )
            return Replan("replanned", sol, time.perf_counter() - t_start, t, "the rest of the plan, retimed", rows)
        breach = (_broken(cert), bool(cert.obstacle_clearance < -0.5 * _radius(problem, cert.obstacle_index)))
    elif breach is None:
        breach = ("", False)
    why = "a new goal" if not same_goal else breach[0]

    # 2. A solve warm-started from it, stopped in time
    # for the fallback; with a margin when it corrects the plan to a measured state (no new zone, goal).
    t_cert = certify_time(problem)
    margin = same and len(problem.obstacles) == len(plan.problem.obstacles)
    new, why = _solve(problem, warm, breach[1], t_cert, t_end, why, solve_keywords, margin)
    if new is not None:
        return Replan("replanned", new, time.perf_counter() - t_start, t, why, rows)

    # 3. Brake and hold.
    stop = brake(problem, a_ref=_accel_scale(plan), solve=t_end is None)
    if stop is None:
        raise InfeasibleError(
            f"replan at t = {t:g} s: {why}, and no brake and hold certifies from this state either",
            kind="fallback",
        )
    return Replan("fallback", stop, time.perf_counter() - t_start, t, why + ": brake and hold", rows)


def _solve(
    problem: Problem,
    warm: Trajectory,
    deep: bool,
    t_cert: float,
    t_end: float | None,
    why: str,
    solve_keywords: dict[str, Any],
    margin: bool = False,
) -> tuple[Solution | None, str]:
    """The solve of a replan, warm-started, stopped in time for the fallback; (solution or None, why).

    ``deep``: the warm start runs deep into a zone (the cold start goes first). A solve whose
    iterate stops moving for :data:`_STALLED` QPs in a row (its slacks left as the penalty rises:
    no plan from this state, as a pair closing too fast to turn apart in time) is stopped too: the
    brake is the answer, at once rather than at the deadline.
    """
    init = problem.initial
    at_rest = not (np.any(init.v) or np.any(init.a))  # (held: the first brake, the rest itself, certifies)
    reserve = (1.0 if at_rest else 3.0) * t_cert  # the brake's certificates
    last: list[Any] = [None, time.perf_counter(), 0]

    def watch(iteration: int, traj: Trajectory) -> None:
        now = time.perf_counter()
        prev, step, last[0], last[1] = last[0], now - last[1], traj, now
        same_point = prev is not None and np.allclose(prev.coef, traj.coef, rtol=1e-9, atol=1e-12)
        last[2] = last[2] + 1 if same_point else 0
        if last[2] >= _STALLED:
            raise _Stalled
        if t_end is not None and now + step + reserve > t_end:
            raise _OutOfTime

    if t_end is not None and time.perf_counter() + reserve >= t_end:
        return None, why + "; no time to solve before the deadline"
    # With the margin (tightened), the first QP's iterate is the answer when it certifies with the
    # problem's own bounds (a real-time iteration, as the loop's own first one from a warm start).
    tight = tightened(problem) if margin else problem

    def accept(iteration: int, traj: Trajectory) -> None:
        watch(iteration, traj)
        if iteration == 1 and tight is not problem:
            cert = certify(Trajectory(problem, traj.coef))
            if cert.holds:
                raise _Accepted(
                    Solution(problem=problem, coef=traj.coef, certificate=cert, iterations=1, status="converged")
                )

    # A warm start deep in a new zone (a path through its center) makes its rows degenerate; the cold
    # solve's first point bends such paths around it. Either way the other follows.
    starts = (None, warm) if deep else (warm, None)
    try:
        try:
            try:
                sol = solve_problem(tight, warm_start=starts[0], callback=accept, **solve_keywords)
            except (InfeasibleError, SolverError):
                sol = solve_problem(tight, warm_start=starts[1], callback=watch, **solve_keywords)
        except _Accepted as done:
            sol = done.solution
        return loosened(sol, problem), why
    except _OutOfTime:
        iterate = None if last[0] is None else Trajectory(problem, last[0].coef)
        best = _certified(iterate, t_cert, t_end, reserve)
        if best is not None:
            return best, f"{why}; deadline: last iterate"
        return None, why + "; the deadline came before a certified plan"
    except _Stalled:
        return None, why + f"; the solve stalled ({_STALLED} QPs without a move) with no certified plan"
    except (InfeasibleError, SolverError) as exc:
        return None, why + f"; no plan certifies ({exc})"


def _rows(vehicles: Sequence[int] | ArrayLike | None, n: int) -> Array:
    if vehicles is None:
        return np.arange(n)
    rows = np.asarray(vehicles)
    if rows.ndim != 1 or rows.size == 0 or rows.dtype.kind not in "iu":
        raise InputError(f"vehicles: expected a non-empty sequence of vehicle indices, got {vehicles!r}")
    if np.unique(rows).size != rows.size or rows.min() < 0 or rows.max() >= n:
        raise InputError(f"vehicles: expected distinct indices in 0..{n - 1}, got {rows.tolist()}")
    return rows.astype(np.int64)


def _problem(
    plan: Trajectory,
    t: float,
    rows: Array,
    state: Configuration | ArrayLike | None,
    final: Configuration | ArrayLike | None,
    T: float | None,
    obstacles: Any,
) -> tuple[Problem, Trajectory, bool, bool]:
    """The replan's problem, the rest of the plan corrected to it, and two flags.

    Whether the goal and the time are the plan's; whether the state is the plan's own, with no new zone.
    """
    pr = plan.problem
    rest = pr.T - t
    ended = rest <= 1e-9 * pr.T
    if ended and T is None:
        raise InputError(f"T: the plan has ended at t = {t:g} s; give the time to the goal")
    if ended:
        own = Configuration(*(_take(x, rows) for x in (pr.final.p, pr.final.v, pr.final.a)))
        coef = np.zeros((rows.size, pr.dim, pr.K + 1))  # holding still
    else:
        # Trajectory.tail without its problem (one is built below): the state at t, the shifted input.
        own = Configuration(*(_take(f(t), rows) for f in (plan.position, plan.velocity, plan.acceleration)))
        coef = legendre_affine(plan.coef[rows], rest / pr.T, t / pr.T)
    state_cfg = own if state is None else Configuration.coerce(state, "state")
    goal = Configuration(*(_take(x, rows) for x in (pr.final.p, pr.final.v, pr.final.a)))
    final_cfg = goal if final is None else Configuration.coerce(final, "final")
    for name, cfg in (("state", state_cfg), ("final", final_cfg)):
        if cfg.p.shape != (rows.size, pr.dim):
            raise InputError(
                f"{name}: expected shape ({rows.size}, {pr.dim}) (the vehicles that go on), got {cfg.p.shape}"
            )
    T_new = rest if T is None else _number(T, "T")
    if not T_new > 0:
        raise InputError(f"T: expected a positive time to the goal, got {T_new:g}")
    index = {int(v): k for k, v in enumerate(rows)}
    regions = tuple(Region(index[r.vehicle], r.lower, r.upper) for r in pr.regions if r.vehicle in index)
    problem = replace(
        pr,
        initial=state_cfg,
        final=final_cfg,
        T=T_new,
        W=pr.W[rows],
        regions=regions,
        obstacles=pr.obstacles + coerce_obstacles(obstacles, pr.dim),
    )
    if not ended and T_new != rest:
        coef = coef * (rest / T_new) ** 2  # the same path in normalised time, over the new duration
    same = (final is None or final_cfg == goal) and (T is None or T_new == rest)
    on_plan = state_cfg == own and len(problem.obstacles) == len(pr.obstacles)
    return problem, Trajectory(problem, _corrected(problem, coef)), same, on_plan


def _kept_on_plan(plan: Trajectory, warm: Trajectory, t: float, rows: Array, t_start: float) -> Replan | None:
    """A "kept" replan with the plan's own certificate, when it carries over (see :func:`_inherited`)."""
    inherited = _inherited(plan, warm)
    if inherited is None:
        return None
    sol = Solution(problem=warm.problem, coef=warm.coef, certificate=inherited, status="converged", backend="none")
    return Replan("kept", sol, time.perf_counter() - t_start, t, "on plan, nothing new: the rest of the plan", rows)


def _inherited(plan: Trajectory, warm: Trajectory) -> Certificate | None:
    """The plan's own certificate for the rest of it, when the rest is the plan itself from its own state.

    The rest of a certified plan, from its own state, with no new zone, is the same polynomials over
    [t, T] of [0, T] (the shift is exact to rounding): every bound the plan's certificate states holds
    there too (its minimum separation and clearance are lower bounds of the rest's, its maxima upper
    bounds), for any subset of its vehicles. Only the boundary error is the rest's own.
    """
    cert = getattr(plan, "certificate", None)
    if not isinstance(cert, Certificate) or not cert.holds:
        return None
    pr = warm.problem
    scale = 1.0 + float(np.max(np.abs(pr.initial.p)))
    worst = 0.0
    for f, (a, b) in zip(
        (warm.position, warm.velocity, warm.acceleration),
        ((pr.initial.p, pr.final.p), (pr.initial.v, pr.final.v), (pr.initial.a, pr.final.a)),
        strict=True,
    ):
        ends = f(np.array([0.0, pr.T]))
        worst = max(worst, float(np.max(np.abs(ends[0] - a))), float(np.max(np.abs(ends[1] - b))))
    if worst / scale > 1e-9:
        return None
    return replace(cert, boundary_error=worst / scale)


def _radius(problem: Problem, index: int) -> float:
    return float(problem.obstacles[index].radius) if index >= 0 else 0.0


def _take(x: Array, rows: Array) -> Array:
    return np.asarray(x)[rows]


def _corrected(problem: Problem, coef: Array) -> Array:
    """``coef`` corrected to the problem's boundary conditions by the minimum-energy correction."""
    b = basis(problem.K, problem.T)
    init, fin = problem.initial, problem.final
    r = b.boundary_data(init.p, init.v, init.a, fin.p, fin.v, fin.a)
    z = (coef * b.energy_diag) @ b.nullspace
    return r @ b.particular.T + z @ b.nullspace.T


def _broken(cert: Any) -> str:
    if cert.obstacle_clearance < 0:
        return f"vehicle {cert.obstacle_vehicle} would enter zone {cert.obstacle_index} at +{cert.obstacle_time:.3g} s"
    if cert.min_separation < cert.eps:
        i, j = cert.pair
        return f"vehicles {i} and {j} would come {cert.min_separation:.3g} apart at +{cert.time:.3g} s"
    return "the rest of the plan does not certify from this state"


def _certified(traj: Trajectory | None, t_cert: float, t_end: float | None, reserve: float) -> Solution | None:
    """The solve's last iterate as a solution, if it certifies and there is time to check it."""
    if traj is None or t_end is None or time.perf_counter() + t_cert + reserve > t_end:
        return None
    cert = certify(traj)
    if not cert.holds:
        return None
    return Solution(problem=traj.problem, coef=traj.coef, certificate=cert, status="max_iter", backend="deadline")


def _accel_scale(plan: Trajectory) -> float:
    """A braking acceleration of the plan's own size: its largest acceleration, certified or sampled."""
    cert = getattr(plan, "certificate", None)
    if cert is not None and np.isfinite(cert.max_accel) and cert.max_accel > 0:
        return float(cert.max_accel)
    acc = plan.acceleration(np.linspace(0.0, plan.T, 33))
    return max(float(np.max(np.linalg.norm(acc, axis=-1))), 1e-6)
