"""A flight that replans: legs flown by tracking vehicles, events on the way, certified replans at a rate.

:func:`simulate_inflight` flies a sequence of plans (the legs: certified solutions in absolute
coordinates, e.g. the reconfigurations of a formation sequence), holding each formation for
``hold`` seconds in between: the automaton's keeping and reconfiguration modes, logged as
switches. Every vehicle tracks its reference (:class:`~frpqp.hybrid.tracking.Tracker`: the
exact closed loop, wind, sensor noise). Events (:mod:`frpqp.hybrid.events`) happen on the way:
a keep-out zone appears, a vehicle leaves, a new formation is commanded, a vehicle is off plan.

The simulator replans at ``replan_hz`` from the tracked states (p and v as flown, a as
commanded) with :func:`frpqp.replan`, at once after an event, and at the start of every leg; a
replanned or fallback solution becomes the reference from that instant. Every replan is logged
(time, latency, status, certified minimum separation and clearance, cost), and so are the flown
minimum separation and clearance to the zones that have appeared. With ``replan=False`` the legs
are flown as planned, whatever happens (the comparison the benchmark makes).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..arrays import Array
from ..errors import FrpqpError, InputError
from ..obstacles import Obstacle
from ..plan.certificate import certify
from ..problem import Configuration
from ..solution import Solution
from ..trajectory import Trajectory
from .calibrate import calibrate
from .events import FlightEvent, FormationCommanded, OffPlan, VehicleLeaves, ZoneAppears, check_events
from .flightlog import InflightRun, ReplanRecord
from .replan import Pending, Replan
from .replan import replan as _replan
from .simulator import Event
from .tracking import Tracker, Wind, WindField, flown_separation, per_vehicle, sensor_noise

__all__ = ["ReplanRecord", "InflightRun", "simulate_inflight", "DEADLINE_SHARE"]


DEADLINE_SHARE = 0.5
"""A replan's default deadline, a share of the period (the rest is the loop's own): a policy, its cost
(fallbacks, held replans, flight duration) measured beside it by bench_replan.py (docs/replanning.md)."""


def simulate_inflight(
    plans: Trajectory | Sequence[Trajectory],
    events: Sequence[FlightEvent] = (),
    *,
    replan_hz: float = 10.0,
    replan: bool = True,
    replan_from: str = "measured",
    deadline: float | None = None,
    dt: float = 0.02,
    hold: float = 2.0,
    omega_n: ArrayLike = 10 * np.pi,
    eta: ArrayLike = 0.7,
    a_max: ArrayLike = np.inf,
    wind: Sequence[Wind] = (),
    noise: ArrayLike = 0.0,
    min_time: float | None = None,
    modes: Sequence[str] | None = None,
    seed: int | None = 0,
    **solve_keywords: Any,
) -> InflightRun:
    """Fly ``plans`` one after the other, replanning at ``replan_hz`` and after every event.

    Parameters
    ----------
    plans : Solution or sequence of Solution
        The legs, in absolute coordinates, each starting where the one before ends.
    events : sequence of ZoneAppears, VehicleLeaves, FormationCommanded, OffPlan
        What happens, at flight times. A formation commanded replaces the current leg's goal
        and ends the sequence there.
    replan_hz : float
        Replans per second during a leg (10 by default).
    replan : bool
        False: fly the legs as planned (events still happen; nothing answers them).
    replan_from : {"measured", "reference"}
        The state every replan starts from: the flown one (p and v as flown, a as commanded), or
        the reference's own while every vehicle is within the off-plan tolerance of it (the
        :class:`OffPlan` event's, 0.1 eps without one) and the flown one once a vehicle is not:
        the tracking loops absorb small errors, and the rest of the plan is kept. The replans then
        keep out of the zones grown by the tolerance.
    deadline : float, optional
        Seconds per replan (default half a period, :data:`DEADLINE_SHARE`; ``inf``: none); ten times
        as much for a replan while the group brakes. Once a fallback has brought the group to rest
        (certified at rest for good), a longer solve goes on over the next replans, one deadline each
        (``resumable`` of :func:`frpqp.replan`), until it ends, or an event or a deviation calls for a new replan.
    dt : float
        Simulation step (s).
    hold : float
        Time kept in each formation between legs and after the last (s).
    omega_n, eta, a_max, wind, noise
        The vehicles' loops and disturbances (see :class:`~frpqp.hybrid.tracking.Tracker`).
    min_time : float, optional
        Shortest time given to reach the goal after a fallback (default half the leg's duration).
    modes : sequence of str, optional
        Names of the legs' reconfiguration modes for the log (e.g. ``"reconf:line->diamond"``).
    seed : int or None
        Seed of the gusts and the noise.
    **solve_keywords
        ``backend``, ``tol``, ``max_iter``, ``method`` for the replans.

    Returns
    -------
    InflightRun
    """
    legs = [plans] if isinstance(plans, Trajectory) else list(plans)
    if not legs or not all(isinstance(p, Trajectory) for p in legs):
        raise InputError("plans: expected a frpqp Solution or a non-empty sequence of them")
    n, d = legs[0].n_vehicles, legs[0].dim
    if any((p.n_vehicles, p.dim) != (n, d) for p in legs):
        raise InputError(f"plans: expected legs of {n} vehicles in {d} axes each")
    if not replan_hz > 0:
        raise InputError(f"replan_hz: expected a positive rate, got {replan_hz!r}")
    if deadline is not None and not (isinstance(deadline, (int, float)) and deadline >= 0):
        raise InputError(f"deadline: expected seconds >= 0 (or inf), got {deadline!r}")
    if replan_from not in ("measured", "reference"):
        raise InputError(f"replan_from: expected 'measured' or 'reference', got {replan_from!r}")
    if modes is not None and len(modes) != len(legs):
        raise InputError(f"modes: expected {len(legs)} names (one per leg), got {len(modes)}")
    flight = _Flight(
        legs,
        check_events(events, n, d),
        replan,
        DEADLINE_SHARE / replan_hz if deadline is None else deadline,
        hold,
        min_time,
        list(modes) if modes is not None else [f"leg {k}" for k in range(len(legs))],
        solve_keywords,
        replan_from,
    )
    if replan and flight.deadline is not None:  # a flight computer calibrates before takeoff (outside any latency)
        for leg in {(p.n_vehicles, p.dim, p.problem.K): p for p in legs}.values():
            calibrate(leg)
    tracker = Tracker(n, dt, omega_n, eta, a_max)
    rng = np.random.default_rng(seed)
    winds = WindField(wind, 1, n, d, dt, rng)
    std = per_vehicle(noise, n, "noise")
    every = max(1, int(round(1.0 / (replan_hz * dt))))
    total = sum(p.T for p in legs) + hold * (len(legs) + 1)
    steps = int(np.ceil(4.0 * total / dt))  # fallbacks and new goals lengthen a flight; this bounds it
    p = legs[0].position(0.0)[None].copy()
    v = legs[0].velocity(0.0)[None].copy()
    rec_t, rec_des, rec_act = [], [], []
    try:
        for k in range(steps + 1):
            t = k * dt
            rp, rv, ra = flight.step(k, t, p[0], v[0], k % every == 0)
            rec_t.append(t)
            rec_des.append(np.where(flight.alive[:, None], rp, np.nan))
            rec_act.append(np.where(flight.alive[:, None], p[0], np.nan))
            if flight.done:
                break
            p, v = tracker.step(p, v, (rp[None], rv[None], ra[None]), winds(t), sensor_noise(std, p.shape, rng))
    finally:
        flight.close()
    actual = np.array(rec_act)
    desired = np.array(rec_des)
    sep, clear, inc = flown_separation(actual, flight.zones, rec_t, flight.ellipsoid)
    for time_in, who, k_zone in inc:
        flight.log.append(Event(time_in, 0, "incursion", f"vehicle {who} entered zone {k_zone}", vehicle=who))
    err = np.linalg.norm(actual - desired, axis=-1)
    return InflightRun(
        t=np.array(rec_t),
        desired=desired,
        actual=actual,
        separation=sep,
        clearance=clear,
        replans=flight.replans,
        log=sorted(flight.log, key=lambda e: e.time),
        zones=flight.zones,
        eps=legs[0].problem.eps,
        incursions=len(inc),
        tracking_error=float(np.nanmax(err)) if np.any(np.isfinite(err)) else 0.0,
    )


class _Flight:
    """The reference, the legs, the events and the replans between steps of :func:`simulate_inflight`."""

    def __init__(
        self,
        legs: list[Trajectory],
        events: tuple[FlightEvent, ...],
        replan: bool,
        deadline: float | None,
        hold: float,
        min_time: float | None,
        modes: list[str],
        solve_keywords: dict[str, Any],
        replan_from: str,
    ) -> None:
        self.legs, self.events, self.replan_on = legs, list(events), replan
        self.deadline = None if deadline == np.inf else deadline
        self.hold, self.min_time, self.modes, self.keywords = hold, min_time, modes, solve_keywords
        first = legs[0]
        n = first.n_vehicles
        self.ellipsoid = first.problem.ellipsoid
        self.alive = np.ones(n, dtype=bool)
        self.zones: list[tuple[float, Obstacle]] = []
        self.padded: dict[int, Obstacle] = {}  # zone index: the zone the replans keep out of
        self.from_reference = replan_from == "reference"
        self.tolerance = 0.1 * first.problem.eps if self.from_reference else np.inf
        self.replans: list[ReplanRecord] = []
        self.log: list[Event] = []
        self.leg = 0
        self.ref: Trajectory = first
        self.rows = np.arange(n)
        self.t0 = 0.0
        self.goal = first.problem.final
        self.end = first.T  # flight time by which the goal is due
        self.on_mission = True  # the reference goes to the goal by the due time
        self.flying = True  # in a leg (else holding a formation between legs)
        self.braking = False  # the reference is a fallback's brake and hold
        self.resume: tuple[Trajectory, float, Array] | None = None  # the plan a brake interrupted, its time, rows
        self.pending: Pending | None = None  # a held group's solve that goes on over its replans
        self.pending_zones = 0  # the zones known when it started
        self.given = np.inf  # the deadline of the replan being made (s; inf: none), for its record
        self.next_leg_at = np.inf
        self.done = False
        self.log.append(Event(0.0, 0, "switch", f"-> {modes[0]}", to_mode=modes[0]))

    # ---- the reference -----------------------------------------------------------------------
    def reference(self, t: float, n: int, p: Array) -> tuple[Array, Array, Array]:
        """(p, v, a) of every vehicle at t; vehicles not in the reference hold where they are."""
        rp, rv, ra = p.copy(), np.zeros_like(p), np.zeros_like(p)
        tau = min(t - self.t0, self.ref.T)
        p_ref, v_ref, a_ref = self.ref.state(tau)
        rp[self.rows] = p_ref
        if tau < self.ref.T:
            rv[self.rows], ra[self.rows] = v_ref, a_ref
        return rp, rv, ra

    def step(self, k: int, t: float, p: Array, v: Array, tick: bool) -> tuple[Array, Array, Array]:
        """Events, leg changes and replans at t; the reference the vehicles track next."""
        trigger = ""
        while self.events and self.events[0].time <= t + 1e-12:
            if self._apply(self.events.pop(0), t):
                trigger = "event"
        rp, rv, ra = self.reference(t, len(p), p)
        if self.flying and t - self.t0 >= self.ref.T and self.on_mission and t >= self.end - 1e-9:
            self._arrive(t)
        if not self.flying and t >= self.next_leg_at:
            if self.leg + 1 < len(self.legs):
                self._start_leg(t)
                trigger = "leg"
            else:
                self.done = True
        if self.replan_on and self.flying:
            off = bool(np.any((np.linalg.norm(p - rp, axis=-1) > self.tolerance)[self.rows] & self.alive[self.rows]))
            if not trigger and off:
                trigger = "off-plan"
            running = t - self.t0 < self.ref.T * (1.0 - 1e-6)  # (its very end is its goal: nothing to replan)
            # A brake and hold is certified for good: its rate replans wait until it has come to rest
            # (from a state still braking, a pair closing at eps often admits no plan but the brake).
            if not trigger and tick and (running or not self.on_mission) and not (self.braking and running):
                trigger = "rate"
            if trigger:
                measured = off or not self.from_reference
                self._replan(t, (p, v) if measured else (rp, rv), (rp, rv), ra, trigger)
                rp, rv, ra = self.reference(t, len(p), p)
        return rp, rv, ra

    # ---- events ------------------------------------------------------------------------------
    def _apply(self, e: FlightEvent, t: float) -> bool:
        """Apply an event; True when it calls for a replan."""
        self.log.append(Event(t, 0, "event", e.describe()))
        if isinstance(e, ZoneAppears):
            self.zones.append((t, e.obstacle))
            return True
        if isinstance(e, VehicleLeaves):
            self.alive[e.vehicle] = False
            return True
        if isinstance(e, OffPlan):
            self.tolerance = e.tolerance
            return False
        assert isinstance(e, FormationCommanded)
        if not self.replan_on:
            self.log.append(Event(t, 0, "event", "formation commanded: ignored (replanning off)"))
            return False
        left = self.end - t if self.flying else self.ref.T
        self.goal = Configuration(e.final)
        self.end = t + (e.T if e.T is not None else max(left, self._min_time()))
        self.on_mission = False
        self.legs = self.legs[: self.leg + 1]  # the sequence ends with the new formation
        if not self.flying:
            self.flying = True
            self.log.append(Event(t, 0, "switch", f"-> reconf to {e.name or 'new formation'}"))
        return True

    def _padded(self, k: int, p: Array) -> Obstacle:
        """Zone k as the replans keep out of it (fixed when first used, so that plans recognise it).

        From the reference, grown by the tolerance a vehicle may be off it, as far as no vehicle is inside.
        """
        if k not in self.padded:
            zone = self.zones[k][1]
            pad = 0.0
            if self.from_reference and np.isfinite(self.tolerance):
                room = float(np.min(zone.distance(p))) - zone.radius
                pad = float(np.clip(0.9 * room, 0.0, self.tolerance))
            self.padded[k] = replace(zone, radius=zone.radius + pad)
        return self.padded[k]

    def _deadline(self, held: bool = False) -> float | None:
        """Braking (certified at rest for good: nothing urgent), ten deadlines for a replan; held, one (_go_on)."""
        if self.deadline is None or not self.braking or held:
            return self.deadline
        return 10.0 * self.deadline

    def close(self) -> None:
        """Give up a solve still going on (the flight has ended)."""
        if self.pending is not None:
            self.pending.cancel()
            self.pending = None

    def _go_on(self, trigger: str, held: bool, keep: Array) -> Replan | None | bool:
        """The held group's solve that goes on, for one more period: its outcome, None while it goes on.

        False when there is none, or when it no longer applies (an event, a deviation, a vehicle
        gone, a new zone: it is given up and a new replan is made).
        """
        if self.pending is None:
            return False
        if not (held and trigger == "rate" and keep.size == self.rows.size and len(self.zones) == self.pending_zones):
            self.close()
            return False
        assert self.deadline is not None
        r = self.pending.resume(self.deadline)
        if r is not None:
            self.pending = None
        return r

    def _min_time(self) -> float:
        return self.min_time if self.min_time is not None else 0.5 * self.legs[self.leg].T

    # ---- legs --------------------------------------------------------------------------------
    def _arrive(self, t: float) -> None:
        self.flying = False
        self.next_leg_at = t + self.hold
        name = self.modes[self.leg]
        target = name.split("->")[-1] if "->" in name else "goal"
        self.log.append(Event(t, 0, "switch", f"{name} -> keep:{target}", from_mode=name, to_mode=f"keep:{target}"))

    def _start_leg(self, t: float) -> None:
        self.leg += 1
        leg = self.legs[self.leg]
        self.ref, self.rows, self.t0, self.braking = leg, np.arange(leg.n_vehicles), t, False
        self.goal, self.end, self.on_mission, self.flying = leg.problem.final, t + leg.T, True, True
        self.log.append(Event(t, 0, "switch", f"-> {self.modes[self.leg]}", to_mode=self.modes[self.leg]))

    # ---- replans -----------------------------------------------------------------------------
    def _record_held(self, t: float, latency: float, trigger: str, reason: str) -> None:
        """A held group's replan that keeps its brake and hold (certified for good)."""
        c = self.ref.certificate if isinstance(self.ref, Solution) else certify(self.ref)
        why, cost = "braking already: " + reason, float(self.ref.cost)
        rec = ReplanRecord(t, latency, "kept", trigger, c.min_separation, c.obstacle_clearance, cost, why, self.given)
        self.replans.append(rec)

    def _replan(self, t: float, flown: tuple[Array, Array], ref: tuple[Array, Array], a: Array, trigger: str) -> None:
        t_call = time.perf_counter()
        keep = np.flatnonzero(self.alive[self.rows])
        tau = min(t - self.t0, self.ref.T)
        held = self.braking and tau >= self.ref.T * (1.0 - 1e-9)
        given = self._deadline(held)  # (held: one deadline, a resumed solve's too)
        self.given = np.inf if given is None else given
        went_on = self._go_on(trigger, held, keep)
        if went_on is None:
            self._record_held(t, time.perf_counter() - t_call, trigger, "the held group's solve goes on")
            return
        if isinstance(went_on, Replan):  # (it started with every zone known to the brake)
            self._take(t, went_on, False, True, keep, trigger, tau)
            return
        got = self._attempt(t, flown, ref, a, trigger, keep, held, tau, t_call)
        if got is not None:
            r, on_reference, known = got
            self._take(t, r, on_reference, known, keep, trigger, tau)

    def _attempt(
        self,
        t: float,
        flown: tuple[Array, Array],
        ref: tuple[Array, Array],
        a: Array,
        trigger: str,
        keep: Array,
        held: bool,
        tau: float,
        t_call: float,
    ) -> tuple[Replan, bool, bool] | None:
        """A replan from the flown state, else the reference's, or None when both failed (logged).

        Returned with whether it started from the reference, and whether the plan flown now knows every zone.
        """
        ids = self.rows[keep]
        base, at = self.ref, tau
        if held and self.resume is not None:
            # Held after a brake: the plan the brake interrupted, from where it was, is the warm start
            # (its topology), not the brake's end (a rest that knows nothing of who passes whom).
            plan, tau_r, rows_r = self.resume
            if np.array_equal(rows_r, self.rows):
                base, at = plan, tau_r
        zones = [self._padded(k, flown[0][ids]) for k in range(len(self.zones))]
        new = [z for z in zones if not any(z == o for o in base.problem.obstacles)]
        # Unknown to the plan flown now (a brake knows the zone that made it; the plan it
        # interrupted, the warm start above, does not).
        known = all(any(z == o for o in self.ref.problem.obstacles) for z in zones)
        extra: dict[str, Any] = {}
        if not self.on_mission:
            extra = {"final": Configuration(*(np.asarray(x)[ids] for x in (self.goal.p, self.goal.v, self.goal.a)))}
            extra["T"] = max(self.end - t, self._min_time())
        why, deadline = "", self._deadline(held)
        # From the flown state; should that admit no plan (vehicles a hair closer than eps, inside a zone),
        # from the reference's, which the tracking loops are bringing the vehicles back to (in what is left).
        for p, v in (flown, ref) if flown[0] is not ref[0] else (ref,):
            try:
                state = Configuration(p[ids], v[ids], a[ids])
                left = None if deadline is None else max(0.0, deadline - (time.perf_counter() - t_call))
                r = _replan(
                    base,
                    at,
                    state,
                    obstacles=new,
                    deadline=left,
                    vehicles=keep,
                    resumable=held and self.deadline is not None and math.isfinite(self.deadline),
                    **extra,
                    **self.keywords,
                )
            except FrpqpError as exc:
                why += ("; from the reference: " if why else "") + str(exc)
                continue
            if why:  # the latency counts the attempt from the flown state too
                reason = f"{r.reason} (from the reference; the flown state: {why})"
                r = replace(r, reason=reason, solve_time=time.perf_counter() - t_call)
            return r, p is ref[0], known
        failed = time.perf_counter() - t_call
        self.replans.append(ReplanRecord(t, failed, "failed", trigger, np.nan, np.nan, np.nan, why, self.given))
        self.log.append(Event(t, 0, "replan", f"replan failed ({trigger}): {why}"))
        return None

    def _take(
        self, t: float, r: Replan, on_reference: bool, known: bool, keep: Array, trigger: str, tau: float
    ) -> None:
        """Log a replan and fly its solution from t (or keep the reference, when nothing changes)."""
        ids = self.rows[keep]
        if r.status == "fallback" and self.braking and known and keep.size == self.rows.size:
            # Already braking, certified for good with every zone known: a new brake would only move the stop.
            # A solve that goes on (held at rest) does so over the next replans.
            if r.pending is not None:
                self.pending, self.pending_zones = r.pending, len(self.zones)
            self._record_held(t, r.solve_time, trigger, r.reason)
            return
        if r.pending is not None:
            r.pending.cancel()
        c = r.solution.certificate
        rec = ReplanRecord(
            t, r.solve_time, r.status, trigger, c.min_separation, c.obstacle_clearance, r.cost, r.reason, self.given
        )
        self.replans.append(rec)
        if r.status != "kept" or trigger != "rate":
            self.log.append(Event(t, 0, "replan", f"{r.status} ({trigger}, {1e3 * r.solve_time:.1f} ms): {r.reason}"))
        if r.status == "kept" and on_reference and keep.size == self.rows.size:
            return  # the rest of the plan from its own state: the plan itself flies on (no shifts pile up)
        if r.status == "fallback" and not self.braking:
            self.resume = (self.ref, tau, self.rows)
        elif r.status != "fallback":
            self.resume = None
        self.ref, self.rows, self.t0 = r.solution, ids, t
        self.braking = r.status == "fallback"
        if r.status == "fallback":
            self.on_mission = False
        else:
            self.end = max(self.end, t + r.solution.T)
            self.on_mission = True
            self.goal = Configuration(
                *(np.where(self.alive[:, None], _full(x, ids, len(self.alive)), 0.0) for x in _ends(r.solution))
            )


def _ends(sol: Trajectory) -> tuple[Array, Array, Array]:
    f = sol.problem.final
    return f.p, f.v, f.a


def _full(x: Array, ids: Array, n: int) -> Array:
    out = np.zeros((n,) + np.shape(x)[1:])
    out[ids] = x
    return out
