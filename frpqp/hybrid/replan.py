"""Replanning in flight: a certified plan from the measured state, kept, replanned or a certified brake.

:func:`replan` takes a plan being flown, the time t it has reached and the state the vehicles
are measured in, and returns a certified :class:`~frpqp.solution.Solution` that starts at that
state, with its time 0 at t:

1. **kept**: the rest of the plan (its polynomials shifted exactly in time, :mod:`~frpqp.hybrid.rest`;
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

With ``resumable``, a solve that the deadline stops is not given up: it pauses between two QPs
(:class:`~frpqp.hybrid.sliced.Sliced`) and the fallback carries it as :attr:`Replan.pending`;
:meth:`Pending.resume` goes on with it for another deadline (a group held at rest, whose state does
not change, spreads a long solve over several periods instead of paying it in one replan).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..api import solve_problem
from ..arrays import Array
from ..errors import InfeasibleError, InputError, SolverError
from ..plan.certificate import certify
from ..problem import Configuration, Problem, _number
from ..solution import Solution
from ..trajectory import Trajectory
from . import budget
from .brake import accel_scale as _accel_scale
from .brake import brake
from .budget import timed_certify
from .budget import timed_screen as _timed_screen
from .margin import loosened, tightened
from .rest import inherited, rest_problem, vehicle_rows
from .sliced import Sliced
from .stall import Stall

__all__ = ["Replan", "Pending", "replan"]


_SOLVE_KEYWORDS = ("backend", "tol", "max_iter", "method")
_STEPS = 3  # a paused solve expects its next QP to take as long as the longest of its last _STEPS


class _OutOfTime(Exception):
    """Raised from the solve's callback when the deadline does not leave time for another QP."""


class _Accepted(Exception):
    """Raised from the solve's callback when its first iterate certifies with the problem's own bounds."""

    def __init__(self, solution: Solution) -> None:
        super().__init__("accepted")
        self.solution = solution


