"""Every bad input of the core gets a clear error, matched on its message."""

from __future__ import annotations

import ast
import importlib
import inspect
import pkgutil
from pathlib import Path

import numpy as np
import pytest

import frpqp
from frpqp import errors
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


# --------------------------------------------------------------------------- one home for the exception tree

PACKAGE = Path(frpqp.__file__).resolve().parent

#: Where users import each class today besides frpqp.errors (the same object, re-exported).
REEXPORTS = {
    "frpqp": [
        "FrpqpError",
        "InputError",
        "ShapeError",
        "SeparationError",
        "BackendError",
        "BackendNotInstalledError",
        "SolverError",
        "InfeasibleError",
    ],
    "frpqp.io": [
        "DocumentError",
        "DocumentNotFoundError",
        "LibraryDocumentError",
        "LibraryNotFoundError",
        "ExportError",
    ],
    "frpqp.io.document": ["DocumentError", "DocumentNotFoundError"],
    "frpqp.io.library": ["LibraryDocumentError", "LibraryNotFoundError"],
    "frpqp.io.pieces": ["ExportError"],
    "frpqp.hybrid.library": ["LibraryError"],
    "frpqp.hybrid.graph": ["UnreachableError"],
    "frpqp.units": ["UnitsError"],
    "frpqp.executors": ["ClusterError", "DaskNotInstalledError"],
    "frpqp.qp.select": ["BackendFallbackWarning"],
}


def _all_modules():
    for info in pkgutil.walk_packages([str(PACKAGE)], prefix="frpqp."):
        if not info.name.endswith(".__main__"):  # python -m frpqp.cli: importing it runs the command
            yield importlib.import_module(info.name)


def test_every_exception_class_is_defined_in_frpqp_errors():
    # Private ones (a leading underscore) are control flow caught in their own module:
    # cli._UsageError becomes exit 2 and one line, replan._OutOfTime ends a solve at its deadline.
    elsewhere = set()
    for module in _all_modules():
        for name, obj in vars(module).items():
            if isinstance(obj, type) and issubclass(obj, BaseException) and obj.__module__ == module.__name__:
                if module.__name__ != "frpqp.errors" and not name.startswith("_"):
                    elsewhere.add(f"{module.__name__}.{name}")
    assert not elsewhere, f"exception classes outside frpqp.errors: {sorted(elsewhere)}"
    defined = {
        name
        for name, obj in vars(errors).items()
        if isinstance(obj, type) and issubclass(obj, BaseException) and obj.__module__ == "frpqp.errors"
    }
    assert defined == {n for n in errors.__all__ if isinstance(getattr(errors, n), type)}


@pytest.mark.parametrize("module", sorted(REEXPORTS))
def test_exceptions_are_reexported_where_users_import_them(module):
    mod = importlib.import_module(module)
    for name in REEXPORTS[module]:
        assert getattr(mod, name) is getattr(errors, name), f"{module}.{name}"
        assert name in mod.__all__, f"{module}.__all__ lacks {name}"


def _raised_kinds() -> set[str]:
    """Every string given as ``kind=`` to InfeasibleError, or in a tuple a loop hands to it, in the package."""
    kinds = set()
    for path in PACKAGE.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "InfeasibleError":
                for kw in node.keywords:
                    if kw.arg == "kind" and isinstance(kw.value, ast.Constant):
                        kinds.add(kw.value.value)
                    elif kw.arg == "kind":
                        assert isinstance(kw.value, ast.Name), f"{path}: kind= neither a string nor a name"
            if isinstance(node, ast.AnnAssign) and "InfeasibleKind" in ast.unparse(node.annotation):
                kinds |= {
                    c.value
                    for c in ast.walk(node.value)
                    if isinstance(c, ast.Constant) and c.value in errors.INFEASIBLE_KINDS
                }
    return kinds


def test_infeasible_kind_names_every_value_raised_and_no_other():
    assert _raised_kinds() == set(errors.INFEASIBLE_KINDS)
    doc = (PACKAGE.parent / "docs" / "bad-inputs.md").read_text(encoding="utf-8")
    for kind in errors.INFEASIBLE_KINDS:
        assert f'`"{kind}"`' in doc, f"docs/bad-inputs.md does not document kind {kind!r}"
        assert f'``"{kind}"``' in inspect.getsource(errors), f"frpqp.errors does not document kind {kind!r}"
    with pytest.raises(ValueError, match=r"kind: expected one of \['separation'"):
        errors.InfeasibleError("x", kind="bogus")  # type: ignore[arg-type]
