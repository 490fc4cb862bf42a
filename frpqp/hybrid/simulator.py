"""The hybrid system in flight: a ground station commands formations, the automaton switches, the group tracks.

:func:`simulate` flies a group through a sequence of commanded formations: the ground
station commands the next formation once the previous one has been kept long enough,
the hybrid automaton (:mod:`frpqp.hybrid.automaton`) switches on its guards,
synchronously or over a lossy, delayed channel, and every vehicle tracks its reference
(:mod:`frpqp.hybrid.tracking`). Every mode switch, held transition and invariant
violation is logged as an :class:`Event`. Vectorised over (runs, vehicles, axes); the
only Python loop is over time steps.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..arrays import Array
from ..errors import InputError
from ..poly import derivative, polyval
from .automaton import Channel, HybridAutomaton, async_step, sync_step
from .controller import ReferenceTable
from .tracking import Tracker, Wind, WindField, per_vehicle, sensor_noise

__all__ = ["Event", "HybridRun", "simulate"]

IntArray = NDArray[np.int64]


@dataclass(frozen=True)
class Event:
    """One entry of a simulation log.

    Attributes
    ----------
    time : float
        Seconds.
    run : int
        Run index.
    kind : str
        ``"command"``, ``"switch"`` (the group's mode changed), ``"vehicle-switch"``
        (one vehicle's own automaton switched, asynchronous runs), ``"held"`` (an
        enabled transition waits for a vehicle outside its ball),
        ``"invariant-violated"``, ``"invariant-restored"``, ``"completed"`` or ``"stopped"``.
    message : str
        For people.
    from_mode, to_mode : str
        For switches.
    vehicle : int
        The vehicle concerned, or -1.
    command : str
        Formation commanded when it happened ("" for none).
    distance, radius : tuple of float
        At a switch: every vehicle's distance to its reference, and its ball radius.
    """

    time: float
    run: int
    kind: str
    message: str
    from_mode: str = ""
    to_mode: str = ""
    vehicle: int = -1
    command: str = ""
    distance: tuple[float, ...] = ()
    radius: tuple[float, ...] = ()


@dataclass(frozen=True, eq=False)
class HybridRun:
    """Result of :func:`simulate`.

    Attributes
    ----------
    t : ndarray, shape (M,)
    desired, actual : ndarray, shape (M, R, N, D)
        Reference and true positions (absolute).
    vehicle_modes : ndarray of int, shape (M, R, N)
        Mode index of every vehicle at every step (see ``automaton.modes``).
    log : list of Event
    automaton : HybridAutomaton
    status : list of str
        Per run: ``"completed"``, ``"stopped"`` or ``"timeout"`` (t_max reached).
    """

    t: Array
    desired: Array
    actual: Array
    vehicle_modes: IntArray
    log: list[Event]
    automaton: HybridAutomaton
    status: list[str] = field(default_factory=list)

    def switches(self, run: int = 0) -> list[tuple[float, str, str]]:
        """Group mode switches of a run, as (time, from_mode, to_mode).

        Parameters
        ----------
        run : int, default 0
            Which run.
        """
        return [(e.time, e.from_mode, e.to_mode) for e in self.log if e.run == run and e.kind == "switch"]

    def modes(self, run: int = 0) -> list[str]:
        """Group modes visited by a run, in order.

        Parameters
        ----------
        run : int, default 0
            Which run.
        """
        sw = self.switches(run)
        first = self.automaton.modes[int(self.vehicle_modes[0, run, 0])]
        return [first] + [s[2] for s in sw]


def simulate(
    automaton: HybridAutomaton,
    table: ReferenceTable,
    *,
    initial: str,
    commands: Sequence[str],
    center: ArrayLike,
    dt: float = 0.02,
    omega_n: ArrayLike = 10 * np.pi,
    eta: ArrayLike = 0.7,
    a_max: ArrayLike = np.inf,
    wind: Sequence[Wind] = (),
    noise: ArrayLike = 0.0,
    communication: str = "sync",
    delay: tuple[float, float] = (0.04, 0.2),
    loss: float = 0.2,
    freshness: float = 0.5,
    margin: float = 0.2,
    hold: float = 5.0,
    timeout: float = 30.0,
    t_max: float | None = None,
    runs: int = 1,
    seed: int | None = 0,
) -> HybridRun:
    """Fly the group through a sequence of commanded formations.

    The ground station commands the next formation of ``commands`` once the group has
    kept the previous one for ``hold`` seconds; each command is an event of the
    automaton, which switches only when its guard holds. A run stops (with a logged
    reason) when an enabled transition has been held for ``timeout`` seconds.

    Parameters
    ----------
    automaton : HybridAutomaton
        Modes and guards.
    table : ReferenceTable
        Relative reference of every mode of ``automaton`` (same order).
    initial : str
        Formation kept at t = 0 (the vehicles start on its reference, at rest).
    commands : sequence of str
        Formations to take, in order; each must be adjacent to the one before (plan
        longer moves with :class:`frpqp.hybrid.graph.FormationGraph`).
    center : array_like, shape (D,) or (D, n)
        Group center: constant, or ascending polynomial coefficients in t.
    dt : float
        Step and set-point delivery period (s).
    omega_n, eta, a_max : float or array_like (N,)
        Loop gains and actuator limit per vehicle.
    wind : sequence of Wind
        Disturbances.
    noise : float or array_like (N,)
        Sensor noise standard deviation per vehicle (m and m/s).
    communication : {"sync", "async"}
        One group automaton, or one automaton per vehicle over a lossy delayed channel.
    delay : (float, float)
        Smallest and largest message delay (s), asynchronous only.
    loss : float
        Probability that one message is lost, asynchronous only.
    freshness : float
        Age (s) beyond which a peer's delta is not relied on, asynchronous only.
    margin : float
        Fraction by which a vehicle shrinks its ball before reporting delta to its
        peers, so that a message that arrives late still holds.
    hold : float
        Time (s) kept in each formation before the next command.
    timeout : float
        Time (s) an enabled but held transition may wait before the run stops.
    t_max : float, optional
        Hard stop (default: generous bound from the durations).
    runs : int
        Independent runs R (different noise and gusts, same seed sequence).
    seed : int or None
        Seed of ``np.random.default_rng``.

    Returns
    -------
    HybridRun
    """
    if communication not in ("sync", "async"):
        raise InputError(f"communication: expected 'sync' or 'async', got {communication!r}")
    if table.n_modes != len(automaton.modes):
        raise InputError(f"table: expected {len(automaton.modes)} modes (as the automaton), got {table.n_modes}")
    flight = _Flight(
        automaton,
        table,
        initial,
        commands,
        center,
        dt,
        runs,
        seed,
        communication,
        hold,
        timeout,
        delay,
        loss,
        freshness,
        margin,
    )
    tracker = Tracker(flight.n, dt, omega_n, eta, a_max)
    winds = WindField(wind, runs, flight.n, flight.d, dt, flight.rng)
    std = per_vehicle(noise, flight.n, "noise")
    if t_max is None:
        rest = automaton.n_formations
        t_max = float(np.sum(table.T[rest:] / table.tau[rest:]))
        t_max = (len(flight.plan) + 1) * (hold + timeout) + t_max + 10.0
    steps = int(np.ceil(t_max / dt))
    t_rec: Array = np.arange(steps + 1, dtype=float) * dt
    desired = np.empty((steps + 1, runs, flight.n, flight.d))
    actual = np.empty((steps + 1, runs, flight.n, flight.d))
    vmodes = np.empty((steps + 1, runs, flight.n), dtype=np.int64)
    p, v = flight.start()
    last = steps
    for k in range(steps + 1):
        t = float(t_rec[k])
        rp, rv, ra = flight.step(k, t, p)
        desired[k], actual[k], vmodes[k] = rp, p, flight.modes
        if not np.any(flight.active):
            last = k
            break
        if k == steps:
            break
        p, v = tracker.step(p, v, (rp, rv, ra), winds(t), sensor_noise(std, p.shape, flight.rng))
    m = last + 1
    return HybridRun(t_rec[:m], desired[:m], actual[:m], vmodes[:m], flight.log, automaton, flight.status)


class _Flight:
    """The state of a :func:`simulate` run between steps: modes, the ground station, the channels, the log."""

    def __init__(
        self,
        automaton: HybridAutomaton,
        table: ReferenceTable,
        initial: str,
        commands: Sequence[str],
        center: ArrayLike,
        dt: float,
        runs: int,
        seed: int | None,
        communication: str,
        hold: float,
        timeout: float,
        delay: tuple[float, float],
        loss: float,
        freshness: float,
        margin: float,
    ) -> None:
        self.automaton, self.table, self.dt = automaton, table, dt
        self.communication, self.hold, self.timeout, self.margin = communication, hold, timeout, margin
        self.n, self.d = int(table.coeffs.shape[1]), int(table.coeffs.shape[2])
        c = np.asarray(center, dtype=float)
        c = c[:, None] if c.ndim == 1 else c
        if c.shape[0] != self.d:
            raise InputError(f"center: expected shape ({self.d},) or ({self.d}, n), got {np.shape(center)}")
        self.c, self.c_vel = c, derivative(c)
        self.c_acc = derivative(self.c_vel)
        self.start_mode = automaton.formation_index(initial)
        self.plan = [automaton.formation_index(f) for f in commands]
        if not self.plan:
            raise InputError("commands: expected at least one formation to take")
        prev = self.start_mode
        for f in self.plan:
            if automaton.next_mode[prev, f] < 0:
                raise InputError(
                    f"commands: no reconfiguration {automaton.formations[prev]!r} -> {automaton.formations[f]!r}"
                )
            prev = f
        self.plan_arr = np.asarray(self.plan, dtype=np.int64)
        self.rng = np.random.default_rng(seed)
        self.runs = runs
        self.modes = np.full((runs, self.n), self.start_mode, dtype=np.int64)
        self.t0 = np.zeros((runs, self.n))
        self.ptr = np.zeros(runs, dtype=np.int64)  # next command of the plan
        self.arrived = np.zeros(runs)  # when the group reached its current keeping mode
        self.held_since = np.full(runs, np.nan)
        self.held_logged = np.zeros(runs, dtype=bool)
        self.patience = 0.0 if communication == "sync" else freshness
        self.active = np.ones(runs, dtype=bool)
        self.status = ["timeout"] * runs
        self.outside_prev = np.zeros((runs, self.n), dtype=bool)
        self.log: list[Event] = []
        self.issued = np.full(runs, -1, dtype=np.int64)
        if communication == "async":
            lo, hi = (int(round(x / dt)) for x in delay)
            self.cmd_ch = Channel(runs, 1, self.n, (lo, hi), loss, self.rng)
            self.peer_ch = Channel(runs, self.n, self.n, (lo, hi), loss, self.rng)
            self.fresh_steps = int(round(freshness / dt))

    def start(self) -> tuple[Array, Array]:
        """Positions and velocities at t = 0: on the initial formation's reference, at rest with the center."""
        rel, _, _ = self.table(self.modes, 0.0, self.t0, self.dt)
        return rel + polyval(self.c, 0.0), np.zeros_like(rel) + polyval(self.c_vel, 0.0)

    def center_at(self, t: float) -> tuple[Array, Array, Array]:
        """The group center's position, velocity and acceleration at t."""
        if self.c.shape[1] > 1:
            return polyval(self.c, t), polyval(self.c_vel, t), polyval(self.c_acc, t)
        return self.c[:, 0], np.zeros(self.d), np.zeros(self.d)

    def step(self, k: int, t: float, p: Array) -> tuple[Array, Array, Array]:
        """One step of the hybrid system at time t: the reference (p, v, a) the vehicles track next."""
        cp, cv, ca = self.center_at(t)
        rp, rv, ra = self.table(self.modes, t, self.t0, self.dt)
        rp = rp + cp
        dist = np.linalg.norm(p - rp, axis=-1)
        radius = self.automaton.radius[self.modes, np.arange(self.n)]
        outside = dist >= radius
        self._log_invariants(t, outside, dist, radius)
        in_keep, command = self._ground_station(t)
        old = self.modes.copy()
        switched, blocked = self._switch(k, t, command, dist)
        if np.any(switched):
            self.t0 = np.where(switched, t, self.t0)
            rp, rv, ra = self.table(self.modes, t, self.t0, self.dt)
            rp = rp + cp
            _log_switches(
                self.log, t, old, self.modes, switched, self.communication, self.automaton, self.issued, dist, radius
            )
        self._held(t, old, in_keep, command, blocked, outside)
        return rp, rv + cv, ra + ca

    def _log_invariants(self, t: float, outside: Array, dist: Array, radius: Array) -> None:
        names = self.automaton.modes
        for r, i in zip(*np.nonzero(outside != self.outside_prev), strict=True):
            if not self.active[r]:
                continue
            kind = "invariant-violated" if outside[r, i] else "invariant-restored"
            verb = "left" if outside[r, i] else "is back in"
            self.log.append(
                Event(
                    t,
                    int(r),
                    kind,
                    f"vehicle {i} {verb} its ball in {names[self.modes[r, i]]} "
                    f"(distance {dist[r, i]:.3g} m, radius {radius[r, i]:.3g} m)",
                    vehicle=int(i),
                )
            )
        self.outside_prev = outside

    def _ground_station(self, t: float) -> tuple[Array, Array]:
        """The next command of every run once its formation has been kept for ``hold``; (in a keeping mode, command)."""
        aut, plan = self.automaton, self.plan_arr
        group = np.where(np.all(self.modes == self.modes[:, :1], axis=1), self.modes[:, 0], -1)
        in_keep = (group >= 0) & (group < aut.n_formations)
        pending = self.active & (self.ptr < len(plan))
        target_now = plan[np.minimum(self.ptr, len(plan) - 1)]
        reach = pending & in_keep & (group == target_now)
        if np.any(reach):
            self.ptr = self.ptr + reach
            self.arrived = np.where(reach, t, self.arrived)
            pending = self.active & (self.ptr < len(plan))
            target_now = plan[np.minimum(self.ptr, len(plan) - 1)]
        done = self.active & ~pending & in_keep & (t - self.arrived >= self.hold)
        for r in np.nonzero(done)[0]:
            self.active[r] = False
            self.status[r] = "completed"
            self.log.append(Event(t, int(r), "completed", f"sequence completed in {aut.modes[group[r]]}"))
        command = np.where(pending & ~(in_keep & (t - self.arrived < self.hold)), target_now, -1)
        for r in np.nonzero((command >= 0) & (command != self.issued))[0]:
            self.log.append(
                Event(t, int(r), "command", f"goto {aut.formations[command[r]]}", command=aut.formations[command[r]])
            )
        self.issued = np.where(command >= 0, command, self.issued)
        return in_keep, command

    def _switch(self, k: int, t: float, command: Array, dist: Array) -> tuple[Array, Array]:
        """The automaton's transitions this step (synchronous or over the channels): (switched, blocked)."""
        aut, modes = self.automaton, self.modes
        finished = self.table.finished(modes, t, self.t0, self.dt)
        old = modes.copy()
        if self.communication == "sync":
            new_group, switched_g, blocked_g = sync_step(
                aut, modes[:, 0], command, aut.deltas(modes, dist), finished[:, 0]
            )
            switched = np.repeat(switched_g[:, None], self.n, axis=1)
            blocked = np.repeat(blocked_g[:, None], self.n, axis=1)
            modes = np.where(switched, new_group[:, None], modes)
        else:
            self.cmd_ch.send(k, command[:, None])
            self.cmd_ch.receive(k)
            cmd_local = self.cmd_ch.payload[:, 0, :]
            reported = aut.deltas(modes, dist, shrink=self.margin)
            self.peer_ch.send(k, modes * 2 + (reported >= 0))
            self.peer_ch.receive(k)
            heard = self.peer_ch.payload.transpose(0, 2, 1)  # [r, receiver, sender]
            stamp = self.peer_ch.stamp.transpose(0, 2, 1)
            peer_mode = np.where(heard >= 0, heard // 2, -1)
            peer_delta = np.where((heard >= 0) & (heard % 2 == 1), peer_mode, -1)
            fresh = (stamp >= 0) & (k - stamp <= self.fresh_steps)
            modes, switched, blocked = async_step(
                aut, modes, cmd_local, aut.deltas(modes, dist), peer_mode, peer_delta, fresh, finished.astype(bool)
            )
        switched &= self.active[:, None]
        self.modes = np.where(self.active[:, None], modes, old)
        return switched, blocked

    def _held(self, t: float, old: Array, in_keep: Array, command: Array, blocked: Array, outside: Array) -> None:
        """Log a held transition the first moment; stop the run once it has waited ``timeout``.

        Waiting: an enabled transition is held, or a command to leave a keeping mode is
        unanswered (asynchronous vehicles may never have received it).
        """
        names, active = self.automaton.modes, self.active
        unanswered = active & in_keep & (command >= 0) & (self.modes == old).all(axis=1)
        any_blocked = np.any(blocked & active[:, None], axis=1) | unanswered
        self.held_since = np.where(any_blocked, np.where(np.isnan(self.held_since), t, self.held_since), np.nan)
        self.held_logged &= any_blocked
        # Asynchronous vehicles routinely wait a message or two: only a longer wait is news.
        for r in np.nonzero(any_blocked & ~self.held_logged & (t - self.held_since >= self.patience))[0]:
            who = np.nonzero(outside[r])[0].tolist()
            why = f"vehicles {who} outside their balls" if who else "waiting for the peers' deltas"
            self.log.append(Event(t, int(r), "held", f"{names[old[r, 0]]} held: {why}"))
            self.held_logged[r] = True
        late = any_blocked & ~np.isnan(self.held_since) & (t - self.held_since > self.timeout)
        for r in np.nonzero(late)[0]:
            who = np.nonzero(outside[r])[0].tolist()
            why = (
                f"vehicles {who} outside their balls"
                if who
                else "no vehicle heard every peer's delta (messages lost or late)"
            )
            self.log.append(
                Event(
                    t,
                    int(r),
                    "stopped",
                    f"stopped in {names[self.modes[r, 0]]} after waiting {self.timeout:g} s: {why}",
                )
            )
            active[r] = False
            self.status[r] = "stopped"


def _log_switches(
    log: list[Event],
    t: float,
    old: IntArray,
    new: IntArray,
    switched: NDArray[np.bool_],
    communication: str,
    automaton: HybridAutomaton,
    issued: IntArray,
    dist: Array,
    radius: Array,
) -> None:
    names = automaton.modes
    for r in np.nonzero(np.any(switched, axis=1))[0]:
        cmd = automaton.formations[issued[r]] if issued[r] >= 0 else ""
        dd = tuple(float(x) for x in dist[r])
        rr = tuple(float(x) for x in radius[r])
        if communication == "async":
            for i in np.nonzero(switched[r])[0]:
                frm, to = names[old[r, i]], names[new[r, i]]
                log.append(
                    Event(t, int(r), "vehicle-switch", f"vehicle {i}: {frm} -> {to}", frm, to, int(i), cmd, dd, rr)
                )
        agreed_now = np.all(new[r] == new[r, 0])
        if agreed_now and (communication == "sync" or np.any(old[r] != new[r, 0])):
            # The group's mode changes when the last vehicle joins it (all of them at once when synchronous).
            came_from = old[r][old[r] != new[r, 0]]
            frm = names[int(came_from[0])] if came_from.size else names[old[r, 0]]
            log.append(
                Event(t, int(r), "switch", f"{frm} -> {names[new[r, 0]]}", frm, names[new[r, 0]], -1, cmd, dd, rr)
            )