class _Stalled(Exception):
    """Raised from the solve's callback when the solve cannot certify (:class:`~frpqp.hybrid.stall.Stall`: why)."""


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
    pending : Pending or None
        A fallback's solve that goes on (``resumable``): :meth:`Pending.resume` continues it.
    """

    status: str
    solution: Solution
    solve_time: float
    t: float
    reason: str
    vehicles: Array
    pending: Pending | None = None

    @property
    def min_separation(self) -> float:
        """Certified minimum separation of the solution."""
        return float(self.solution.certificate.min_separation)

    @property
    def cost(self) -> float:
        """Input energy J of the solution."""
        return float(self.solution.cost)


class Pending:
    """A replan's solve that the deadline paused (see ``resumable`` of :func:`replan`).

    Parameters
    ----------
    sliced : Sliced
        The paused solve; its outcome is ``(solution or None, why)``.
    fallback : Replan
        The replan's fallback (the brake and hold flown while the solve goes on).
    """

    def __init__(self, sliced: Sliced, fallback: Replan) -> None:
        self._sliced, self._fallback = sliced, fallback

    @property
    def done(self) -> bool:
        """The solve has ended (:meth:`resume` has given its outcome)."""
        return self._sliced.done

    def resume(self, deadline: float) -> Replan | None:
        """Go on with the solve for at most ``deadline`` seconds (a QP running then goes on in the worker).

        Returns None while it goes on; once it ends, a "replanned" :class:`Replan` with its certified
        solution (which starts at the state the replan was given), or the replan's fallback when it
        found no certified plan. ``solve_time`` is this call's time.

        Parameters
        ----------
        deadline : float
            Seconds for this part of the solve.
        """
        t0 = time.perf_counter()
        if not self._sliced.run_until(t0 + deadline - _handback()):
            return None
        fb = self._fallback
        new, why = self._sliced.outcome()
        took = time.perf_counter() - t0
        if new is None:
            return replace(fb, solve_time=took, reason=why + ": brake and hold", pending=None)
        return Replan("replanned", new, took, fb.t, why + " (resumed)", fb.vehicles)

    def cancel(self) -> None:
        """Give the solve up (its worker thread ends)."""
        self._sliced.cancel()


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
    resumable: bool = False,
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
        iterate if it certifies, else the fallback, whose own time (the last brake's of this size,
        measured) the solve leaves before the deadline; before the first brake of a size, the brake
        comes first and the solve has what is left. What runs longer than measured before (a QP, a
        brake) is what the replan can overrun by; ``solve_time`` says what it took.
    vehicles : sequence of int, optional
        The plan's vehicles that go on (the others have left); ``state`` and ``final`` then give
        only their rows.
    resumable : bool, default False
        With a deadline: a solve that it stops pauses instead of ending, and the fallback carries
        it (:attr:`Replan.pending`, to :meth:`Pending.resume`); the last iterate is then not tried.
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
    rows = vehicle_rows(vehicles, plan.n_vehicles)
    problem, warm, same, on_plan = rest_problem(plan, t, rows, state, final, T, obstacles)
    if same and on_plan:
        kept = _kept_on_plan(plan, warm, t, rows, t_start)
        if kept is not None:
            return kept

    # The fallback's time, left before the deadline by every part before it: measured or estimated
    # (frpqp.hybrid.budget); before any brake at all, the brake first. A part that does not fit: the fallback.
    took = None if t_end is None else budget.estimate("brake", problem)
    early = t_end is not None and took is None
    stop = brake(problem, a_ref=_accel_scale(plan)) if early else None
    reserve = budget.OVER * took if took is not None else 0.0

    def fits(kind: str) -> bool:
        expected = budget.OVER * (budget.estimate(kind, problem) or 0.0)
        return t_end is None or time.perf_counter() + expected + reserve <= t_end

    def fallback(why: str, sliced: Sliced | None = None) -> Replan:  # 3. (below) Brake and hold.
        got = stop if early else brake(problem, a_ref=_accel_scale(plan), solve=t_end is None)
        return _brake_and_hold(got, why, t, rows, t_start, sliced)

    # 1. The rest of the plan, corrected to the state: does it still certify? Samples that break a
    # bound answer "no" at once (a sampled breach is a breach); only a rest they keep is certified.
    # The same goal in another time (after a brake and hold): the rest retimed, checked alike.
    own = plan.problem.final
    same_goal = (
        same or final is None or problem.final == Configuration(*(np.asarray(x)[rows] for x in (own.p, own.v, own.a)))
    )
    checked = _check_rest(problem, warm, same_goal, fits)
    if isinstance(checked, str):
        return fallback(checked)
    if isinstance(checked, Solution):
        status = "kept" if same else "replanned"
        why = "the rest of the plan still certifies" if same else "the rest of the plan, retimed"
        return Replan(status, checked, time.perf_counter() - t_start, t, why, rows)
    breach = checked
    why = "a new goal" if not same_goal else breach[0]

    # 2. A solve warm-started from it, stopped in time for the fallback; with a margin when it
    # corrects the plan to a measured state (no new zone, goal).
    margin = same and len(problem.obstacles) == len(plan.problem.obstacles)
    if resumable and t_end is not None and not early and time.perf_counter() + reserve < t_end:
        stop, early, reserve = brake(problem, a_ref=_accel_scale(plan)), True, 0.0  # (then its first slice has it all)
    new, why, sliced = _attempt(problem, warm, breach[1], t_end, reserve, why, solve_keywords, margin, resumable)
    if new is not None:
        return Replan("replanned", new, time.perf_counter() - t_start, t, why, rows)

    return fallback(why, sliced)


def _check_rest(problem: Problem, warm: Trajectory, same_goal: bool, fits: Any) -> Solution | str | tuple[str, bool]:
    """The rest's checks before a solve, each if ``fits(kind)``: the rest certified, why no time, or the breach."""
    if not fits("screen"):
        return "no time to check the rest of the plan before the deadline"
    breach, pairs = _timed_screen(warm)
    if breach is not None or not same_goal:
        return breach or ("", False)
    if not fits("certify"):
        return "no time to certify the rest of the plan before the deadline"
    cert = timed_certify(warm, pairs)  # (the screen's culled pairs: the certificate's own culling)
    if cert.holds:
        return Solution(problem=problem, coef=warm.coef, certificate=cert, status="converged", backend="none")
    k = cert.obstacle_index  # deep: more than half a zone's radius into it
    return (_broken(cert), bool(k >= 0 and cert.obstacle_clearance < -0.5 * problem.obstacles[k].radius))


