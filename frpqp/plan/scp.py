"""Sequential convexification of the FRP problem: the iteration loop.

Variables are the free input coefficients ``z`` (N, D, K-3) left once the boundary
conditions are eliminated (:mod:`frpqp.plan.variables`), plus one slack per constrained
pair. At iterate z̄, each separation row (pair i, j at normalised time s) is the
half-space ``n̄^T (p_i(s) - p_j(s)) + slack_ij >= eps`` with ``n̄`` the unit vector of the
iterate's separation: it lies inside ``||p_i - p_j|| >= eps``, so once an iterate is
feasible at the rows every later one is, and the cost does not rise. Slacks carry an
exact L1 penalty raised while they stay positive. Most rows *move* with the iterate's
dips (:mod:`frpqp.plan.rows`).

The first linearisation point is the unconstrained optimum itself (returned without a QP
when it certifies), or, where vehicles nearly coincide there, that optimum bent to each
vehicle's right. Only pairs that come near get rows (:mod:`frpqp.plan.culling`), added
as the iteration finds them. Every candidate answer is certified in continuous time
(:mod:`frpqp.plan.certificate`); where the certificate still finds a violation, its worst
times become static rows (lazy constraint generation). Each QP is the central one
(:mod:`frpqp.plan.central`) or one small QP per vehicle (:mod:`frpqp.plan.split`).

Where the loop adds rows and moves them (an iterate's dips and broken bounds) is
:mod:`frpqp.plan.refine`; the perturbed first point is :mod:`frpqp.plan.start`.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from ..arrays import Array
from ..errors import FrpqpError, InfeasibleError, InputError, SolverError
from ..problem import Problem
from ..solution import Attempt, Certificate, Iteration, Solution
from ..trajectory import Trajectory
from .central import CentralStep
from .certificate import Checks, certify, check_all
from .clusters import clustered
from .consensus import ConsensusStep
from .culling import near_pairs_of
from .diagnosis import diagnose
from .geometry import scaled_series
from .incremental import Incremental
from .options import SCPOptions
from .policy import CENTRAL_MAX, CLUSTERS, Plan, attempts, backend_label
from .refine import follow_dips, refine, settle
from .rows import DIPS, Rows
from .screening import Grid, PairDistances, Screen
from .split import SplitStep
from .start import roundabout
from .step import STEPS, Examined, Step, register_step
from .variables import Variables

__all__ = ["SCPOptions", "run_scp", "CENTRAL_MAX"]

_SAMPLE_TOL = 1e-7  # relative: an iterate this close to the rows counts as feasible there
_NEAR = 0.5  # pairs closer than eps (1 + near) at an iterate get rows
_MAX_REJECT = 20  # rejected steps per solve at most (each one adds rows)
_START_MIN = 0.25  # below this many eps apart at z = 0, the first linearisation uses the perturbed start
_RISE = 0.01  # a certified rise up to this (relative), every row held, ends the iteration
_POLISH_SHARE = 0.6  # consensus polishes by this share of max_iter at the latest (its polish needs QPs of its own)
_PROOF = 1e-9  # relative (to eps, and to the coordinates' scale): the grid's rounding, with a wide margin
_STUCK = 5  # iterations at the largest penalty with slacks left before a step that cannot raise it gives up

register_step("central", lambda var, options: CentralStep(var, options.backend))
register_step("split", lambda var, options: SplitStep(var))
register_step("consensus", lambda var, options: ConsensusStep(var, polish_by=round(_POLISH_SHARE * options.max_iter)))


def run_scp(problem: Problem, options: SCPOptions | None = None, *, clusters: bool = True) -> Solution:
    """Solve ``problem`` by sequential convexification and certify the answer.

    The attempts of :func:`frpqp.plan.policy.attempts` run in order until one certifies; each
    is recorded on the solution (:attr:`~frpqp.solution.Solution.attempts`), and ``solve_time``
    counts them all.

    Parameters
    ----------
    problem : Problem
        The instance.
    options : SCPOptions, optional
        The solver options and hooks (default ``SCPOptions()``).
    clusters : bool, default True
        ``False`` leaves out the attempt that solves only the conflicting vehicles
        (:mod:`frpqp.plan.clusters`; its sub-problems are solved so).

    Returns
    -------
    Solution
        Certified (``solution.certificate.holds``).

    Raises
    ------
    InfeasibleError
        No certified iterate within ``max_iter``, slacks that never vanish, or limits
        that cannot hold; the error names the pair (or vehicle), the time and the
        violation left (and carries the attempts as ``attempts``).
    """
    options = options or SCPOptions()
    if options.method != "auto" and options.method not in STEPS:
        known = ", ".join(repr(m) for m in ("auto", *STEPS))
        raise InputError(f"method: expected one of {known}, got {options.method!r}")
    t0 = time.perf_counter()
    done: list[Attempt] = []
    verdict: FrpqpError | None = None
    failed = used = ""  # the last failure's kind, and the backend of its last QPs
    for plan in attempts(problem, options.method, options.backend, clusters):
        if done and (not plan.runs_after(failed) or plan.repeats(used)):
            continue
        ta = time.perf_counter()
        if plan.method == CLUSTERS:  # the conflicting vehicles only (None: not for this group)
            asked = replace(options, solver=replace(options.solver, backend=plan.backend))
            sol, exc = clustered(problem, asked, plan.reason, done, run_scp)
            if sol is not None:
                return replace(sol, solve_time=time.perf_counter() - t0, attempts=tuple(done))
            if exc is not None:
                failed, verdict = exc.kind if isinstance(exc, InfeasibleError) else "solver", verdict or exc
            continue
        loop = _Loop(problem, replace(options, solver=replace(options.solver, backend=plan.backend)), plan)
        try:
            sol = loop.run()
        except (InfeasibleError, SolverError) as exc:
            failed = exc.kind if isinstance(exc, InfeasibleError) else "solver"
            used = loop.step.name
            done.append(loop.attempt(ta, f"{failed}: {exc}"))
            if plan.verdict or verdict is None:
                verdict = exc
            continue
        done.append(loop.attempt(ta, "certified", sol.iterations))
        return replace(sol, solve_time=time.perf_counter() - t0, attempts=tuple(done))
    assert verdict is not None
    verdict.attempts = tuple(done)  # type: ignore[attr-defined]
    raise verdict


class _Loop:
    """One sequential-convexification solve with one step (an attempt of the policy)."""

    def __init__(self, problem: Problem, options: SCPOptions, plan: Plan) -> None:
        self.t_start = time.perf_counter()
        self.problem, self.options, self.plan = problem, options, plan
        self.var = var = Variables(problem)
        self.near = problem.eps * (1.0 + _NEAR)
        # A grid distance below this proves the separation broken whatever the rounding of the grid's positions.
        self.broken = problem.eps * (1.0 - _PROOF) - _PROOF * var.length_scale
        self.grid = Grid(problem, var.basis, var.c_part, 4 * (problem.n_samples + 1) + 1)
        self.incremental = Incremental(problem, self.grid, self.near)
        self.step: Step = STEPS[plan.method](var, options)
        self.rho = 10.0 * max(var.cost_const, 1e-12) / problem.eps * max(1.0, problem.n_samples / 4)
        self.rho_max = self.rho * 1e8
        self.history: list[Iteration] = []
        self.candidates: list[tuple[float, int, Array]] = []  # grid-feasible iterates, to certify if none was
        self.closest: tuple[float, Array] | None = None
        self.tried: set[int] = set()  # iterations of the candidates the endgame certified
        self.stuck = 0  # iterations with slacks left at the largest penalty
        self.start_near = self.near  # pairs this near the first linearisation point get rows
        self.perturbed = False  # the first linearisation point is the roundabout of a symmetric swap
        self.iterations = 0
        self.centralised = False  # a split attempt turned central (the roundabout of a symmetric swap)

    def attempt(self, t0: float, outcome: str, iterations: int | None = None) -> Attempt:
        """The record of this attempt, started at ``t0``."""
        asked = backend_label(self.plan.backend)
        used = self.step.name
        method = self.plan.method
        if self.centralised:
            method += " -> central (symmetric swap)"
        return Attempt(
            method=method,
            backend=asked if used in ("", asked) else f"{asked} -> {used}",
            reason=self.plan.reason,
            seconds=time.perf_counter() - t0,
            iterations=self.iterations if iterations is None else iterations,
            outcome=outcome[:300],
        )

    def screen_near(self, z: Array) -> tuple[Array, Screen]:
        """The pairs that may come near at iterate z (culled afresh), and the grid's screen of them."""
        cand = self.culled_pairs(z)
        return cand, self.grid.screen(z, cand, DIPS)

    def culled_pairs(self, z: Array) -> Array:
        """The pairs that may come near at iterate z, culled afresh (a small group's every pair)."""
        cand = self.incremental.every_pair
        if cand is None:
            cand = near_pairs_of(scaled_series(self.problem, self.var.series(z)), self.near)
        return cand

    def pairs_near(self, z: Array) -> Array:
        """The pairs the loop screens at iterate z: a small group's every pair, else the incremental cull's."""
        cand = self.incremental.every_pair
        if cand is None:
            cand = self.incremental.pairs_near(scaled_series(self.problem, self.var.series(z)))
        return cand

    def solution(self, z: Array, cert: Certificate, iterations: int, status: str) -> Solution:
        """The answer: a certified iterate."""
        return Solution(
            problem=self.problem,
            coef=self.var.coef(z),
            certificate=cert,
            iterations=iterations,
            history=self.history,
            status=status,
            solve_time=time.perf_counter() - self.t_start,
            backend=self.step.name,
        )

    def first_point(self) -> tuple[Array, Array, Screen, Solution | None]:
        """The first linearisation point, or the answer when the unconstrained optimum certifies.

        The unconstrained optimum z = 0, unless two vehicles come close to coinciding there
        (normals undefined); then the perturbed start breaks the tie.
        """
        var, eps = self.var, self.problem.eps
        if self.options.start is not None:
            # A warm start: its topology (who passes whom on which side) is kept, no roundabout.
            # Even a feasible one is iterated on: the QPs lower its cost and keep it feasible.
            z = var.project(self.options.start)
            cand, screen = self.screen_near(z)
            return z, cand, screen, None
        z = np.zeros(var.shape)
        cand, screen = self.screen_near(z)
        if screen.feasible:
            # The unconstrained optimum keeps every bound on the grid: if it certifies, it is the
            # global optimum, found without a QP (iterations 0, empty history).
            first = certify(Trajectory(self.problem, var.coef(z)))
            if first.holds:
                return z, cand, screen, self.solution(z, first, 0, "converged")
        # Symmetric: half the vehicles or more nearly coincide with another one at z = 0 (a swap
        # through a common point), not one chance encounter in a swarm.
        coincide = cand[screen.pair_min < _START_MIN * eps]
        symmetric = 2 * np.unique(coincide).size >= self.problem.n_vehicles
        # (A step without the roundabout, beyond the sizes that turn central on it: a large swarm's many
        # chance encounters are not a symmetric swap.)
        symmetric = symmetric and (getattr(self.step, "roundabout", True) or self.plan.centralise)
        bend = screen.obstacle_bend  # radii of the obstacles whose centers the paths nearly cross (or None)
        if screen.min_dist < _START_MIN * eps or bend is not None:
            # A roundabout (every vehicle bent to its right at mid-time); the start's nearest pairs get rows.
            z, cand, screen = roundabout(self.problem, var, self.grid, self.culled_pairs, symmetric, bend)
            self.start_near = max(self.near, (1.0 + _NEAR) * screen.min_dist)
            self.perturbed = symmetric
        return z, cand, screen, None

    def run(self) -> Solution:
        """Iterate until a certified iterate settles; the best certified one otherwise."""
        problem, options, var = self.problem, self.options, self.var
        eps = problem.eps
        z_lin, cand, screen, done = self.first_point()
        if done is not None:
            return done
        rows, moving = self._start_rows(cand, screen)
        step = self.step
        prev_cost = np.inf
        # A warm start (the rest of a plan being replanned, corrected to the state it is replanned
        # from) is near an optimum with the topology it keeps: the first QP from it repairs it (a
        # real-time iteration). That first iterate, every row held and feasible on the grid, is
        # certified and, if it holds, is the answer; otherwise the iteration goes on unchanged.
        warm = options.start is not None
        it = 0
        lin_feasible = screen.feasible  # the linearisation point keeps every bound on the grid
        rejected = 0
        for it in range(1, options.max_iter + 1):
            self.iterations = it
            z, slack = step.solve(rows, z_lin, moving, self.rho)
            cost = var.cost(z)
            # Converged: the cost changed by less than tol, or it rose by at most _RISE with every
            # row held (the linearisation point was infeasible: the answer is the first feasible one,
            # reached from just outside; the paper's reconfigurations end so). A larger rise, or one
            # with slacks left, is examined like a settled iterate (certified, rows where it still
            # breaks a bound) but never ends the iteration: such an iterate can certify far from any
            # optimum (measured on the corpus: returning it gave answers 2 to 20,000 times the
            # optimum on collinear reversals).
            change = prev_cost - cost
            tol = options.tol * max(abs(cost), 1e-300)
            held = slack <= _SAMPLE_TOL * eps
            rise = tol > 0 and -change > tol  # (a negative tol, as tests use, never settles)
            converged = abs(change) <= tol or (rise and held and -change <= _RISE * abs(cost))
            settled = converged or rise
            traj = Trajectory(problem, var.coef(z))
            # The hook first: one that ends the solve at this iterate (a replan accepting its first
            # one) spares its examination.
            if options.callback is not None:
                options.callback(it, traj)
            ex = self._examine(z, it, cost, settled, traj, rows, moving, cand, screen)
            cand, screen, moving = ex.pairs, ex.screen, ex.moving
            self.history.append(
                Iteration(
                    iteration=it,
                    cost=cost,
                    violation=ex.violation,
                    certified=ex.holds,
                    rows=rows.n_sep,
                    pairs=len(rows.pairs),
                    slack=slack,
                    rho=self.rho,
                )
            )
            first = self._warm_answer(z, traj, it, held, ex) if warm else None
            if first is not None:
                return first
            if ex.holds:
                assert ex.certificate is not None
                if converged or it == options.max_iter:
                    return self.solution(z, ex.certificate, it, "converged" if converged else "max_iter")
                self.candidates.append((cost, it, z))  # a certified rise: the iteration goes on from it
                z_lin, prev_cost, lin_feasible = z, cost, True
                continue
            # Converged in cost, every row held, yet a bound broken between them: a grid-feasible iterate
            # within tol of its cost is as good an answer by the stopping rule, if it certifies (the
            # rows' refinement otherwise took 5-8 more QPs at the same cost).
            near = self._near_candidate(cost + tol, it, converged, held)
            if near is not None:
                return near
            if self.closest is None or ex.violation < self.closest[0]:
                self.closest = (ex.violation, z)
            grow = rows.add_pairs(cand[screen.pair_min < self.near])  # pairs that came near
            grow += rows.add_obstacle_pairs(screen)
            # Step acceptance: a step from a grid-feasible point to an infeasible one is rejected; the
            # point is linearised again with rows for the pairs that came near and at the new
            # iterate's violating dips. The iterates then stay feasible and the cost does not rise
            # (symmetric swaps, collinear reversals; central steps only: measured on the swarm
            # protocol, rejecting split steps raised J/LB from 3 to 7-57 at N = 100).
            guard = lin_feasible and not screen.feasible and rejected < _MAX_REJECT and step.rejects_steps
            if slack > _SAMPLE_TOL * eps:
                if self._raise_penalty():
                    break
            elif ex.checks is not None:
                # Settled, yet a violation the moving rows do not reach: add static rows there.
                grow += refine(rows, problem, ex.checks, traj)
            elif (settled or guard or getattr(step, "settles_always", False)) and not screen.feasible:
                # (A step with settles_always: rows at the violating dips of every infeasible iterate.)
                grow += settle(rows, cand, screen, eps)
            if grow:
                n_old = len(moving)
                rows.build()
                step.reset(rows)
                fresh = np.full((len(rows.pairs) - n_old, rows.n_moving), 0.5)  # until their dips are seen
                moving = follow_dips(rows, cand, screen.dips, np.concatenate([moving, fresh]))
            if guard and grow > 0:
                rejected += 1
                continue
            z_lin = z
            prev_cost = cost
            lin_feasible = bool(screen.feasible)
        return self.fallback(it)

    def _start_rows(self, cand: Array, screen: Screen) -> tuple[Rows, Array]:
        """The first rows (the pairs near the first point) and their moving times; the step, settled."""
        problem, var = self.problem, self.var
        if self.plan.centralise and self.perturbed and not isinstance(self.step, CentralStep):
            # A symmetric swap: midpoint splits pull every vehicle towards the centre at once and
            # oscillate (100 split QPs, 5 s, on a 30-vehicle antipodal swap); the central QP over
            # the roundabout's few near pairs settles in 2 (0.1 s).
            self.step = CentralStep(var, self.options.backend)
            self.centralised = True
        step = self.step
        limits = problem.v_max is not None or problem.a_max is not None
        rows = Rows(
            var,
            self.grid,
            cand[screen.pair_min < self.start_near],
            spread=step.spread,
            use_soc=step.supports_soc and limits,
            screen=screen,
        )
        step.reset(rows)
        return rows, follow_dips(rows, cand, screen.dips, np.full((len(rows.pairs), rows.n_moving), 0.5))

    def _examine(
        self,
        z: Array,
        it: int,
        cost: float,
        settled: bool,
        traj: Trajectory,
        rows: Rows,
        moving: Array,
        cand: Array,
        screen: Screen,
    ) -> Examined:
        """Certify a candidate answer, screen an iterate that goes on; its rows follow its dips."""
        T, eps = self.problem.T, self.problem.eps
        holds: bool | None = None
        ch: Checks | None = None
        cert: Certificate | None = None
        violation = np.inf
        near: Array | None = None  # the pairs a candidate answer was screened for
        known: PairDistances | None = None  # and their grid distances
        if settled or it == self.options.max_iter:
            # A candidate answer, screened on the grid first: a grid distance short of eps by more
            # than its rounding proves that no certificate can hold (the exact minimum is no larger),
            # and the exact certificate, the dearer check, is then not computed (on the corpus, most
            # candidates that fail do so). Otherwise it is certified exactly; one that holds keeps the
            # previous screen (its rows do not follow this one), and needs only the grid's least
            # distance. Both cull pairs again only where vehicles moved far.
            near = self.pairs_near(z)
            known = self.grid.distances(z, near)
            if known.least < self.broken:
                holds = False
            else:
                cert = self.incremental.certify(traj)
                holds = cert.holds
        if not holds:
            cand = self.pairs_near(z) if near is None else near
            screen = self.grid.screen(z, cand, DIPS, known)  # (the distances of the check, if still current)
            moving = follow_dips(rows, cand, screen.dips, moving)
            rows.follow_obstacles(screen.obstacle_dips)
            self.step.observe(screen)
            violation = max(eps - screen.min_dist, screen.obstacle_excess)
            if screen.feasible:
                self.candidates.append((cost, it, z))
                if cert is not None:  # certified and failed: every pair's lowest dips, for rows
                    ch, cert = check_all(traj, n_local=DIPS)
                    sep = ch.separation
                    moving = follow_dips(rows, sep.index, np.clip(sep.local / T, *rows.s_range), moving)
                    rows.follow_obstacles(np.clip(ch.obstacle.local / T, *rows.s_range))
        if cert is not None and (holds or ch is not None):
            violation = max(eps - cert.min_separation, -cert.obstacle_clearance)
        return Examined(holds, cert, ch, cand, screen, moving, float(violation))

    def _warm_answer(self, z: Array, traj: Trajectory, it: int, held: bool, ex: Examined) -> Solution | None:
        """A warm start's first iterate, every row held and feasible on the grid, if it certifies; else None."""
        if it != 1 or not held or ex.holds is not None or not ex.screen.feasible:
            return None
        first = self.incremental.certify(traj)
        if not first.holds:
            return None
        violation = max(self.problem.eps - first.min_separation, -first.obstacle_clearance)
        self.history[-1] = replace(self.history[-1], certified=True, violation=float(violation))
        return self.solution(z, first, it, "converged")

    def _near_candidate(self, bound: float, it: int, converged: bool, held: bool) -> Solution | None:
        """The cheapest grid-feasible iterate costing at most ``bound``, if it certifies; else None.

        Only at a converged iterate with every row held; each iterate is tried once. Its history
        entry is marked certified: the answer is that iterate.
        """
        fresh = [c for c in self.candidates if c[0] <= bound and c[1] not in self.tried]
        if not (converged and held and fresh):
            return None
        _, at, z = min(fresh, key=lambda c: c[:2])
        self.tried.add(at)
        cert = self.incremental.certify(Trajectory(self.problem, self.var.coef(z)))
        if not cert.holds:
            return None
        violation = max(self.problem.eps - cert.min_separation, -cert.obstacle_clearance)
        self.history[at - 1] = replace(self.history[at - 1], certified=True, violation=float(violation))
        return self.solution(z, cert, it, "converged")

    def _raise_penalty(self) -> bool:
        """Raise the slack penalty while slacks stay positive; True when the iteration should end."""
        if self.rho < self.rho_max:
            f = self.step.penalty_factor
            self.rho = min(self.rho * f, self.rho_max) if self.step.penalty_capped else self.rho * f
            return False
        if self.step.penalty_capped:
            return False
        self.stuck += 1
        return self.stuck >= _STUCK

    def fallback(self, iterations: int) -> Solution:
        """No settled iterate certified: the cheapest grid-feasible one that certifies, else the diagnosis."""
        for _, _, z in sorted(self.candidates, key=lambda c: c[:2])[:20]:
            cert = certify(Trajectory(self.problem, self.var.coef(z)))
            if cert.holds:
                return self.solution(z, cert, iterations, "max_iter")
        raise diagnose(self.problem, self.var, self.closest, iterations)
