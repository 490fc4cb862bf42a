"""Trajectories of a vehicle group, evaluated from their input coefficients.

A :class:`Trajectory` holds the shifted-Legendre input coefficients of every
(vehicle, axis) and the initial state, and evaluates p, v and a at physical times.
The paper's monomial coefficients (``accel_coeffs``, ``pos_coeffs``) are derived
for the user; evaluation itself uses the Legendre series (Clenshaw-free
Vandermonde products in x = 2 t / T - 1), which stay accurate for large K and T.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.polynomial import legendre as L
from numpy.typing import ArrayLike

from .arrays import Array
from .basis import Basis, basis, to_paper
from .errors import InputError
from .poly import derivative, legendre_affine, legendre_rows, polyval
from .problem import Configuration, Problem, _finite_array

__all__ = ["Trajectory", "TrajectoryLike"]


@runtime_checkable
class TrajectoryLike(Protocol):
    """What every trajectory of frpqp offers: a solution, a library edge, a time-scaled reference.

    Times are seconds in [0, T]; positions, velocities and accelerations of an array of M
    times have shape (M, N, D), of a scalar time (N, D). The coefficients are the paper's
    monomial form in t (ascending powers); evaluation goes through the accurate internal
    form wherever a trajectory has one.
    """

    @property
    def T(self) -> float:
        """Duration (s)."""

    @property
    def n_vehicles(self) -> int:
        """Number of vehicles N."""

    @property
    def dim(self) -> int:
        """Spatial dimension D."""

    @property
    def accel_coeffs(self) -> Array:
        """ndarray, shape (N, D, n): ``a_i(t) = sum_k accel_coeffs[i, :, k] t**k``."""

    @property
    def pos_coeffs(self) -> Array:
        """ndarray, shape (N, D, n + 2): ``p_i(t) = sum_k pos_coeffs[i, :, k] t**k``."""

    def position(self, t: ArrayLike) -> Array:
        """Positions at time(s) t.

        Parameters
        ----------
        t : float or array_like of float
            Time(s) in seconds, in [0, T].
        """

    def velocity(self, t: ArrayLike) -> Array:
        """Velocities at time(s) t.

        Parameters
        ----------
        t : float or array_like of float
            Time(s) in seconds, in [0, T].
        """

    def acceleration(self, t: ArrayLike) -> Array:
        """Accelerations at time(s) t.

        Parameters
        ----------
        t : float or array_like of float
            Time(s) in seconds, in [0, T].
        """


@dataclass(frozen=True, eq=False)
class Trajectory:
    """Polynomial trajectories of N vehicles in R^D over [0, T].

    Parameters
    ----------
    problem : Problem
        The problem the trajectories answer (T, K, boundary states).
    coef : ndarray, shape (N, D, K+1)
        Shifted-Legendre input coefficients in normalised time s = t / T.
    """

    problem: Problem
    coef: Array = field(repr=False)

    @property
    def basis(self) -> Basis:
        """The basis for (K, T)."""
        return basis(self.problem.K, self.problem.T)

    @property
    def T(self) -> float:
        """Duration (s)."""
        return self.problem.T

    @property
    def n_vehicles(self) -> int:
        """Number of vehicles N."""
        return self.problem.n_vehicles

    @property
    def dim(self) -> int:
        """Spatial dimension D."""
        return self.problem.dim

    @cached_property
    def series(self) -> tuple[Array, Array, Array]:
        """Legendre series in x of (p, v, a), shapes (N, D, K+3), (N, D, K+2), (N, D, K+1)."""
        init = self.problem.initial
        return self.basis.series(self.coef, init.p, init.v)

    @cached_property
    def _paper(self) -> tuple[Array, Array]:
        init = self.problem.initial
        a, p = to_paper(self.coef, init.p, init.v, self.T)
        a.setflags(write=False)
        p.setflags(write=False)
        return a, p

    @property
    def accel_coeffs(self) -> Array:
        """ndarray, shape (N, D, K+1): ``a_i(t) = sum_k accel_coeffs[i, :, k] t**k``, t in seconds.

        The paper's monomial form, for people and for other programs: it loses accuracy as K
        grows (see :attr:`monomial_error`); every evaluation and export of frpqp uses the
        Legendre series instead.
        """
        return self._paper[0]

    @property
    def pos_coeffs(self) -> Array:
        """ndarray, shape (N, D, K+3): ``p_i(t) = sum_k pos_coeffs[i, :, k] t**k``, t in seconds."""
        return self._paper[1]

    def _evaluate(self, which: int, t: ArrayLike) -> Array:
        t_arr = _finite_array(t, "t")
        if t_arr.ndim > 1:
            raise InputError(f"t: expected a scalar or a 1-D array of times, got shape {t_arr.shape}")
        T = self.T
        tol = 1e-9 * T
        if np.any(t_arr < -tol) or np.any(t_arr > T + tol):
            raise InputError(f"t: times must lie in [0, T] = [0, {T:g}], got {t_arr.min():g}..{t_arr.max():g}")
        x = np.clip(2.0 * t_arr / T - 1.0, -1.0, 1.0)
        ser = self.series[which]
        vander = L.legvander(np.atleast_1d(x), ser.shape[-1] - 1)
        out = np.einsum("mk,ndk->mnd", vander, ser)
        return out[0] if t_arr.ndim == 0 else out

    def position(self, t: ArrayLike) -> Array:
        """Positions at time(s) t (s): a scalar gives (N, D), an array of M times (M, N, D).

        Parameters
        ----------
        t : float or array_like of float
            Time(s) in seconds, in [0, T].
        """
        return self._evaluate(0, t)

    def velocity(self, t: ArrayLike) -> Array:
        """Velocities at time(s) t: a scalar gives (N, D), an array of M times (M, N, D).

        Parameters
        ----------
        t : float or array_like of float
            Time(s) in seconds, in [0, T].
        """
        return self._evaluate(1, t)

    def acceleration(self, t: ArrayLike) -> Array:
        """Accelerations at time(s) t: a scalar gives (N, D), an array of M times (M, N, D).

        Parameters
        ----------
        t : float or array_like of float
            Time(s) in seconds, in [0, T].
        """
        return self._evaluate(2, t)

    def state(self, t: float) -> tuple[Array, Array, Array]:
        """Position, velocity and acceleration at one time t (s), each (N, D).

        The same floats as ``position(t)``, ``velocity(t)`` and ``acceleration(t)``: one Legendre
        Vandermonde row (numpy's recurrence, in the same operations) serves the three series, whose
        lower degrees' columns are the leading ones of the higher's.

        Parameters
        ----------
        t : float
            A time in [0, T] (s).
        """
        T = self.T
        t = float(_finite_array(t, "t"))
        if not -1e-9 * T <= t <= T + 1e-9 * T:
            raise InputError(f"t: times must lie in [0, T] = [0, {T:g}], got {t:g}")
        x = min(max(2.0 * t / T - 1.0, -1.0), 1.0)
        series = self.series
        row = legendre_rows(x, series[0].shape[-1])
        p, v, a = (np.einsum("mk,ndk->mnd", np.array([row[: s.shape[-1]]]), s)[0] for s in series)
        return p, v, a

    def tail(self, t: float) -> Trajectory:
        """The part of the trajectories after time t, as trajectories of their own over [0, T - t].

        The same polynomials shifted exactly in time (:func:`frpqp.poly.legendre_affine`): the
        tail's time 0 is t, its initial configuration the state (p, v, a) at t, its final the
        problem's, every other field of the problem unchanged.

        Parameters
        ----------
        t : float
            The time (s) the tail starts at, in [0, T).
        """
        T = self.T
        t = float(t)
        if not 0.0 <= t < T:
            raise InputError(f"t: expected a time in [0, T) = [0, {T:g}), got {t:g}")
        state = Configuration(*self.state(t))
        rest = T - t
        problem = self.problem.replace(initial=state, T=rest)
        return Trajectory(problem, legendre_affine(self.coef, rest / T, t / T))

    @cached_property
    def monomial_error(self) -> float:
        """Largest boundary mismatch of the monomial form (``pos_coeffs``, ``accel_coeffs``) in double precision.

        p, v and a evaluated from the monomial coefficients at t = 0 and t = T against the
        problem's boundary states, relative to 1 + their largest magnitude (the scale of the
        certificate's ``boundary_error``, which is computed from the accurate Legendre
        series). It grows with K and shrinks with T; docs/file-formats.md gives measured values.
        """
        pc, ac = self.pos_coeffs, self.accel_coeffs
        vc = derivative(pc)
        pr = self.problem
        worst = 0.0
        for coef, ends in (
            (pc, (pr.initial.p, pr.final.p)),
            (vc, (pr.initial.v, pr.final.v)),
            (ac, (pr.initial.a, pr.final.a)),
        ):
            for t, target in zip((0.0, self.T), ends, strict=True):
                got = polyval(coef, t)
                worst = max(worst, float(np.max(np.abs(got - target)) / (1.0 + np.max(np.abs(target)))))
        return worst

    @cached_property
    def cost(self) -> float:
        """J = sum_i (1/T) int_0^T a_i(t)^T W_i a_i(t) dt (the paper's eq. (7))."""
        h = self.basis.energy_diag
        return float(np.sum(self.problem.W * np.sum(self.coef**2 * h, axis=-1)))
