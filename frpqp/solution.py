"""The answer of :func:`frpqp.solve`: certified trajectories, their certificate, and how they were found."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from .problem import Problem  # noqa: F401  (named by the inherited annotations; pdoc resolves them here)
from .trajectory import Array, Trajectory  # noqa: F401

__all__ = ["Certificate", "Solution"]


@dataclass(frozen=True)
class Certificate:
    """What holds for a trajectory over all of [0, T], not only at samples.

    Attributes
    ----------
    min_separation : float
        Minimum over t in [0, T] and all pairs of ``||p_i(t) - p_j(t)||`` (inf for one vehicle); with the
        problem's ``ellipsoid``, of the scaled distance ``||(p_i(t) - p_j(t)) / ellipsoid||``.
    pair : tuple of int
        The pair (i, j), i < j, where it is attained.
    time : float
        When (seconds).
    max_speed, max_accel : float
        Maxima over [0, T] and vehicles of ``||v_i(t)||`` and ``||a_i(t)||``.
    speed_vehicle, accel_vehicle : int
        Which vehicle attains them.
    speed_time, accel_time : float
        When.
    region_violation : float
        Largest excess of any region-bound vehicle over its box (<= 0 when all hold;
        -inf when there are no regions).
    region_vehicle : int
        The vehicle of that excess (-1 without regions).
    region_time : float
        When.
    boundary_error : float
        Largest relative mismatch of p, v, a at t = 0 and t = T with the problem's.
    eps, v_max, a_max : float or None
        The bounds that were checked.
    holds : bool
        Every bound holds: ``min_separation - separation_error_bound >= eps``, ``obstacle_clearance -
        obstacle_error_bound >= 0``, the speed and acceleration limits and the regions (to 1e-12
        relative: a limit or a box edge met exactly holds), boundary error <= 1e-8.
    obstacle_clearance : float
        Minimum over t in [0, T], vehicles and obstacles of (distance to the obstacle) - radius, the
        distance taken in the obstacle's axes (to a sphere's center, a cylinder's vertical axis); inf
        without obstacles.
    obstacle_vehicle, obstacle_index : int
        The vehicle and the obstacle (its index in ``problem.obstacles``) of that minimum (-1 without).
    obstacle_time : float
        When.
    separation_error_bound, obstacle_error_bound : float
        Absolute bounds (m) on the rounding error of ``min_separation`` and ``obstacle_clearance``,
        from the magnitudes of the position series and their degree (docs/certificate.md): the exact
        minima are at least ``min_separation - separation_error_bound`` and ``obstacle_clearance -
        obstacle_error_bound``.
    """

    min_separation: float
    pair: tuple[int, int]
    time: float
    max_speed: float
    speed_vehicle: int
    speed_time: float
    max_accel: float
    accel_vehicle: int
    accel_time: float
    region_violation: float
    region_vehicle: int
    region_time: float
    boundary_error: float
    eps: float
    v_max: float | None
    a_max: float | None
    holds: bool
    obstacle_clearance: float = float("inf")
    obstacle_vehicle: int = -1
    obstacle_index: int = -1
    obstacle_time: float = 0.0
    separation_error_bound: float = 0.0
    obstacle_error_bound: float = 0.0

    def describe(self) -> str:
        """One line per checked bound, for people."""
        i, j = self.pair
        lines = [
            f"min separation {self.min_separation:.6g} (eps {self.eps:g}, rounding bound "
            f"{self.separation_error_bound:.2g}) between {i} and {j} at t = {self.time:.4g} s",
            f"max speed {self.max_speed:.6g}" + (f" (v_max {self.v_max:g})" if self.v_max else ""),
            f"max accel {self.max_accel:.6g}" + (f" (a_max {self.a_max:g})" if self.a_max else ""),
        ]
        if self.region_vehicle >= 0:
            lines.append(f"region excess {self.region_violation:.3g} (vehicle {self.region_vehicle})")
        if self.obstacle_index >= 0:
            lines.append(
                f"obstacle clearance {self.obstacle_clearance:.6g} (vehicle {self.obstacle_vehicle}, "
                f"obstacle {self.obstacle_index}, t = {self.obstacle_time:.4g} s)"
            )
        lines.append("holds" if self.holds else "DOES NOT HOLD")
        return "\n".join(lines)


@dataclass(frozen=True, eq=False)
class Solution(Trajectory):
    """Certified FRP trajectories (see :class:`~frpqp.trajectory.Trajectory` for evaluation).

    Attributes
    ----------
    accel_coeffs : ndarray, shape (N, D, K+1)
        ``a_i(t) = sum_k accel_coeffs[i, :, k] t**k``, t in seconds.
    pos_coeffs : ndarray, shape (N, D, K+3)
        ``p_i(t) = sum_k pos_coeffs[i, :, k] t**k``. The monomial form loses accuracy as K
        grows; :attr:`monomial_error` states its boundary mismatch. Evaluation
        (``position(t)``, ...) uses the accurate Legendre series.
    cost : float
        J of the paper's eq. (7).
    certificate : Certificate
        What holds over all of [0, T]; ``certificate.holds`` is always true for a
        solution that :func:`frpqp.solve` returns.
    iterations : int
        SCP iterations (QPs solved).
    history : list of dict
        Per iteration: ``cost``, ``violation`` (worst ``eps - ||p_i - p_j||`` at the sample
        rows, or an obstacle's ``radius - distance`` where that is larger; <= 0 is feasible there),
        ``certified`` (None when not checked), ``rows`` (separation rows in the QP), ``slack`` and ``rho``.
    status : str
        ``"converged"`` (relative cost decrease below tol) or ``"max_iter"`` (best
        certified iterate after max_iter).
    solve_time : float
        Wall time of the solve (s).
    backend : str
        The QP backend that produced it.
    permutation : ndarray of int or None
        With goal assignment, ``final`` slot of each vehicle.
    """

    certificate: Certificate = field(default=None)  # type: ignore[assignment]
    iterations: int = 0
    history: list[dict[str, Any]] = field(default_factory=list, repr=False)
    status: str = ""
    solve_time: float = 0.0
    backend: str = ""
    permutation: Any = None
