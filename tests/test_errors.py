"""Every bad input of the core gets a clear error, matched on its message."""

from __future__ import annotations

import numpy as np
import pytest

import frpqp
from frpqp.errors import (
    BackendError,
    BackendNotInstalledError,
    FrpqpError,
    InputError,
    SeparationError,
    ShapeError,
)

A = np.array([[0.0, 0.0], [20.0, 0.0], [0.0, 20.0]])
B = A + 5.0


def test_error_tree_subclasses_builtins():
    assert issubclass(InputError, ValueError) and issubclass(InputError, FrpqpError)
    assert issubclass(ShapeError, ValueError)
    assert issubclass(BackendNotInstalledError, ImportError)
    assert issubclass(frpqp.InfeasibleError, RuntimeError)


@pytest.mark.parametrize(
    "kwargs, exc, match",
    [
        (dict(initial=A, final=B[:2]), ShapeError, r"final: expected shape \(3, 2\) \(as initial\), got \(2, 2\)"),
        (dict(initial=A[0], final=B[0]), ShapeError, r"initial: p: expected shape \(N, D\), got \(2,\)"),
        (dict(initial=A, final=np.where(B == 5.0, np.nan, B)), InputError, r"final: p: contains NaN or inf"),
        (dict(initial=A, final=B, T=0.0), InputError, r"T: the duration must be positive, got 0"),
        (dict(initial=A, final=B, T=-3), InputError, r"T: the duration must be positive"),
        (dict(initial=A, final=B, T=np.inf), InputError, r"T: must be finite"),
        (dict(initial=A, final=B, eps=0.0), InputError, r"eps: the minimum separation must be positive"),
        (dict(initial=A, final=B, K=3), InputError, r"K: must be >= 4, got 3: each axis has 4 boundary conditions"),
        (dict(initial=A, final=B, K=4.5), InputError, r"K: expected an integer"),
        (dict(initial=A, final=B, W=[1.0, 0.0, 1.0]), InputError, r"W: weights must be positive"),
        (dict(initial=A, final=B, W=np.ones((2, 2))), ShapeError, r"W: expected a scalar, shape \(3,\) or \(3, 2\)"),
        (dict(initial=A, final=B, W=-1.0), InputError, r"W: weights must be positive"),
        (
            dict(initial=A, final=B, eps=25.0),
            SeparationError,
            r"initial: vehicles 0 and 1 are 20 apart, less than eps = 25",
        ),
        (
            dict(initial=A, final=np.array([[0.0, 0.0], [3.0, 0.0], [0.0, 20.0]])),
            SeparationError,
            r"final: vehicles 0 and 1 are 3 apart",
        ),
        (dict(initial=A, final=B, a_max=-1.0), InputError, r"a_max: must be positive"),
        (dict(initial=A, final=B, v_max="fast"), InputError, r"v_max: expected a number"),
        (dict(initial=A, final=B, regions=[(5, [0, 0], [1, 1])]), InputError, r"regions: vehicle 5 out of range"),
        (dict(initial=A, final=B, regions=[(0, [1, 1], [0, 0])]), InputError, r"every lower bound must be below"),
        (dict(initial=A, final=B, regions=[(0, [10, 10], [11, 11])]), InputError, r"vehicle 0 starts or ends outside"),
        (dict(initial=A, final=B, samples=1), InputError, r"samples: expected an integer >= 2"),
        (dict(initial="abc", final=B), InputError, r"initial: p: expected an array of numbers|initial: p"),
    ],
)
def test_bad_input(kwargs, exc, match):
    args = dict(T=30.0, eps=10.0)
    args.update(kwargs)
    with pytest.raises(exc, match=match):
        frpqp.solve(args.pop("initial"), args.pop("final"), **args)


def test_configuration_shapes():
    with pytest.raises(ShapeError, match=r"v: expected shape \(3, 2\) \(as p\), got \(3, 3\)"):
        frpqp.Configuration(A, v=np.zeros((3, 3)))
    with pytest.raises(InputError, match=r"a: contains NaN or inf"):
        frpqp.Configuration(A, a=np.full((3, 2), np.inf))


def test_unknown_backend_lists_known_ones():
    with pytest.raises(BackendError, match=r"unknown QP solver 'cplexx'; known: .*clarabel.*osqp"):
        frpqp.solve(A, B, T=30, eps=10, backend="cplexx")


def test_uninstalled_backend_says_how_to_install():
    import qpsolvers

    missing = next(s for s in ("gurobi", "mosek", "qpoases", "hpipm", "cvxopt") if s not in qpsolvers.available_solvers)
    with pytest.raises(BackendNotInstalledError, match=rf"backend '{missing}' is not installed: pip install \S+"):
        frpqp.solve(A, B, T=30, eps=10, backend=missing)


def test_bad_solver_options():
    with pytest.raises(InputError, match=r"max_iter: expected a positive integer"):
        frpqp.solve(A, B, T=30, eps=10, max_iter=0)
    with pytest.raises(InputError, match=r"tol: expected a relative tolerance in \(0, 1\)"):
        frpqp.solve(A, B, T=30, eps=10, tol=2.0)
    with pytest.raises(InputError, match=r"problem: expected a frpqp.Problem"):
        frpqp.solve_problem("not a problem")


def test_times_outside_horizon():
    sol = frpqp.solve(A, B, T=30, eps=10)
    with pytest.raises(InputError, match=r"t: times must lie in \[0, T\] = \[0, 30\]"):
        sol.position(31.0)
    with pytest.raises(InputError, match=r"t: contains NaN"):
        sol.velocity(np.nan)


def test_unknown_paper_formation():
    with pytest.raises(InputError, match=r"unknown formation 'hexagon'"):
        frpqp.paper.problem("line", "hexagon")
