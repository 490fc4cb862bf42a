"""The iteration's settings: :class:`SCPOptions`, the solver options and the loop's two hooks.

:func:`frpqp.plan.scp.run_scp` takes them (:mod:`frpqp.plan.scp` is where they are read).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

from ..arrays import Array
from ..options import SolverOptions
from ..qp import QPBackend
from ..trajectory import Trajectory

__all__ = ["SCPOptions"]


@dataclass(frozen=True, init=False)
class SCPOptions:
    """Settings of the iteration: the solver options (:class:`~frpqp.options.SolverOptions`) and two hooks.

    ``backend``, ``tol``, ``max_iter`` and ``method`` are defined and checked once, in
    :class:`~frpqp.options.SolverOptions`; here they are read through from :attr:`solver`.
    ``SCPOptions(method="split")`` is short for ``SCPOptions(SolverOptions(method="split"))``,
    and with both a ``solver`` and one of its fields, the field replaces the solver's.

    Parameters
    ----------
    solver : SolverOptions, optional
        The QP backend(s), the stopping tolerance, the QPs at most and the step (default
        ``SolverOptions()``). ``backend`` may also be a :class:`~frpqp.qp.QPBackend` instance or
        a sequence of names and instances: after a failure the next one takes over (with a
        warning); a single name also brings the other installed persistent backends as
        fallbacks; ``"auto"``: see :mod:`frpqp.plan.policy`. ``method``: ``"auto"`` or a
        registered step (:data:`frpqp.plan.step.STEPS`): "central", one QP over all vehicles,
        solved by ``backend``; "split", one QP per vehicle with every separation half-space
        split at the pair's midpoint (:class:`~frpqp.plan.split.SplitStep`); "auto": the ordered
        attempts of :func:`frpqp.plan.policy.attempts`.
    backend, tol, max_iter, method : optional
        Fields of ``solver`` given on their own (checked by :class:`~frpqp.options.SolverOptions`).
    callback : callable, optional
        Called as ``callback(iteration, trajectory)`` after every QP, before its iterate is
        examined (for progress displays, tests, and hooks that end the solve by raising); its
        return value is ignored.
    start : ndarray, shape (N, D, K+1), optional
        Input coefficients (normalised time) of a warm start, e.g. the rest of a plan being
        replanned: corrected to the boundary conditions (minimum energy), it is the first
        linearisation point instead of the unconstrained optimum.

    Raises
    ------
    InputError
        A field of the solver options out of range (as :class:`~frpqp.options.SolverOptions`).
    TypeError
        ``solver`` not a :class:`~frpqp.options.SolverOptions`.
    """

    solver: SolverOptions
    callback: Callable[[int, Trajectory], object] | None
    start: Array | None

    def __init__(
        self,
        solver: SolverOptions | None = None,
        *,
        backend: str | QPBackend | tuple[str | QPBackend, ...] | None = None,
        tol: float | None = None,
        max_iter: int | None = None,
        method: str | None = None,
        callback: Callable[[int, Trajectory], object] | None = None,
        start: Array | None = None,
    ) -> None:
        if solver is None:
            solver = SolverOptions()
        elif not isinstance(solver, SolverOptions):
            raise TypeError(f"solver: expected a frpqp.options.SolverOptions, got {type(solver).__name__}")
        fields: dict[str, Any] = {"backend": backend, "tol": tol, "max_iter": max_iter, "method": method}
        given = {k: v for k, v in fields.items() if v is not None}
        object.__setattr__(self, "solver", replace(solver, **given) if given else solver)
        object.__setattr__(self, "callback", callback)
        object.__setattr__(self, "start", start)

    @property
    def backend(self) -> Any:
        """The QP backend(s) (:attr:`frpqp.options.SolverOptions.backend`)."""
        return self.solver.backend

    @property
    def tol(self) -> float:
        """The relative cost decrease that stops (:attr:`frpqp.options.SolverOptions.tol`)."""
        return self.solver.tol

    @property
    def max_iter(self) -> int:
        """QPs at most, per attempt (:attr:`frpqp.options.SolverOptions.max_iter`)."""
        return self.solver.max_iter

    @property
    def method(self) -> str:
        """The step of each iteration (:attr:`frpqp.options.SolverOptions.method`)."""
        return self.solver.method