def _brake_and_hold(
    stop: Solution | None, why: str, t: float, rows: Array, t_start: float, sliced: Sliced | None
) -> Replan:
    """The fallback replan with its brake (carrying the solve that goes on, if any); InfeasibleError without one."""
    if stop is None:
        if sliced is not None:
            sliced.cancel()
        raise InfeasibleError(
            f"replan at t = {t:g} s: {why}, and no brake and hold certifies from this state either",
            kind="fallback",
        )
    fallback = Replan("fallback", stop, time.perf_counter() - t_start, t, why + ": brake and hold", rows)
    if sliced is not None:
        fallback = replace(fallback, pending=Pending(sliced, fallback))
    return fallback


def _attempt(
    problem: Problem,
    warm: Trajectory,
    deep: bool,
    t_end: float | None,
    reserve: float,
    why: str,
    solve_keywords: dict[str, Any],
    margin: bool,
    resumable: bool,
) -> tuple[Solution | None, str, Sliced | None]:
    """The replan's solve (:func:`_solve`): (solution or None, why, the paused solve when it goes on).

    ``reserve``: the fallback's time, left before ``t_end``. Resumable with a deadline that leaves
    room for it, the solve runs in slices (:class:`~frpqp.hybrid.sliced.Sliced`), its first one
    until the deadline less the reserve (0 when the fallback was made first, as :func:`replan` does)
    and :func:`_handback`.
    """
    room = t_end is not None and time.perf_counter() + reserve < t_end
    if not (resumable and room):
        new, why = _solve(problem, warm, deep, reserve, t_end, why, solve_keywords, margin)
        return new, why, None
    assert t_end is not None
    sliced = Sliced(lambda pause: _solve(problem, warm, deep, 0.0, None, why, solve_keywords, margin, pause))
    if sliced.run_until(t_end - reserve - _handback()):
        new, why = sliced.outcome()
        return new, why, None
    return None, why + "; the deadline came before a certified plan (the solve goes on)", sliced


def _solve(
    problem: Problem,
    warm: Trajectory,
    deep: bool,
    reserve: float,
    t_end: float | None,
    why: str,
    solve_keywords: dict[str, Any],
    margin: bool = False,
    pause: Any = None,
) -> tuple[Solution | None, str]:
    """The solve of a replan, warm-started, stopped in time for the fallback; (solution or None, why).

    ``reserve``: the fallback's time, left before the deadline. ``pause`` (a
    :class:`~frpqp.hybrid.sliced.Sliced` solve's): called after every QP with the time the next
    one needs, the fallback's included, instead of the deadline's check.

    ``deep``: the warm start runs deep into a zone (the cold start goes first). A solve whose
    iterate stops moving, or converges short of eps (:class:`~frpqp.hybrid.stall.Stall`; its slacks left
    as the penalty rises: no plan from this state, as a pair closing too fast to turn apart in time) is
    stopped too: the brake is the answer, at once rather than at the deadline.
    """
    watch = _Watch(problem, t_end, reserve, pause, cold=deep)
    if not watch.start():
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
        iterate = None if watch.iterate is None else Trajectory(problem, watch.iterate.coef)
        best = _certified(iterate, t_end, reserve)
        if best is not None:
            return best, f"{why}; deadline: last iterate"
        return None, why + "; the deadline came before a certified plan"
    except _Stalled as stalled:
        return None, why + f"; the solve stalled ({stalled}) with no certified plan"
    except (InfeasibleError, SolverError) as exc:
        return None, why + f"; no plan certifies ({exc})"


