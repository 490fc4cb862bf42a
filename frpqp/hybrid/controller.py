"""Group controller: time scaling, set points and a moving group center.

A stored reconfiguration p(t_e), t_e in [0, T], is executed as q(t) = p(tau t), so
q' = tau p' and q'' = tau^2 p''. The scale that keeps ``max ||q'|| <= v_max`` and
``max ||q''|| <= a_max`` is

    tau = min(v_max / max ||p'||, sqrt(a_max / max ||p''||))

The paper's eq. (13) takes ``tau_a = a_max / max ||p''||``
without the square root; it is kept as ``rule="paper"`` for comparison: when it slows
a trajectory down (tau < 1) it slows it more than needed, and when it speeds one up
(tau > 1) the acceleration exceeds ``a_max`` by the factor ``tau_a``.

Set points follow the paper's eqs. (15)-(16): at time t a reconfiguration started at
t0 is evaluated at ``t_e = (t - t0 + dt) tau``, held at ``t_e = T`` once it gets there,
where dt is the set-point delivery period (the set point is sent one period ahead).

A group center c(t) (a polynomial of absolute time) is added to every vehicle:
separations are unchanged, speed and acceleration limits are not (use
:func:`scaled_limits` with the center to certify them).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..arrays import Array
from ..basis import from_paper
from ..errors import InputError
from ..numbers import positive_scalar
from ..poly import affine_composition, derivative, poly_norm_max, polyval
from ..problem import Configuration, Region
from ..trajectory import Trajectory, TrajectoryLike

__all__ = [
    "time_scale",
    "scale_coeffs",
    "compose_affine",
    "scaled_limits",
    "setpoint_time",
    "ScaledTrajectory",
    "ReferenceTable",
]


def _extrema(sol: TrajectoryLike) -> tuple[float, float]:
    """Exact max speed and max acceleration of ``sol`` over [0, T]: the certificate's, else computed."""
    cert = getattr(sol, "certificate", None)
    speed = getattr(cert, "max_speed", None)
    accel = getattr(cert, "max_accel", None)
    if speed is None or accel is None or not (np.isfinite(speed) and np.isfinite(accel)):
        pos = np.asarray(sol.pos_coeffs, dtype=float)
        speed = float(np.max(poly_norm_max(derivative(pos), 0.0, float(sol.T))[0]))
        accel = float(np.max(poly_norm_max(np.asarray(sol.accel_coeffs, dtype=float), 0.0, float(sol.T))[0]))
    return float(speed), float(accel)


def time_scale(sol: TrajectoryLike, v_max: float | None, a_max: float | None, rule: str = "exact") -> float:
    """Time scale tau that brings a trajectory to the speed and acceleration limits.

    Parameters
    ----------
    sol : solution or Reconfiguration
        Anything with ``T``, ``pos_coeffs``, ``accel_coeffs`` and, preferably, a
        ``certificate`` with the exact ``max_speed`` and ``max_accel`` over [0, T].
    v_max, a_max : float or None
        Limits (> 0); ``None`` for a limit that does not apply (at least one must).
    rule : {"exact", "paper"}
        ``"exact"``: ``min(v_max / max||v||, sqrt(a_max / max||a||))``, the largest tau
        that keeps both limits. ``"paper"``: eq. (13), ``min(v_max / max||v||, a_max / max||a||)``.

    Returns
    -------
    float
        tau > 0; ``inf`` for a trajectory that does not move (any speed-up keeps the limits).
    """
    if v_max is None and a_max is None:
        raise InputError("v_max, a_max: give at least one limit to scale to")
    v_max = None if v_max is None else positive_scalar(v_max, "v_max")
    a_max = None if a_max is None else positive_scalar(a_max, "a_max")
    if rule not in ("exact", "paper"):
        raise InputError(f"rule: expected 'exact' or 'paper', got {rule!r}")
    speed, accel = _extrema(sol)
    tau_v = v_max / speed if v_max is not None and speed > 0 else np.inf
    if a_max is not None and accel > 0:
        tau_a = np.sqrt(a_max / accel) if rule == "exact" else a_max / accel
    else:
        tau_a = np.inf
    return float(min(tau_v, tau_a))


def compose_affine(coeffs: Array, a: float, b: float) -> Array:
    """Coefficients of ``g(t) = f(a t + b)`` for ascending-power ``f`` (..., n), shape (..., n).

    Parameters
    ----------
    coeffs : ndarray, shape (..., n)
        Ascending-power coefficients of f.
    a, b : float
        The affine map of time.
    """
    c = np.asarray(coeffs, dtype=float)
    return c @ affine_composition(c.shape[-1], a, b)


