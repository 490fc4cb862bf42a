"""What every step of the iteration offers the loop, and the records the loop keeps of its iterates.

A step turns the rows linearised at ``z_lin`` into the next iterate. The loop
(:mod:`frpqp.plan.scp`) talks to every step through :class:`Step` only; the steps are
registered by name in :data:`STEPS` (``method=`` of :func:`frpqp.solve` names one):
``"central"`` (:class:`~frpqp.plan.central.CentralStep`), ``"split"``
(:class:`~frpqp.plan.split.SplitStep`), and any other that registers itself with
:func:`register_step`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

from ..arrays import Array

if TYPE_CHECKING:
    from ..solution import Certificate
    from .certificate import Checks
    from .options import SCPOptions
    from .rows import Rows
    from .screening import Screen
    from .variables import Variables

__all__ = ["Step", "StepFactory", "STEPS", "register_step", "Examined"]


class Step(Protocol):
    """One step of the sequential convexification: the rows at ``z_lin`` in, the next iterate out.

    Attributes
    ----------
    name : str
        What :attr:`Solution.backend <frpqp.solution.Solution.backend>` reports (e.g. the QP backend).
    spread : tuple of float
        Moving rows per dip, in grid steps around it (:mod:`frpqp.plan.rows`).
    supports_soc : bool
        Speed and acceleration bounds may come as exact cones (:attr:`Rows.soc`).
    rejects_steps : bool
        The loop rejects a step from a grid-feasible point to an infeasible one caused by pairs
        without rows, and linearises the same point again with their rows.
    penalty_factor : float
        The slack penalty grows by this factor while slacks stay positive.
    penalty_capped : bool
        At the largest penalty the iteration goes on (True) or, after a few iterations, ends (False).
    """

    @property
    def name(self) -> str:
        """What the solution reports as its backend."""

    @property
    def spread(self) -> tuple[float, ...]:
        """Moving rows per dip, in grid steps around it."""

    @property
    def supports_soc(self) -> bool:
        """Whether limits may come as exact cones."""

    @property
    def rejects_steps(self) -> bool:
        """Whether the loop rejects steps that bring pairs without rows near."""

    @property
    def penalty_factor(self) -> float:
        """How much the slack penalty grows while slacks stay positive."""

    @property
    def penalty_capped(self) -> bool:
        """Whether the iteration goes on at the largest penalty."""

    def reset(self, rows: Rows) -> None:
        """The rows' pattern changed (rows or pairs were added).

        Parameters
        ----------
        rows : Rows
            The QP's rows, after the change.
        """

    def solve(self, rows: Rows, z_lin: Array, moving: Array, rho: float) -> tuple[Array, float]:
        """The next iterate (N, D, nz) from the rows linearised at ``z_lin``, and its largest slack.

        Parameters
        ----------
        rows : Rows
            The QP's rows.
        z_lin : ndarray, shape (N, D, nz)
            The iterate the rows are linearised at.
        moving : ndarray, shape (P_rows, n_moving)
            The moving rows' normalised times.
        rho : float
            The penalty on the slacks.
        """

    def observe(self, screen: Screen) -> None:
        """What the grid saw of the step's last iterate (an iterate that goes on).

        Parameters
        ----------
        screen : Screen
            The grid's view of the last iterate (:meth:`frpqp.plan.screening.Grid.screen`).
        """


#: How a step is made: ``factory(variables, options)``, the solve's
#: :class:`~frpqp.plan.options.SCPOptions` (its ``backend``, ``max_iter``, ...).
StepFactory = Callable[["Variables", "SCPOptions"], Step]

#: The steps by method name.
STEPS: dict[str, StepFactory] = {}


def register_step(name: str, factory: StepFactory) -> None:
    """Make ``method=name`` solve with the steps ``factory(variables, options)`` makes.

    Parameters
    ----------
    name : str
        The method's name (``method=name``).
    factory : callable
        ``factory(variables, options)`` makes the step of a solve from its free coefficients and
        its :class:`~frpqp.plan.options.SCPOptions`.
    """
    STEPS[name] = factory


@dataclass(frozen=True)
class Examined:
    """What the loop learnt of an iterate: certified (a candidate answer) or screened on the grid.

    Attributes
    ----------
    holds : bool or None
        The certificate's verdict; None when the iterate was only screened.
    certificate : Certificate or None
        The exact certificate (candidate answers only).
    checks : Checks or None
        Every pair's checks of a certified iterate that failed yet is feasible on the grid.
    pairs : ndarray (P, 2)
        The pairs that may come near at the iterate.
    screen : Screen
        The grid's screen of those pairs (the previous one for an iterate that holds).
    moving : ndarray (P_rows, n_moving)
        The moving-row times for the next QP.
    violation : float
        The violation left (see :class:`~frpqp.solution.Iteration`).
    """

    holds: bool | None
    certificate: Certificate | None
    checks: Checks | None
    pairs: Array
    screen: Screen
    moving: Array
    violation: float