class _Watch:
    """The callback of a replan's solve: it ends a stalled solve, and stops one before a late QP.

    Late: the next QP would end past the deadline (``pause``: the solve pauses instead, see :func:`_solve`).
    """

    def __init__(self, problem: Problem, t_end: float | None, reserve: float, pause: Any, cold: bool = False) -> None:
        self.problem, self.kind = problem, "cold" if cold else "warm"
        self.t_end, self.reserve, self.pause = t_end, reserve, pause
        self.iterate: Trajectory | None = None
        self.time = time.perf_counter()  # of the last QP's end (or the solve's start)
        self.stall = Stall(problem)
        self.steps: list[float] = []  # the last QPs' times (s), after the first (which has the loop's setup)
        # the next QP's expected time (s); a first QP from the other kind of start before any of this kind
        first = budget.estimate(self.kind, problem) or budget.estimate("warm" if cold else "cold", problem)
        self.expected = budget.OVER * (first or 0.0)

    def start(self) -> bool:
        """Before the solve: False when its first QP would not end in time (a paused solve waits instead).

        The first QP (with the loop's setup) is expected to take as long as the last solve's of a problem of
        this size from a start of the same kind (:func:`~frpqp.hybrid.budget.estimate`, OVER times; a cold
        start's first point, bent around the others, costs more than a warm one's; before any of its kind, the
        other kind's); the fallback's time comes on top.
        """
        if self.pause is not None:  # a first QP (with the loop's setup) that would not fit waits for the next slice
            self.pause(self.expected)
            self.time = time.perf_counter()
            return True
        return self.t_end is None or time.perf_counter() + self.expected + self.reserve < self.t_end

    def __call__(self, iteration: int, traj: Trajectory) -> None:
        now = time.perf_counter()
        prev, step, self.iterate, self.time = self.iterate, now - self.time, traj, now
        if prev is None:
            budget.record(self.kind, self.problem, step)
        checks = self.stall.certified
        stalled = "" if prev is None else self.stall(prev, traj)
        if stalled:
            raise _Stalled(stalled)
        if self.stall.certified > checks:  # (a certificate of a converging iterate: after it, the deadline's check)
            now = time.perf_counter()
        if prev is not None:
            self.steps = [*self.steps[1 - _STEPS :], step]
        # The next QP: the longest of the last few (one that certifies costs a certificate more), OVER times.
        self.expected = budget.OVER * max(self.steps, default=step)
        if self.pause is not None:  # (a slice's end leaves the fallback's time already: _attempt)
            self.pause(self.expected)
            self.time = time.perf_counter()  # (a pause is not the next QP's time)
        elif self.t_end is not None and now + self.expected + self.reserve > self.t_end:
            raise _OutOfTime


def _handback() -> float:
    """Seconds a slice ends before its deadline: the switch interval (the caller's wait for the GIL) and 1 ms."""
    return sys.getswitchinterval() + 1e-3  # (1 ms: the hand-back after the slice, measured at N = 100, with room)


def _kept_on_plan(plan: Trajectory, warm: Trajectory, t: float, rows: Array, t_start: float) -> Replan | None:
    """A "kept" replan with the plan's own certificate, when it carries over (see :func:`inherited`)."""
    got = inherited(plan, warm)
    if got is None:
        return None
    sol = Solution(problem=warm.problem, coef=warm.coef, certificate=got, status="converged", backend="none")
    return Replan("kept", sol, time.perf_counter() - t_start, t, "on plan, nothing new: the rest of the plan", rows)


def _broken(cert: Any) -> str:
    if cert.obstacle_clearance < 0:
        return f"vehicle {cert.obstacle_vehicle} would enter zone {cert.obstacle_index} at +{cert.obstacle_time:.3g} s"
    if cert.min_separation < cert.eps:
        i, j = cert.pair
        return f"vehicles {i} and {j} would come {cert.min_separation:.3g} apart at +{cert.time:.3g} s"
    return "the rest of the plan does not certify from this state"


def _certified(traj: Trajectory | None, t_end: float | None, reserve: float) -> Solution | None:
    """The solve's last iterate as a solution, if it certifies and there is time to check it."""
    if traj is None or t_end is None:
        return None
    if time.perf_counter() + budget.OVER * (budget.estimate("certify", traj.problem) or 0.0) + reserve > t_end:
        return None
    cert = certify(traj)
    if not cert.holds:
        return None
    return Solution(problem=traj.problem, coef=traj.coef, certificate=cert, status="max_iter", backend="deadline")
