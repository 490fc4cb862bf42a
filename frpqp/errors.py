"""Exception tree of frpqp: every exception and warning class of the package, in one place.

Every error raised on purpose by the package derives from :class:`FrpqpError`.
Subclasses also derive from the matching built-in, so callers may catch either
(``except ValueError`` keeps working for shape errors)::

    FrpqpError
    ├── InputError (ValueError)                 a value that cannot be right
    │   ├── ShapeError                          arrays whose shapes disagree
    │   ├── SeparationError                     an end configuration closer than eps
    │   ├── UnitsError                          numbers that cannot be metres and seconds
    │   ├── UnreachableError                    no path between two formations
    │   ├── ExportError                         an export the target cannot hold
    │   ├── LibraryError                        an invalid library or build argument
    │   └── DocumentError                       a document that breaks its schema
    │       ├── DocumentNotFoundError (FileNotFoundError)
    │       └── LibraryDocumentError (also LibraryError)
    │           └── LibraryNotFoundError (also DocumentNotFoundError)
    ├── BackendError (ValueError)               an unknown QP backend
    │   └── BackendNotInstalledError (ImportError)
    ├── SolverError (RuntimeError)              every QP backend of the chain failed
    ├── InfeasibleError (RuntimeError)          no certified solution; .kind says what fails
    ├── PlotDependencyError (ImportError)       a figure without matplotlib
    ├── DaskNotInstalledError (ImportError)     a Dask scheduler without Dask
    └── ClusterError (ConnectionError)          a Dask scheduler that is malformed or silent

    BackendFallbackWarning (UserWarning)        a backend failed and the next one took over

The modules that raise them re-export them where users import them
(``frpqp``, ``frpqp.io``, ``frpqp.units``, ``frpqp.executors``,
``frpqp.hybrid.library``, ``frpqp.hybrid.graph``, ``frpqp.qp.select``); this
module is where each is defined. docs/bad-inputs.md lists what raises which.
"""

from __future__ import annotations

from typing import Literal, get_args

__all__ = [
    "FrpqpError",
    "InputError",
    "ShapeError",
    "SeparationError",
    "UnitsError",
    "UnreachableError",
    "ExportError",
    "LibraryError",
    "DocumentError",
    "DocumentNotFoundError",
    "LibraryDocumentError",
    "LibraryNotFoundError",
    "BackendError",
    "BackendNotInstalledError",
    "SolverError",
    "InfeasibleError",
    "InfeasibleKind",
    "INFEASIBLE_KINDS",
    "PlotDependencyError",
    "DaskNotInstalledError",
    "ClusterError",
    "BackendFallbackWarning",
]


class FrpqpError(Exception):
    """Root of every error that frpqp raises on purpose."""


# --------------------------------------------------------------------------- bad input


class InputError(FrpqpError, ValueError):
    """An argument has a value that cannot be right (NaN, T <= 0, K < 4, ...)."""


class ShapeError(InputError):
    """Arrays whose shapes disagree; the message names the argument and both shapes."""


class SeparationError(InputError):
    """An initial or final configuration already violates the minimum separation."""


class UnitsError(InputError):
    """Valid numbers that cannot be metres and seconds (a move that needs over 1000 g)."""


class UnreachableError(InputError):
    """No sequence of feasible reconfigurations leads from one formation to the other."""


class ExportError(InputError):
    """An export that the target cannot hold (too many pieces for the firmware's memory).

    Parameters
    ----------
    message : str
        What cannot be held, and by how much.
    pieces : int
        Pieces tried last (a refit), or the pieces the trajectory needs (the memory).
    max_error : float
        Position error (m) they left.
    bytes_needed : int or None
        Bytes one Crazyflie would have to hold (memory errors only).
    bytes_available : int or None
        Bytes its trajectory memory holds (memory errors only).

    Attributes
    ----------
    pieces, max_error, bytes_needed, bytes_available
        As given.
    """

    def __init__(
        self,
        message: str,
        *,
        pieces: int,
        max_error: float,
        bytes_needed: int | None = None,
        bytes_available: int | None = None,
    ) -> None:
        super().__init__(message)
        self.pieces = pieces
        self.max_error = max_error
        self.bytes_needed = bytes_needed
        self.bytes_available = bytes_available


class LibraryError(InputError):
    """A library or its arguments are invalid; the message starts with the offending field."""


class DocumentError(InputError):
    """A document that cannot be read or does not follow its schema.

    Parameters
    ----------
    path : str
        JSON path of the offending field (``"$"`` for the whole document).
    message : str
        What is wrong with it.
    source : str or None
        The file it came from, if any.

    Attributes
    ----------
    path : str
        As given.
    source : str or None
        As given.
    """

    def __init__(self, path: str, message: str, source: str | None = None) -> None:
        self.path = path
        self.source = source
        where = f"{source}: " if source else ""
        super().__init__(f"{where}{path}: {message}")