def scale_coeffs(coeffs: Array, tau: float) -> Array:
    """Coefficients of ``q(t) = p(tau t)`` from those of ``p`` (..., n), ascending powers.

    Parameters
    ----------
    coeffs : ndarray, shape (..., n)
        Ascending-power coefficients of p.
    tau : float
        The time scale.
    """
    c = np.asarray(coeffs, dtype=float)
    return c * float(tau) ** np.arange(c.shape[-1])


def _center_coeffs(center: ArrayLike | None, dim: int) -> Array:
    if center is None:
        return np.zeros((dim, 1))
    c = np.asarray(center, dtype=float)
    if c.ndim == 1:
        c = c[:, None]
    if c.ndim != 2 or c.shape[0] != dim:
        raise InputError(f"center: expected shape ({dim},) or ({dim}, n) polynomial coefficients, got {c.shape}")
    if not np.all(np.isfinite(c)):
        raise InputError("center: contains NaN or inf")
    return c


def scaled_limits(
    sol: TrajectoryLike, tau: float, *, center: ArrayLike | None = None, t0: float = 0.0, dt: float = 0.0
) -> tuple[float, float]:
    """Certified max speed and max acceleration of the executed reference over its motion.

    The reference is ``c(t) + p(tau (t - t0 + dt))`` for t in ``[t0 - dt, t0 - dt + T / tau]``;
    the maxima are exact (:func:`frpqp.poly.poly_norm_max` on the composed
    coefficients), not sampled.

    Parameters
    ----------
    sol : solution or Reconfiguration
    tau : float
        Time scale (> 0).
    center : array_like, shape (D,) or (D, n), optional
        Group center, constant or a polynomial of absolute time (ascending powers).
    t0, dt : float
        Start time of the reconfiguration and set-point period.

    Returns
    -------
    max_speed, max_accel : float
    """
    tau = positive_scalar(tau, "tau")
    pos = np.asarray(sol.pos_coeffs, dtype=float)
    n_veh, dim, n = pos.shape
    c = _center_coeffs(center, dim)
    q = compose_affine(pos, tau, tau * (dt - t0))
    width = max(n, c.shape[1])
    total = np.zeros((n_veh, dim, width))
    total[:, :, :n] += q
    total[:, :, : c.shape[1]] += c
    lo = t0 - dt
    hi = lo + float(sol.T) / tau
    vel = derivative(total)
    acc = derivative(vel)
    return float(np.max(poly_norm_max(vel, lo, hi)[0])), float(np.max(poly_norm_max(acc, lo, hi)[0]))


def setpoint_time(t: ArrayLike, t0: ArrayLike, tau: ArrayLike, T: ArrayLike, dt: float = 0.0) -> Array:
    """Return the evaluation time of the stored trajectory, the paper's eqs. (15)-(16).

    ``t_e = (t - t0 + dt) tau``, clamped to ``[0, T]`` (held at T once reached).
    Every argument broadcasts.

    Parameters
    ----------
    t : array_like
        Current time (s).
    t0 : array_like
        When the mode was entered (s).
    tau : array_like
        Time scale of the mode's trajectory.
    T : array_like
        Duration of the stored trajectory (s).
    dt : float, default 0.0
        Set-point delivery period (s).
    """
    start = np.asarray(t0, dtype=float)
    return np.clip((np.asarray(t, dtype=float) - start + dt) * np.asarray(tau, dtype=float), 0.0, T)


