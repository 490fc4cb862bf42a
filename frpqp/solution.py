"""The answer of :func:`frpqp.solve`: certified trajectories, their certificate, and how they were found."""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field, fields
from typing import Any

from .arrays import Array  # noqa: F401  (named by the inherited annotations; pdoc resolves them here)
from .problem import Problem  # noqa: F401  (named by the inherited annotations; pdoc resolves them here)
from .trajectory import Trajectory

__all__ = ["Certificate", "Solution", "Iteration", "Attempt"]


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
class Iteration(Mapping[str, Any]):
    """One SCP iteration, as :attr:`Solution.history` keeps it.

    Also a read-only mapping of its fields (``entry["cost"]``, ``dict(entry)``), the form a
    solution file stores and reads back; it equals a dict with the same items.

    Attributes
    ----------
    iteration : int
        1 for the first QP.
    cost : float
        J of the iterate.
    violation : float
        Worst ``eps - ||p_i - p_j||`` on the screening grid (or from the certificate of a
        certified iterate), or an obstacle's ``radius - distance`` where that is larger; <= 0 is
        feasible there.
    certified : bool or None
        The exact certificate's verdict (None when the iterate was only screened).
    rows : int
        Separation rows in the QP.
    pairs : int
        Constrained pairs.
    slack : float
        The largest slack of the QP's answer.
    rho : float
        The slack penalty of the QP.
    """

    iteration: int
    cost: float
    violation: float
    certified: bool | None
    rows: int
    pairs: int
    slack: float
    rho: float

    def __getitem__(self, key: str) -> Any:
        if key not in self._names():
            raise KeyError(key)
        return getattr(self, key)

    def __iter__(self) -> Iterator[str]:
        return iter(self._names())

    def __len__(self) -> int:
        return len(self._names())

    @classmethod
    def _names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))


@dataclass(frozen=True)
class Attempt:
    """One attempt of a solve: a method and a QP backend tried, for how long, and how it ended.

    ``method="auto"`` solves by an ordered list of attempts (:mod:`frpqp.plan.policy`); an
    explicit method and backend is a list of one. :attr:`Solution.attempts` keeps them all, the
    one that gave the answer last.

    Attributes
    ----------
    method : str
        The step: ``"central"``, ``"split"``, ...
    backend : str
        The QP backend(s) asked for (``"auto"``: DAQP while the QP fits dense storage, Clarabel
        beyond), and after ``->`` the one that solved the last QP.
    reason : str
        Why the policy tried it.
    seconds : float
        Wall time of the attempt.
    iterations : int
        QPs solved.
    outcome : str
        ``"certified"``, or why the solve moved on: ``"infeasible (separation): ..."``,
        ``"left: ..."`` (the attempt was in trouble and left early), ``"solver error: ..."``.
    """

    method: str
    backend: str
    reason: str
    seconds: float
    iterations: int
    outcome: str

    @property
    def certified(self) -> bool:
        """Whether this attempt gave the answer."""
        return self.outcome == "certified"


@dataclass(frozen=True, eq=False)
class Solution(Trajectory):
    """Certified FRP trajectories (see :class:`~frpqp.trajectory.Trajectory` for evaluation).

    Made by :func:`frpqp.solve` (or read by :func:`frpqp.io.load_solution`), not by hand.

    Attributes
    ----------
    problem : Problem
        The instance solved.
    coef : ndarray, shape (N, D, K+1)
        The solver's shifted-Legendre input coefficients in normalised time s = t / T.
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
    history : list of Iteration
        Per iteration of the attempt that gave the answer: ``cost``, ``violation``, ``certified``,
        ``rows``, ``pairs``, ``slack`` and ``rho`` (:class:`Iteration`; read back from a file, plain dicts).
    status : str
        ``"converged"`` (relative cost decrease below tol) or ``"max_iter"`` (best
        certified iterate after max_iter).
    solve_time : float
        Wall time of the solve (s).
    backend : str
        The QP backend that produced it.
    permutation : ndarray of int or None
        With goal assignment, ``final`` slot of each vehicle.
    attempts : tuple of Attempt
        What the solve tried, in order (methods, backends, seconds, why it moved on); the last
        one gave the answer. Empty for a solution read from a file.
    """

    certificate: Certificate = field(default=None)  # type: ignore[assignment]
    iterations: int = 0
    history: list[Iteration] | list[dict[str, Any]] = field(default_factory=list, repr=False)
    status: str = ""
    solve_time: float = 0.0
    backend: str = ""
    permutation: Any = None
    attempts: tuple[Attempt, ...] = field(default=(), repr=False)
