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

from ..errors import InputError
from ..poly import derivative, polyval
from .automaton import Channel, HybridAutomaton, async_step, sync_step
from .controller import ReferenceTable
from .tracking import Tracker, Wind, WindField, per_vehicle, sensor_noise

__all__ = ["Event", "HybridRun", "simulate"]

Array = NDArray[np.float64]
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
        """Group mode switches of a run, as (time, from_mode, to_mode)."""
        return [(e.time, e.from_mode, e.to_mode) for e in self.log if e.run == run and e.kind == "switch"]

    def modes(self, run: int = 0) -> list[str]:
        """Group modes visited by a run, in order."""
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
        longer moves with :class:`frpqp.graph.FormationGraph`).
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
        raise InputError(f"table: expected {len(automaton.modes)} modes (as the automaton), "
                         f"got {table.n_modes}")
    n, d = int(table.coeffs.shape[1]), int(table.coeffs.shape[2])
    c = np.asarray(center, dtype=float)
    c = c[:, None] if c.ndim == 1 else c
    if c.shape[0] != d:
        raise InputError(f"center: expected shape ({d},) or ({d}, n), got {np.shape(center)}")
    start = automaton.formation_index(initial)
    plan = [automaton.formation_index(f) for f in commands]
    if not plan:
        raise InputError("commands: expected at least one formation to take")
    plan_arr = np.asarray(plan, dtype=np.int64)
    prev = start
    for f in plan:
        if automaton.next_mode[prev, f] < 0:
            raise InputError(
                f"commands: no reconfiguration {automaton.formations[prev]!r} -> {automaton.formations[f]!r}"
            )
        prev = f
    if t_max is None:
        t_max = float(np.sum(table.T[automaton.n_formations:] / table.tau[automaton.n_formations:]))
        t_max = (len(plan) + 1) * (hold + timeout) + t_max + 10.0
    steps = int(np.ceil(t_max / dt))
    rng = np.random.default_rng(seed)
    tracker = Tracker(n, dt, omega_n, eta, a_max)
    winds = WindField(wind, runs, n, d, dt, rng)
    std = per_vehicle(noise, n, "noise")
    names = automaton.modes
    veh = np.arange(n)

    modes = np.full((runs, n), start, dtype=np.int64)
    t0 = np.zeros((runs, n))
    rel, _, _ = table(modes, 0.0, t0, dt)
    p = rel + polyval(c, 0.0)
    v = np.zeros_like(p) + polyval(derivative(c), 0.0)
    ptr = np.zeros(runs, dtype=np.int64)  # next command of the plan
    arrived = np.zeros(runs)  # when the group reached its current keeping mode
    held_since = np.full(runs, np.nan)
    held_logged = np.zeros(runs, dtype=bool)
    patience = 0.0 if communication == "sync" else freshness
    active = np.ones(runs, dtype=bool)
    status = ["timeout"] * runs
    outside_prev = np.zeros((runs, n), dtype=bool)
    log: list[Event] = []
    issued = np.full(runs, -1, dtype=np.int64)

    if communication == "async":
        lo, hi = (int(round(x / dt)) for x in delay)
        cmd_ch = Channel(runs, 1, n, (lo, hi), loss, rng)
        peer_ch = Channel(runs, n, n, (lo, hi), loss, rng)
        fresh_steps = int(round(freshness / dt))

    t_rec: Array = np.arange(steps + 1, dtype=float) * dt
    c_vel = derivative(c)
    c_acc = derivative(c_vel)
    moving_center = c.shape[1] > 1
    cp, cv, ca = c[:, 0], np.zeros(d), np.zeros(d)
    desired = np.empty((steps + 1, runs, n, d))
    actual = np.empty((steps + 1, runs, n, d))
    vmodes = np.empty((steps + 1, runs, n), dtype=np.int64)
    last = steps
    for k in range(steps + 1):
        t = float(t_rec[k])
        if moving_center:
            cp, cv, ca = polyval(c, t), polyval(c_vel, t), polyval(c_acc, t)
        rp, rv, ra = table(modes, t, t0, dt)
        rp = rp + cp
        dist = np.linalg.norm(p - rp, axis=-1)
        radius = automaton.radius[modes, veh]
        outside = dist >= radius
        for r, i in zip(*np.nonzero(outside != outside_prev), strict=True):
            if not active[r]:
                continue
            kind = "invariant-violated" if outside[r, i] else "invariant-restored"
            verb = "left" if outside[r, i] else "is back in"
            log.append(Event(t, int(r), kind, f"vehicle {i} {verb} its ball in {names[modes[r, i]]} "
                             f"(distance {dist[r, i]:.3g} m, radius {radius[r, i]:.3g} m)", vehicle=int(i)))
        outside_prev = outside

        # Ground station: next command once the current formation has been kept for `hold`.
        group = np.where(np.all(modes == modes[:, :1], axis=1), modes[:, 0], -1)
        in_keep = (group >= 0) & (group < automaton.n_formations)
        pending = active & (ptr < len(plan))
        target_now = plan_arr[np.minimum(ptr, len(plan) - 1)]
        reach = pending & in_keep & (group == target_now)
        if np.any(reach):
            ptr = ptr + reach
            arrived = np.where(reach, t, arrived)
            pending = active & (ptr < len(plan))
            target_now = plan_arr[np.minimum(ptr, len(plan) - 1)]
        done = active & ~pending & in_keep & (t - arrived >= hold)
        for r in np.nonzero(done)[0]:
            active[r] = False
            status[r] = "completed"
            log.append(Event(t, int(r), "completed", f"sequence completed in {names[group[r]]}"))
        command = np.where(pending & ~(in_keep & (t - arrived < hold)), target_now, -1)
        for r in np.nonzero((command >= 0) & (command != issued))[0]:
            log.append(Event(t, int(r), "command", f"goto {automaton.formations[command[r]]}",
                             command=automaton.formations[command[r]]))
        issued = np.where(command >= 0, command, issued)

        finished = table.finished(modes, t, t0, dt)
        old = modes.copy()
        if communication == "sync":
            deltas = automaton.deltas(modes, dist)
            new_group, switched_g, blocked_g = sync_step(
                automaton, modes[:, 0], command, deltas, finished[:, 0]
            )
            switched = np.repeat(switched_g[:, None], n, axis=1)
            blocked = np.repeat(blocked_g[:, None], n, axis=1)
            modes = np.where(switched, new_group[:, None], modes)
        else:
            cmd_ch.send(k, command[:, None])
            cmd_ch.receive(k)
            cmd_local = cmd_ch.payload[:, 0, :]
            reported = automaton.deltas(modes, dist, shrink=margin)
            peer_ch.send(k, modes * 2 + (reported >= 0))
            peer_ch.receive(k)
            heard = peer_ch.payload.transpose(0, 2, 1)  # [r, receiver, sender]
            stamp = peer_ch.stamp.transpose(0, 2, 1)
            peer_mode = np.where(heard >= 0, heard // 2, -1)
            peer_delta = np.where((heard >= 0) & (heard % 2 == 1), peer_mode, -1)
            fresh = (stamp >= 0) & (k - stamp <= fresh_steps)
            own = automaton.deltas(modes, dist)
            modes, switched, blocked = async_step(
                automaton, modes, cmd_local, own, peer_mode, peer_delta, fresh, finished.astype(bool)
            )
        switched &= active[:, None]
        modes = np.where(active[:, None], modes, old)
        if np.any(switched):
            t0 = np.where(switched, t, t0)
            rp, rv, ra = table(modes, t, t0, dt)
            rp = rp + cp
            _log_switches(log, t, old, modes, switched, communication, automaton, issued, dist, radius)
        rv = rv + cv
        ra = ra + ca

        # Held transitions: log the first moment, stop the run after `timeout`.
        # Waiting: an enabled transition is held, or a command to leave a keeping mode is unanswered
        # (asynchronous vehicles may never have received it).
        unanswered = active & in_keep & (command >= 0) & (modes == old).all(axis=1)
        any_blocked = np.any(blocked & active[:, None], axis=1) | unanswered
        held_since = np.where(any_blocked, np.where(np.isnan(held_since), t, held_since), np.nan)
        held_logged &= any_blocked
        # Asynchronous vehicles routinely wait a message or two: only a longer wait is news.
        for r in np.nonzero(any_blocked & ~held_logged & (t - held_since >= patience))[0]:
            who = np.nonzero(outside[r])[0].tolist()
            why = f"vehicles {who} outside their balls" if who else "waiting for the peers' deltas"
            log.append(Event(t, int(r), "held", f"{names[old[r, 0]]} held: {why}"))
            held_logged[r] = True
        for r in np.nonzero(any_blocked & ~np.isnan(held_since) & (t - held_since > timeout))[0]:
            who = np.nonzero(outside[r])[0].tolist()
            why = (f"vehicles {who} outside their balls" if who
                   else "no vehicle heard every peer's delta (messages lost or late)")
            log.append(Event(t, int(r), "stopped", f"stopped in {names[modes[r, 0]]} after waiting "
                             f"{timeout:g} s: {why}"))
            active[r] = False
            status[r] = "stopped"

        desired[k] = rp
        actual[k] = p
        vmodes[k] = modes
        if not np.any(active):
            last = k
            break
        if k == steps:
            break
        p, v = tracker.step(p, v, (rp, rv, ra), winds(t), sensor_noise(std, p.shape, rng))
    m = last + 1
    return HybridRun(t_rec[:m], desired[:m], actual[:m], vmodes[:m], log, automaton, status)


def _log_switches(
    log: list[Event], t: float, old: IntArray, new: IntArray, switched: NDArray[np.bool_], communication: str,
    automaton: HybridAutomaton, issued: IntArray, dist: Array, radius: Array,
) -> None:
    names = automaton.modes
    for r in np.nonzero(np.any(switched, axis=1))[0]:
        cmd = automaton.formations[issued[r]] if issued[r] >= 0 else ""
        dd = tuple(float(x) for x in dist[r])
        rr = tuple(float(x) for x in radius[r])
        if communication == "async":
            for i in np.nonzero(switched[r])[0]:
                frm, to = names[old[r, i]], names[new[r, i]]
                log.append(Event(t, int(r), "vehicle-switch", f"vehicle {i}: {frm} -> {to}",
                                 frm, to, int(i), cmd, dd, rr))
        agreed_now = np.all(new[r] == new[r, 0])
        if agreed_now and (communication == "sync" or np.any(old[r] != new[r, 0])):
            # The group's mode changes when the last vehicle joins it (all of them at once when synchronous).
            came_from = old[r][old[r] != new[r, 0]]
            frm = names[int(came_from[0])] if came_from.size else names[old[r, 0]]
            log.append(Event(t, int(r), "switch", f"{frm} -> {names[new[r, 0]]}", frm, names[new[r, 0]],
                             -1, cmd, dd, rr))
