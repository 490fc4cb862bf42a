"""Vectorised closed-loop simulation of vehicle groups, driving the hybrid automaton.

State arrays have shape (R, N, D): runs x vehicles x axes; the only Python loop is
over time steps. Every vehicle tracks its reference with the PD law (DESIGN.md 7)

    a = a_d - 2 eta omega_n (v - v_d) - omega_n^2 (p - p_d)

with feed-forward ``a_d``. With omega_n = 10 pi, explicit Euler is unstable above
dt ~ 45 ms, so a step is the exact solution of the closed loop over dt: the matrix
exponential of the loop, augmented with the reference's Taylor expansion
(p_d + v_d s + a_d s^2 / 2 over the step), the wind and the sensor noise held over
the step, is computed once per set of gains. Where the commanded acceleration
exceeds the actuator limit, that vehicle instead flies the saturated acceleration,
held over the step (exact for the double integrator).

Disturbances: wind as an acceleration on chosen vehicles, a mean plus gusts (a
first-order Gauss-Markov process, exactly discretised); sensor noise on the
position and velocity the controller sees. Everything random comes from one
``np.random.default_rng(seed)``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..poly import derivative, polyval
from .automaton import Channel, HybridAutomaton, async_step, sync_step
from .controller import ReferenceTable

__all__ = ["Wind", "Tracker", "closed_loop_step", "track", "Track", "Event", "HybridRun", "simulate"]

Array = NDArray[np.float64]
IntArray = NDArray[np.int64]


def closed_loop_step(omega_n: float, eta: float, dt: float) -> Array:
    """Exact one-step map of the PD loop on one axis, shape (2, 8).

    Row 0 gives p(t + dt), row 1 v(t + dt), as linear combinations of
    ``[p, v, p_d, v_d, a_d, w, n_p, n_v]`` at t, where the reference moves as
    ``p_d + v_d s + a_d s^2 / 2``, and the wind acceleration w and the sensor
    errors n_p, n_v (seen by the controller: it feeds back p + n_p, v + n_v) are
    held over the step.
    """
    k_p, k_d = omega_n**2, 2.0 * eta * omega_n
    a = np.zeros((8, 8))
    a[0, 1] = 1.0
    a[1, :] = [-k_p, -k_d, k_p, k_d, 1.0, 1.0, -k_p, -k_d]
    a[2, 3] = 1.0
    a[3, 4] = 1.0
    return scipy.linalg.expm(a * dt)[:2]


@dataclass(frozen=True)
class Wind:
    """Wind on some vehicles, as an acceleration disturbance (m/s^2).

    Parameters
    ----------
    vehicles : sequence of int
        Vehicles it acts on.
    mean : array_like, shape (D,)
        Mean acceleration.
    gust : float
        Standard deviation of the gusts (per axis).
    gust_time : float
        Correlation time of the gusts (s).
    start, stop : float
        It blows for ``start <= t < stop``.
    """

    vehicles: tuple[int, ...]
    mean: Array
    gust: float = 0.0
    gust_time: float = 2.0
    start: float = 0.0
    stop: float = float("inf")

    def __post_init__(self) -> None:
        object.__setattr__(self, "vehicles", tuple(int(v) for v in self.vehicles))
        mean = np.asarray(self.mean, dtype=float)
        if mean.ndim != 1 or not np.all(np.isfinite(mean)):
            raise InputError(f"mean: expected a finite (D,) acceleration, got shape {mean.shape}")
        object.__setattr__(self, "mean", mean)
        if self.gust < 0 or self.gust_time <= 0:
            raise InputError(f"gust, gust_time: expected >= 0 and > 0, got {self.gust}, {self.gust_time}")


def _per_vehicle(value: ArrayLike, n: int, name: str) -> Array:
    arr = np.asarray(value, dtype=float)
    try:
        out = np.broadcast_to(arr, (n,)).copy()
    except ValueError:
        raise InputError(f"{name}: expected a scalar or shape ({n},), got {arr.shape}") from None
    return out


class Tracker:
    """The closed loops of N vehicles, stepped exactly over dt.

    Parameters
    ----------
    n_vehicles : int
        N.
    dt : float
        Step (s).
    omega_n, eta : float or array_like, shape (N,)
        Natural frequency (rad/s) and damping of each vehicle's loop.
    a_max : float or array_like, shape (N,)
        Actuator limit on ``||a||`` (``inf``: none).
    """

    def __init__(
        self, n_vehicles: int, dt: float, omega_n: ArrayLike, eta: ArrayLike, a_max: ArrayLike = np.inf
    ) -> None:
        if not dt > 0:
            raise InputError(f"dt: expected a positive step, got {dt}")
        self.dt = float(dt)
        self.omega_n = _per_vehicle(omega_n, n_vehicles, "omega_n")
        self.eta = _per_vehicle(eta, n_vehicles, "eta")
        self.a_max = _per_vehicle(a_max, n_vehicles, "a_max")
        if np.any(self.omega_n <= 0) or np.any(self.eta <= 0) or np.any(self.a_max <= 0):
            raise InputError("omega_n, eta, a_max: must be positive")
        gains = np.stack([self.omega_n, self.eta], axis=1)
        uniq, inv = np.unique(gains, axis=0, return_inverse=True)
        inv = inv.ravel()
        # One (2, 8) map per distinct set of gains, applied as one matrix product to its vehicles.
        self._groups: list[tuple[slice | NDArray[np.intp], Array]] = []
        for g, (w, z) in enumerate(uniq):
            members = np.flatnonzero(inv == g)
            idx = slice(None) if members.size == n_vehicles else members
            self._groups.append((idx, closed_loop_step(w, z, self.dt)))
        self._kp = (self.omega_n**2)[:, None]
        self._kd = (2.0 * self.eta * self.omega_n)[:, None]
        self._amax = self.a_max[:, None]
        self._limited = bool(np.any(np.isfinite(self.a_max)))

    def step(
        self, p: Array, v: Array, ref: tuple[Array, Array, Array], w: Array | float = 0.0,
        noise: tuple[Array, Array] | None = None,
    ) -> tuple[Array, Array]:
        """Advance (p, v), each (R, N, D), by one step.

        Parameters
        ----------
        p, v : ndarray, shape (R, N, D)
            State at t.
        ref : (p_d, v_d, a_d), each broadcastable to (R, N, D)
            Reference and feed-forward at t.
        w : ndarray or float
            Wind acceleration at t, broadcastable to (R, N, D).
        noise : (n_p, n_v) or None
            Sensor errors the controller sees, each broadcastable to (R, N, D).
        """
        rp, rv, ra = ref
        npos, nvel = (0.0, 0.0) if noise is None else noise
        shape = np.broadcast_shapes(p.shape, np.shape(rp), np.shape(rv), np.shape(ra), np.shape(w))
        x = np.empty((8,) + shape)
        for j, term in enumerate((p, v, rp, rv, ra, w, npos, nvel)):
            x[j] = term
        if len(self._groups) == 1:
            out = (self._groups[0][1] @ x.reshape(8, -1)).reshape((2,) + shape)
        else:
            out = np.empty((2,) + shape)
            for idx, phi in self._groups:
                part = x[:, :, idx]
                out[:, :, idx] = (phi @ part.reshape(8, -1)).reshape((2,) + part.shape[1:])
        p_new, v_new = out[0], out[1]
        if self._limited:
            cmd = ra - self._kd * (v + nvel - rv) - self._kp * (p + npos - rp)
            norm = np.linalg.norm(cmd, axis=-1, keepdims=True)
            sat = norm > self._amax
            if np.any(sat):
                acc = cmd * np.minimum(1.0, self._amax / np.maximum(norm, 1e-300)) + w
                dt = self.dt
                p_new = np.where(sat, p + v * dt + 0.5 * dt * dt * acc, p_new)
                v_new = np.where(sat, v + dt * acc, v_new)
        return p_new, v_new


class _WindField:
    """Mean plus Gauss-Markov gusts of a set of winds, (R, N, D) per step."""

    def __init__(self, winds: Sequence[Wind], runs: int, n: int, d: int, dt: float, rng: np.random.Generator):
        self.winds = tuple(winds)
        self.rng = rng
        self.masks = []
        for wd in self.winds:
            if wd.mean.shape != (d,):
                raise InputError(f"wind.mean: expected shape ({d},), got {wd.mean.shape}")
            if any(not 0 <= i < n for i in wd.vehicles):
                raise InputError(f"wind.vehicles: expected indices in [0, {n}), got {wd.vehicles}")
            m = np.zeros((n, 1))
            m[list(wd.vehicles)] = 1.0
            self.masks.append(m)
        self.phi = [np.exp(-dt / wd.gust_time) for wd in self.winds]
        self.gusts = [np.zeros((runs, n, d)) for _ in self.winds]

    def __call__(self, t: float) -> Array | float:
        total: Array | float = 0.0
        for k, wd in enumerate(self.winds):
            if wd.gust > 0:
                phi = self.phi[k]
                shock = self.rng.standard_normal(self.gusts[k].shape)
                self.gusts[k] = phi * self.gusts[k] + wd.gust * np.sqrt(1.0 - phi * phi) * shock
            if wd.start <= t < wd.stop:
                total = total + self.masks[k] * (wd.mean + self.gusts[k])
        return total


@dataclass(frozen=True, eq=False)
class Track:
    """Result of :func:`track`.

    Attributes
    ----------
    t : ndarray, shape (M,)
    desired, actual : ndarray, shape (M, R, N, D), or None when not recorded
    p, v : ndarray, shape (R, N, D)
        Final state.
    """

    t: Array
    desired: Array | None
    actual: Array | None
    p: Array
    v: Array


def _noise(std: Array, shape: tuple[int, ...], rng: np.random.Generator) -> tuple[Array, Array] | None:
    if not np.any(std > 0):
        return None
    draw = std[:, None] * rng.standard_normal((2,) + shape)
    return draw[0], draw[1]


def track(
    reference: Callable[[float], tuple[Array, Array, Array]],
    p0: ArrayLike,
    v0: ArrayLike | None = None,
    *,
    dt: float,
    steps: int,
    omega_n: ArrayLike,
    eta: ArrayLike,
    a_max: ArrayLike = np.inf,
    wind: Sequence[Wind] = (),
    noise: ArrayLike = 0.0,
    seed: int | None = 0,
    record: bool = True,
) -> Track:
    """Simulate R x N vehicles tracking a reference, without an automaton.

    Parameters
    ----------
    reference : callable
        ``reference(t) -> (p_d, v_d, a_d)``, each broadcastable to (R, N, D).
    p0, v0 : array_like, shape (R, N, D)
        Initial state (``v0`` default zero).
    dt : float
        Step (s).
    steps : int
        Number of steps.
    omega_n, eta, a_max : float or array_like (N,)
        Loop gains and actuator limit per vehicle.
    wind : sequence of Wind
        Disturbances.
    noise : float or array_like (N,)
        Standard deviation of the position and velocity errors the controller sees.
    seed : int or None
        Seed of ``np.random.default_rng``.
    record : bool
        Keep the desired and actual positions of every step.

    Returns
    -------
    Track
    """
    p = np.array(p0, dtype=float)
    if p.ndim != 3:
        raise InputError(f"p0: expected shape (R, N, D), got {p.shape}")
    v = np.zeros_like(p) if v0 is None else np.array(v0, dtype=float)
    if v.shape != p.shape:
        raise InputError(f"v0: expected shape {p.shape} (as p0), got {v.shape}")
    runs, n, d = p.shape
    rng = np.random.default_rng(seed)
    tracker = Tracker(n, dt, omega_n, eta, a_max)
    winds = _WindField(wind, runs, n, d, dt, rng)
    std = _per_vehicle(noise, n, "noise")
    t = np.arange(steps + 1) * dt
    desired = np.empty((steps + 1, runs, n, d)) if record else None
    actual = np.empty((steps + 1, runs, n, d)) if record else None
    for k in range(steps + 1):
        ref = reference(float(t[k]))
        if record:
            assert desired is not None and actual is not None
            desired[k] = ref[0]
            actual[k] = p
        if k == steps:
            break
        p, v = tracker.step(p, v, ref, winds(float(t[k])), _noise(std, p.shape, rng))
    return Track(t.astype(float), desired, actual, p, v)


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
    winds = _WindField(wind, runs, n, d, dt, rng)
    std = _per_vehicle(noise, n, "noise")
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
        p, v = tracker.step(p, v, (rp, rv, ra), winds(t), _noise(std, p.shape, rng))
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
