"""The answer of :func:`frpqp.solve`: certified trajectories and how they were found."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from .certificate import Certificate
from .problem import Problem  # noqa: F401  (named by the inherited annotations; pdoc resolves them here)
from .trajectory import Array, Trajectory  # noqa: F401

__all__ = ["Solution"]


@dataclass(frozen=True, eq=False)
class Solution(Trajectory):
    """Certified FRP trajectories (see :class:`~frpqp.trajectory.Trajectory` for evaluation).

    Attributes
    ----------
    accel_coeffs : ndarray, shape (N, D, K+1)
        ``a_i(t) = sum_k accel_coeffs[i, :, k] t**k``, t in seconds.
    pos_coeffs : ndarray, shape (N, D, K+3)
        ``p_i(t) = sum_k pos_coeffs[i, :, k] t**k``.
    cost : float
        J of the paper's eq. (7).
    certificate : Certificate
        What holds over all of [0, T]; ``certificate.holds`` is always true for a
        solution that :func:`frpqp.solve` returns.
    iterations : int
        SCP iterations (QPs solved).
    history : list of dict
        Per iteration: ``cost``, ``violation`` (worst ``eps - ||p_i - p_j||`` at the sample
        rows; <= 0 is feasible there), ``certified`` (None when not checked),
        ``rows`` (separation rows in the QP), ``slack`` and ``rho``.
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