class DocumentNotFoundError(DocumentError, FileNotFoundError):
    """The document's file does not exist."""


class LibraryDocumentError(DocumentError, LibraryError):
    """A library document that cannot be read or does not follow its schema (named by JSON path)."""


class LibraryNotFoundError(LibraryDocumentError, DocumentNotFoundError):
    """A library file that does not exist."""


# --------------------------------------------------------------------------- solving


class BackendError(FrpqpError, ValueError):
    """A QP backend name that frpqp does not know."""


class BackendNotInstalledError(BackendError, ImportError):
    """A known QP backend whose Python package is not installed."""


class SolverError(FrpqpError, RuntimeError):
    """A QP backend failed (raised, or returned no usable point)."""


InfeasibleKind = Literal["separation", "obstacle", "speed", "accel", "region", "limits", "max_iter", "fallback"]
"""What an :class:`InfeasibleError` says fails.

``"separation"``
    two vehicles stay closer than eps (``.pair``, ``.time``, ``.violation``), or no
    QP of the loop had a solution at all;
``"obstacle"``
    a vehicle stays inside a keep-out obstacle (``.vehicle``, ``.obstacle``);
``"speed"``, ``"accel"``
    a vehicle exceeds ``v_max`` or ``a_max`` (``.vehicle``, ``.time``, ``.violation``),
    also when :func:`frpqp.units.check_units` shows no trajectory can meet it;
``"region"``
    a vehicle leaves its region (``.vehicle``);
``"limits"``
    the speed, acceleration and region bounds cannot all hold at the sample times
    (a QP with those rows only is infeasible), or a time-scaled minimum-time
    solution does not hold;
``"max_iter"``
    the loop ran out of iterations while the closest iterate broke none of the
    above by itself (its certificate is in the message);
``"fallback"``
    :func:`frpqp.replan` found no certified plan in time and no certified brake
    and hold from the measured state either.
"""

INFEASIBLE_KINDS: tuple[str, ...] = get_args(InfeasibleKind)


class InfeasibleError(FrpqpError, RuntimeError):
    """No certified solution was found.

    Parameters
    ----------
    message : str
        The diagnosis in words: what fails, where, when, by how much, and what to relax.
    kind : InfeasibleKind
        One of :data:`INFEASIBLE_KINDS` (see :data:`InfeasibleKind`).
    pair : tuple of int or None
        The pair (i, j) with the worst separation violation.
    vehicle : int or None
        The vehicle of a limit, region or obstacle failure.
    time : float or None
        Physical time (seconds) of the worst violation.
    violation : float
        How much is left: ``eps - min_separation`` for a separation failure, or
        the excess over a limit or region bound; NaN when unknown.
    solution : object or None
        The best uncertified iterate (a :class:`~frpqp.trajectory.Trajectory` or
        :class:`~frpqp.Solution`), for inspection; never a certified answer.
    obstacle : int or None
        The obstacle (index in ``problem.obstacles``) of an obstacle failure.

    Attributes
    ----------
    kind, pair, vehicle, time, violation, solution, obstacle
        As given.
    """

    def __init__(
        self,
        message: str,
        *,
        kind: InfeasibleKind = "separation",
        pair: tuple[int, int] | None = None,
        vehicle: int | None = None,
        time: float | None = None,
        violation: float = float("nan"),
        solution: object | None = None,
        obstacle: int | None = None,
    ) -> None:
        if kind not in INFEASIBLE_KINDS:
            raise ValueError(f"kind: expected one of {list(INFEASIBLE_KINDS)}, got {kind!r}")
        super().__init__(message)
        self.kind: InfeasibleKind = kind
        self.pair = pair
        self.vehicle = vehicle
        self.time = time
        self.violation = violation
        self.solution = solution
        self.obstacle = obstacle


# --------------------------------------------------------------------------- optional packages, clusters


class PlotDependencyError(FrpqpError, ImportError):
    """A figure was asked for and matplotlib is not installed (``pip install 'frpqp[plot]'``)."""


class DaskNotInstalledError(FrpqpError, ImportError):
    """Dask distributed is asked for but not installed."""


class ClusterError(FrpqpError, ConnectionError):
    """A Dask scheduler address that is malformed or cannot be reached."""


# --------------------------------------------------------------------------- warnings


class BackendFallbackWarning(UserWarning):
    """A QP backend failed mid-iteration and the next installed one took over."""
