"""The solver options, once: ``backend``, ``tol``, ``max_iter``, ``method``, checked where they are made.

:func:`frpqp.solve`, :func:`frpqp.solve_problem` and :func:`frpqp.hybrid.library.build_library`
take them as keywords and make one :class:`SolverOptions` (so the same value is refused the
same way, with the same message, everywhere); the iteration's own settings
(:class:`frpqp.plan.scp.SCPOptions`) are built from it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .errors import InputError
from .numbers import integer, number

__all__ = ["SolverOptions"]

#: The keywords a :class:`SolverOptions` is made of, as :func:`frpqp.solve` takes them.
FIELDS = ("backend", "tol", "max_iter", "method")


@dataclass(frozen=True)
class SolverOptions:
    """How a solve runs.

    Parameters
    ----------
    backend : str or tuple of str, default "auto"
        QP backend, or a chain tried in turn (checked when the solve makes it:
        :class:`~frpqp.errors.BackendError` names the installed ones).
    tol : float, default 1e-4
        Relative cost decrease, in (0, 1), below which a certified iterate stops the iteration.
    max_iter : int, default 100
        QPs at most (>= 1).
    method : str, default "auto"
        The step of each iteration (checked against the registered steps when the solve runs).

    Raises
    ------
    InputError
        ``tol`` outside (0, 1), or ``max_iter`` not a positive integer.
    """

    backend: Any = "auto"
    tol: float = 1e-4
    max_iter: int = 100
    method: str = "auto"

    def __post_init__(self) -> None:
        max_iter = integer(self.max_iter, "max_iter", "a positive integer")
        if max_iter < 1:
            raise InputError(f"max_iter: expected a positive integer, got {max_iter!r}")
        tol = number(self.tol, "tol")
        if not 0 < tol < 1:
            raise InputError(f"tol: expected a relative tolerance in (0, 1), got {tol}")
        object.__setattr__(self, "max_iter", max_iter)
        object.__setattr__(self, "tol", tol)

    @classmethod
    def take(cls, keywords: dict[str, Any]) -> SolverOptions:
        """The options among ``keywords`` (a dict of :func:`frpqp.solve`'s keywords), removed from it.

        Parameters
        ----------
        keywords : dict
            Keywords of a solve; ``backend``, ``tol``, ``max_iter`` and ``method`` are popped
            from it (the others stay), the missing ones take their defaults.
        """
        return cls(**{name: keywords.pop(name) for name in FIELDS if name in keywords})

    def keywords(self) -> dict[str, Any]:
        """The four options as keywords of :func:`frpqp.solve` and :func:`frpqp.solve_problem`."""
        return {name: getattr(self, name) for name in FIELDS}
