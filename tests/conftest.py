"""Shared test problems."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import pytest  # noqa: E402

import frpqp  # noqa: E402
from frpqp import paper  # noqa: E402


@pytest.fixture(scope="session")
def paper_solutions() -> dict[tuple[str, str], frpqp.Solution]:
    """The paper's four reconfigurations, solved once with the default backend."""
    return {(a, b): frpqp.solve_problem(paper.problem(a, b)) for a, b in paper.reconfigurations()}


# ---- the planning layer's pieces (tests of frpqp/plan/ and frpqp/qp/ modules) ----------------


def small_problem(**kw: object) -> frpqp.Problem:
    """Three vehicles in the plane whose straight paths meet near the middle (K = 5), with any extra keywords."""
    import numpy as np

    start = np.array([[0.0, 0.0], [10.0, 0.5], [5.0, 8.0]])
    goal = np.array([[10.0, 0.0], [0.0, 0.5], [5.5, -8.0]])
    args: dict[str, object] = dict(initial=start, final=goal, T=20.0, eps=3.0, K=5)
    args.update(kw)
    return frpqp.Problem(**args)  # type: ignore[arg-type]


class Pieces:
    """A problem's variables, grid and a random iterate pair (z_lin linearised at, z evaluated at)."""

    def __init__(self, problem: frpqp.Problem, seed: int = 0) -> None:
        import numpy as np

        from frpqp.plan.screening import Grid
        from frpqp.plan.variables import Variables

        self.problem = problem
        self.var = var = Variables(problem)
        self.grid = Grid(problem, var.basis, var.c_part, 4 * (problem.n_samples + 1) + 1)
        rng = np.random.default_rng(seed)
        self.z_lin = 0.3 * rng.normal(size=var.shape)
        self.z = 0.3 * rng.normal(size=var.shape)
        self.rng = rng

    def trajectory(self, z: object) -> object:
        """The trajectories of free coefficients z."""
        from frpqp.trajectory import Trajectory

        return Trajectory(self.problem, self.var.coef(z))

    def x(self, rows: object, slack: float = 0.0) -> object:
        """The QP variables for iterate z: free coefficients, then every slack at ``slack``."""
        import numpy as np

        return np.concatenate([self.z.ravel(), np.full(rows.n_slacks, slack)])  # type: ignore[attr-defined]


@pytest.fixture
def pieces() -> Pieces:
    """The pieces of :func:`small_problem`."""
    return Pieces(small_problem())


@pytest.fixture
def make_pieces() -> type[Pieces]:
    """Pieces of any problem: ``make_pieces(problem, seed=0)``."""
    return Pieces
