"""Tracking: the closed loops of N vehicles stepped exactly, with wind, sensor noise and actuator limits.

Every vehicle tracks its reference with the PD law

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
``np.random.default_rng(seed)``. State arrays have shape (R, N, D): runs x vehicles x
axes; the only Python loop is over time steps.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from ..arrays import Array
from ..errors import InputError
from ..obstacles import Obstacle

__all__ = [
    "Wind",
    "WindField",
    "Tracker",
    "closed_loop_step",
    "track",
    "Track",
    "per_vehicle",
    "sensor_noise",
    "flown_separation",
]


def closed_loop_step(omega_n: float, eta: float, dt: float) -> Array:
    """Exact one-step map of the PD loop on one axis, shape (2, 8).

    Row 0 gives p(t + dt), row 1 v(t + dt), as linear combinations of
    ``[p, v, p_d, v_d, a_d, w, n_p, n_v]`` at t, where the reference moves as
    ``p_d + v_d s + a_d s^2 / 2``, and the wind acceleration w and the sensor
    errors n_p, n_v (seen by the controller: it feeds back p + n_p, v + n_v) are
    held over the step.

    Parameters
    ----------
    omega_n : float
        Natural frequency of the loop (rad/s).
    eta : float
        Damping ratio.
    dt : float
        Step (s).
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


def per_vehicle(value: ArrayLike, n: int, name: str) -> Array:
    """A scalar or an (n,) array as an (n,) array; an :class:`InputError` naming ``name`` otherwise.

    Parameters
    ----------
    value : float or array_like, shape (n,)
        What was given.
    n : int
        Number of vehicles.
    name : str
        The argument's name, which starts the message of a refusal.
    """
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
        self.omega_n = per_vehicle(omega_n, n_vehicles, "omega_n")
        self.eta = per_vehicle(eta, n_vehicles, "eta")
        self.a_max = per_vehicle(a_max, n_vehicles, "a_max")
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
        self,
        p: Array,
        v: Array,
        ref: tuple[Array, Array, Array],
        w: Array | float = 0.0,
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


class WindField:
    """Mean plus Gauss-Markov gusts of a set of winds, (R, N, D) per step.

    Parameters
    ----------
    winds : sequence of Wind
        The winds.
    runs, n, d : int
        Runs, vehicles and axes of the simulation.
    dt : float
        Step (s).
    rng : numpy.random.Generator
        The gusts' random numbers.
    """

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
        """The wind acceleration at t, (R, N, D) (advancing the gusts one step)."""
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


def sensor_noise(std: Array, shape: tuple[int, ...], rng: np.random.Generator) -> tuple[Array, Array] | None:
    """Position and velocity errors the controllers see this step (None without noise).

    Parameters
    ----------
    std : ndarray, shape (N,)
        Standard deviation of each vehicle's errors.
    shape : tuple of int
        ``(R, N, D)``: runs, vehicles, axes.
    rng : numpy.random.Generator
        The random numbers.
    """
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
    winds = WindField(wind, runs, n, d, dt, rng)
    std = per_vehicle(noise, n, "noise")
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
        p, v = tracker.step(p, v, ref, winds(float(t[k])), sensor_noise(std, p.shape, rng))
    return Track(t.astype(float), desired, actual, p, v)


def flown_separation(
    actual: Array, zones: list[tuple[float, Obstacle]], t: list[float], ellipsoid: tuple[float, ...] | None
) -> tuple[Array, Array, list[tuple[float, int, int]]]:
    """Flown minimum separation and clearance per step of positions (M, N, D), and the incursions.

    Vehicles with nan positions (gone) count for nothing; a zone counts from the time it appeared.
    Returns the separation (M,) (in the ellipsoid's norm), the clearance (M,) (inf before any zone)
    and the incursions, each (time, vehicle, zone index) of a vehicle entering a zone.

    Parameters
    ----------
    actual : ndarray, shape (M, N, D)
        Flown positions (nan for a vehicle gone).
    zones : list of (float, Obstacle)
        Each zone with the time it appeared.
    t : list of float
        The M times (s).
    ellipsoid : tuple of float or None
        Axis scales of the separation norm.
    """
    m, n, _ = actual.shape
    x = actual if ellipsoid is None else actual / np.asarray(ellipsoid)
    iu, ju = np.triu_indices(n, 1)
    sep = np.full(m, np.inf)
    if iu.size:
        dist = np.linalg.norm(x[:, iu] - x[:, ju], axis=-1)
        sep = np.nanmin(np.where(np.isnan(dist), np.inf, dist), axis=1)
    clear = np.full(m, np.inf)
    inc: list[tuple[float, int, int]] = []
    times = np.asarray(t)
    for k, (t_zone, zone) in enumerate(zones):
        c = zone.distance(actual.reshape(-1, actual.shape[-1])).reshape(m, n) - zone.radius
        c = np.where(np.isnan(c) | (times[:, None] < t_zone), np.inf, c)
        clear = np.minimum(clear, c.min(axis=1))
        inside = c < 0
        entered = inside[1:] & ~inside[:-1]
        for step, who in zip(*np.nonzero(entered), strict=True):
            inc.append((float(times[step + 1]), int(who), k))
        for who in np.flatnonzero(inside[0]):
            inc.append((float(times[0]), int(who), k))
    return sep, clear, inc