@dataclass(frozen=True, eq=False)
class ScaledTrajectory:
    """A stored trajectory flown with time scale tau, around a group center: a trajectory itself.

    ``q(s) = c(s) + p(tau s)`` for s in [0, T / tau] (local time from the start of the
    motion), so ``q' = c' + tau p'`` and ``q'' = c'' + tau^2 p''``. It satisfies
    :class:`~frpqp.trajectory.TrajectoryLike` (``T`` is the scaled duration), so it
    exports, plots and views like a solution; the set-point timing of a running
    controller (start time, delivery period, the hold at T) is :class:`ReferenceTable`'s.

    Parameters
    ----------
    sol : TrajectoryLike
        The stored trajectory (relative to the group center).
    tau : float
        Time scale (> 0), e.g. from :func:`time_scale`.
    center : array_like, shape (D,) or (D, n), optional
        Group center, constant or ascending polynomial coefficients in the local time.
    """

    sol: TrajectoryLike
    tau: float
    center: Array = field(default=None)  # type: ignore[arg-type]

    def __post_init__(self) -> None:
        object.__setattr__(self, "tau", positive_scalar(self.tau, "tau"))
        object.__setattr__(self, "center", _center_coeffs(self.center, self.sol.dim))

    @property
    def T(self) -> float:
        """Duration (s) of the scaled motion, ``T / tau``."""
        return float(self.sol.T) / self.tau

    duration = T

    @property
    def n_vehicles(self) -> int:
        """Number of vehicles N."""
        return self.sol.n_vehicles

    @property
    def dim(self) -> int:
        """Spatial dimension D."""
        return self.sol.dim

    @property
    def pos_coeffs(self) -> Array:
        """ndarray, shape (N, D, n): ascending coefficients of ``q(s)``."""
        q = scale_coeffs(self.sol.pos_coeffs, self.tau)
        c = self.center
        out = np.zeros(q.shape[:2] + (max(q.shape[2], c.shape[1]),))
        out[:, :, : q.shape[2]] += q
        out[:, :, : c.shape[1]] += c
        return out

    @property
    def accel_coeffs(self) -> Array:
        """ndarray, shape (N, D, n - 2): ascending coefficients of ``q''(s)``."""
        return derivative(derivative(self.pos_coeffs))

    def _eval(self, s: ArrayLike, order: int) -> Array:
        s_arr = np.asarray(s, dtype=float)
        T = self.T
        if (
            s_arr.ndim > 1
            or not np.all(np.isfinite(s_arr))
            or np.any(s_arr < -1e-9 * T)
            or np.any(s_arr > T * (1 + 1e-9))
        ):
            raise InputError(f"t: times must lie in [0, T] = [0, {T:g}] (a 1-D array or a scalar)")
        te = np.clip(s_arr * self.tau, 0.0, float(self.sol.T))
        rel = (self.sol.position, self.sol.velocity, self.sol.acceleration)[order](te) * self.tau**order
        c = self.center
        for _ in range(order):
            c = derivative(c)
        return rel + polyval(c, s_arr)[..., None, :]

    def position(self, t: ArrayLike) -> Array:
        """Positions at local time(s) t: (N, D) for scalar t, (M, N, D) for M times.

        Parameters
        ----------
        t : float or array_like of float
            Local time(s) in seconds, in [0, T / tau].
        """
        return self._eval(t, 0)

    def velocity(self, t: ArrayLike) -> Array:
        """Velocities ``c'(t) + tau p'(tau t)``.

        Parameters
        ----------
        t : float or array_like of float
            Local time(s) in seconds, in [0, T / tau].
        """
        return self._eval(t, 1)

    def acceleration(self, t: ArrayLike) -> Array:
        """Accelerations ``c''(t) + tau^2 p''(tau t)``.

        Parameters
        ----------
        t : float or array_like of float
            Local time(s) in seconds, in [0, T / tau].
        """
        return self._eval(t, 2)

    def limits(self) -> tuple[float, float]:
        """Certified (max speed, max acceleration) of the scaled motion; see :func:`scaled_limits`."""
        return scaled_limits(self.sol, self.tau, center=self.center)

    def as_trajectory(self) -> Trajectory:
        """The scaled motion as a :class:`~frpqp.trajectory.Trajectory` of its own problem (what certify takes).

        The problem is the stored one flown in ``T / tau``: boundary velocities times tau and
        accelerations times tau^2, the center added; regions and obstacles move with a constant
        center, the limits stay (the vehicles' own). The input is the stored one scaled by tau^2 in
        normalised time, plus the center's acceleration.

        Raises
        ------
        InputError
            ``sol`` has no problem (a bare protocol object), the center's polynomial is of a higher
            degree than the input's, or a moving center with regions or obstacles (no box moves so).
        """
        sol, tau = self.sol, self.tau
        problem, coef = getattr(sol, "problem", None), getattr(sol, "coef", None)
        if problem is None or coef is None:
            raise InputError("sol: certifying a scaled motion needs a solution or a library edge (with its problem)")
        c = self.center
        T = self.T
        K = problem.K
        moving = c.shape[1] > 1 and bool(np.any(c[:, 1:]))
        if moving and (problem.regions or problem.obstacles):
            raise InputError("center: a moving center with regions or obstacles; certify the stored motion instead")
        if c.shape[1] > K + 3:
            raise InputError(f"center: a polynomial of degree {c.shape[1] - 1} exceeds the input's K + 2 = {K + 2}")

        def at(order: int, t: float) -> Array:
            d = c
            for _ in range(order):
                d = derivative(d)
            return np.asarray(polyval(d, t))

        init, fin = problem.initial, problem.final
        shift = at(0, 0.0)
        start = Configuration(init.p + shift, tau * init.v + at(1, 0.0), tau**2 * init.a + at(2, 0.0))
        end = Configuration(fin.p + at(0, T), tau * fin.v + at(1, T), tau**2 * fin.a + at(2, T))
        scaled = problem.replace(
            initial=start,
            final=end,
            T=T,
            regions=[Region(r.vehicle, r.lower + shift, r.upper + shift) for r in problem.regions] or None,
            obstacles=[type(o)(o.center + shift[list(o.axes)], o.radius) for o in problem.obstacles] or None,
        )
        center_accel = derivative(derivative(c))  # (D, m) in local time
        extra = np.zeros((c.shape[0], K + 1))
        extra[:, : center_accel.shape[1]] = center_accel
        return Trajectory(scaled, np.asarray(coef) * tau**2 + from_paper(extra, T)[None])


