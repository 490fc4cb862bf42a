"""Exception tree of frpqp.

Every error raised on purpose by the package derives from :class:`FrpqpError`.
Subclasses also derive from the matching built-in, so callers may catch either
(``except ValueError`` keeps working for shape errors).
"""

from __future__ import annotations

__all__ = [
    "FrpqpError",
    "InputError",
    "ShapeError",
    "SeparationError",
    "BackendError",
    "BackendNotInstalledError",
    "SolverError",
    "InfeasibleError",
    "PlotDependencyError",
]


class FrpqpError(Exception):
    """Root of every error that frpqp raises on purpose."""


class InputError(FrpqpError, ValueError):
    """An argument has a value that cannot be right (NaN, T <= 0, K < 4, ...)."""


class ShapeError(InputError):
    """Arrays whose shapes disagree; the message names the argument and both shapes."""


class SeparationError(InputError):
    """An initial or final configuration already violates the minimum separation."""


class BackendError(FrpqpError, ValueError):
    """A QP backend name that frpqp does not know."""


class BackendNotInstalledError(BackendError, ImportError):
    """A known QP backend whose Python package is not installed."""


class SolverError(FrpqpError, RuntimeError):
    """A QP backend failed (raised, or returned no usable point)."""


class PlotDependencyError(FrpqpError, ImportError):
    """A figure was asked for and matplotlib is not installed (``pip install 'frpqp[plot]'``)."""


class InfeasibleError(FrpqpError, RuntimeError):
    """No certified solution was found.

    Attributes
    ----------
    pair : tuple of int or None
        The pair (i, j) with the worst separation violation, if the separation
        is what fails.
    time : float or None
        Physical time (seconds) of the worst violation.
    violation : float
        How much is left: ``eps - min_separation`` for a separation failure, or
        the excess over a limit or region bound.
    kind : str
        ``"separation"``, ``"speed"``, ``"accel"``, ``"region"`` or ``"obstacle"``.
    vehicle : int or None
        The vehicle of a limit, region or obstacle failure.
    obstacle : int or None
        The obstacle (index in ``problem.obstacles``) of an obstacle failure.
    solution : object or None
        The best uncertified iterate, for inspection (never a certified answer).
    """

    def __init__(
        self,
        message: str,
        *,
        kind: str = "separation",
        pair: tuple[int, int] | None = None,
        vehicle: int | None = None,
        time: float | None = None,
        violation: float = float("nan"),
        solution: object | None = None,
        obstacle: int | None = None,
    ) -> None:
        super().__init__(message)
        self.kind = kind
        self.pair = pair
        self.vehicle = vehicle
        self.time = time
        self.violation = violation
        self.solution = solution
        self.obstacle = obstacle