class ReferenceTable:
    """Stacked, time-scaled references of many modes, evaluated per (run, vehicle) at once.

    Mode q holds relative position coefficients (N, D, n) in t_e, a duration ``T_q`` and
    a scale ``tau_q``; a keeping mode is a constant polynomial with ``T_q = 0``. Every
    vehicle of every run may be in its own mode (asynchronous switching), and the
    evaluation stays one vectorised Horner pass.

    Parameters
    ----------
    coeffs : sequence of ndarray, shape (N, D, n_q)
        Relative position coefficients per mode (ascending powers of t_e).
    T : sequence of float
        Durations in t_e (0 for a keeping mode).
    tau : sequence of float
        Time scales (> 0).
    """

    def __init__(self, coeffs: Sequence[ArrayLike], T: Sequence[float], tau: Sequence[float]) -> None:
        arrs = [np.asarray(c, dtype=float) for c in coeffs]
        if not arrs:
            raise InputError("coeffs: expected at least one mode")
        shapes = {a.shape[:2] for a in arrs}
        if len(shapes) != 1 or any(a.ndim != 3 for a in arrs):
            raise InputError(f"coeffs: every mode needs shape (N, D, n) with the same N, D, got {shapes}")
        if len(T) != len(arrs) or len(tau) != len(arrs):
            raise InputError(f"T, tau: expected {len(arrs)} values each, got {len(T)} and {len(tau)}")
        n = max(a.shape[2] for a in arrs)
        n_veh, dim = arrs[0].shape[0], arrs[0].shape[1]
        table: Array = np.zeros((len(arrs), n_veh, dim, n))
        for q, a in enumerate(arrs):
            table[q, :, :, : a.shape[2]] = a
        self.coeffs = table
        self.T = np.asarray(T, dtype=float)
        self.tau = np.asarray(tau, dtype=float)
        if np.any(self.tau <= 0) or not np.all(np.isfinite(self.tau)):
            raise InputError("tau: every time scale must be positive and finite")
        if n < 3:
            table = np.concatenate([table, np.zeros(table.shape[:-1] + (3 - n,))], axis=-1)
            self.coeffs = table
        self._vel = derivative(table)
        self._acc = derivative(self._vel)
        self._exponents = np.arange(self.coeffs.shape[-1])
        self._cached: tuple[Any, ...] | None = None

    @property
    def n_modes(self) -> int:
        """Number of modes Q."""
        return int(self.coeffs.shape[0])

    def finished(self, modes: NDArray[np.int64], t: float, t0: Array, dt: float = 0.0) -> NDArray[np.bool_]:
        """Whether the set point of each (run, vehicle) has reached its mode's T, shape of ``modes``.

        Parameters
        ----------
        modes : ndarray of int, shape (R, N)
            Mode of each vehicle of each run.
        t : float
            Current time (s).
        t0 : ndarray, shape (R, N)
            When each vehicle entered its mode.
        dt : float, default 0.0
            Set-point delivery period.
        """
        return (t - t0 + dt) * self.tau[modes] >= self.T[modes]

    def __call__(self, modes: NDArray[np.int64], t: float, t0: Array, dt: float = 0.0) -> tuple[Array, Array, Array]:
        """Relative reference (p, v, a), each (R, N, D), for modes and start times (R, N).

        Parameters
        ----------
        modes : ndarray of int, shape (R, N)
            Mode of each vehicle of each run.
        t : float
            Current time (s).
        t0 : ndarray, shape (R, N)
            When each vehicle entered its mode.
        dt : float
            Set-point delivery period.
        """
        if self._cached is None or not np.array_equal(self._cached[0], modes):
            # Modes change rarely (at switches): gather each vehicle's coefficients once per change.
            rows = np.arange(self.coeffs.shape[1])
            self._cached = (
                modes.copy(),
                self.coeffs[modes, rows],
                self._vel[modes, rows],
                self._acc[modes, rows],
                self.tau[modes],
                self.T[modes],
            )
        _, c, cv, ca, tau, T = self._cached
        raw = (t - t0 + dt) * tau
        te = np.clip(raw, 0.0, T)
        moving = (raw >= 0) & (raw <= T)
        powers = te[..., None] ** self._exponents
        p = np.einsum("rndk,rnk->rnd", c, powers)
        v = np.einsum("rndk,rnk->rnd", cv, powers[..., :-1])
        a = np.einsum("rndk,rnk->rnd", ca, powers[..., :-2])
        scale = np.where(moving, tau, 0.0)[..., None]
        return p, v * scale, a * (scale * scale)
