"""Every public function of frpqp documents each of its parameters (numpydoc).

After python-control's ``control/tests/docstrings_test.py``: the public API is every name in
the ``__all__`` of every module of frpqp (:data:`PUBLIC`: the package walked), each function,
each class (its constructor's parameters, under "Parameters" or "Attributes") and each public
method of a class; a parameter counts as documented when a ``name : type`` line (or
``a, b : type``) under "Parameters", "Other Parameters" or "Attributes" names it.

:data:`UNDOCUMENTED` lists the callables that do not yet: each is an expected failure that
must fail (strict), so documenting one fails the test until it leaves the list, and the list
only shrinks.
"""

from __future__ import annotations

import importlib
import inspect
import re

import pytest


def _walk() -> list[str]:
    import pkgutil

    import frpqp

    names = [m.name for m in pkgutil.walk_packages(frpqp.__path__, "frpqp.") if not m.name.endswith("__main__")]
    return ["frpqp", *sorted(names)]


PUBLIC = _walk()

_SECTION = re.compile(
    r"^(Parameters|Other Parameters|Attributes)\n-{3,}\n(.*?)(?=^\S[^\n]*\n-{3,}\n|\Z)",
    re.M | re.S,
)


def documented(doc: str | None) -> set[str]:
    """The names a numpydoc docstring documents under its parameter-like sections."""
    names = set()
    for match in _SECTION.finditer(inspect.cleandoc(doc or "")):
        for line in match.group(2).splitlines():
            if line and not line[0].isspace():
                names |= {n.strip().lstrip("*") for n in line.split(" : ")[0].split(",")}
    return names


def _parameters(fn) -> list[str]:
    try:
        sig = inspect.signature(fn)
    except (TypeError, ValueError):  # builtins without a signature
        return []
    return [p.name for p in sig.parameters.values() if p.name not in ("self", "cls") and not p.name.startswith("_")]


def _public():
    seen = set()
    for modname in PUBLIC:
        module = importlib.import_module(modname)
        for name in getattr(module, "__all__", ()):
            obj = getattr(module, name)
            if not (inspect.isfunction(obj) or inspect.isclass(obj)) or id(obj) in seen:
                continue
            seen.add(id(obj))
            qual = f"{obj.__module__}.{obj.__qualname__}"
            if inspect.isclass(obj):
                if issubclass(obj, BaseException) and "__init__" not in vars(obj):
                    continue  # the built-in's message argument
                if getattr(obj, "_is_protocol", False):
                    for mname, method in vars(obj).items():
                        if inspect.isfunction(method) and not mname.startswith("_"):
                            yield f"{qual}.{mname}", method, method.__doc__
                    continue  # a Protocol has no constructor of its own
                yield qual, obj, obj.__doc__
                for mname, method in vars(obj).items():
                    if inspect.isfunction(method) and not mname.startswith("_"):
                        yield f"{qual}.{mname}", method, method.__doc__
            else:
                yield qual, obj, obj.__doc__


CASES = sorted(_public(), key=lambda c: c[0])


#: Not documented yet (each one an expected failure, strict): this list only shrinks.
UNDOCUMENTED: set[str] = {
    "frpqp.plan.assignment.assign_goals",
    "frpqp.plan.central.CentralStep.observe",
    "frpqp.plan.central.CentralStep.reset",
    "frpqp.plan.central.CentralStep.solve",
    "frpqp.plan.certificate.Extremum",
    "frpqp.plan.certificate.check_all",
    "frpqp.plan.certificate.obstacle_dips",
    "frpqp.plan.certificate.pair_dips",
    "frpqp.plan.certificate.separation_series",
    "frpqp.plan.certificate.summarise",
    "frpqp.plan.consensus.ConsensusStep",
    "frpqp.plan.consensus.ConsensusStep.observe",
    "frpqp.plan.consensus.ConsensusStep.reset",
    "frpqp.plan.consensus.ConsensusStep.solve",
    "frpqp.plan.consensus.slack_prox",
    "frpqp.plan.diagnosis.diagnose",
    "frpqp.plan.geometry.geometry",
    "frpqp.plan.geometry.obstacle_normals",
    "frpqp.plan.geometry.scaled_series",
    "frpqp.plan.incremental.Incremental.certify",
    "frpqp.plan.incremental.Incremental.screen_near",
    "frpqp.plan.incremental.moved",
    "frpqp.plan.policy.Plan.runs_after",
    "frpqp.plan.policy.attempts",
    "frpqp.plan.policy.backend_label",
    "frpqp.plan.policy.is_auto",
    "frpqp.plan.rows.Rows.add",
    "frpqp.plan.rows.Rows.add_obstacle_pairs",
    "frpqp.plan.rows.Rows.add_pairs",
    "frpqp.plan.rows.Rows.follow_obstacles",
    "frpqp.plan.rows.Rows.index_of",
    "frpqp.plan.rows.Rows.matrix",
    "frpqp.plan.rows.Rows.normals",
    "frpqp.plan.rows.Rows.obstacle_rows",
    "frpqp.plan.rows.Rows.pair_sum_base",
    "frpqp.plan.rows.Rows.separation",
    "frpqp.plan.rows.base.Block",
    "frpqp.plan.rows.base.RowKind",
    "frpqp.plan.rows.base.RowKind.add",
    "frpqp.plan.rows.base.RowKind.block",
    "frpqp.plan.rows.base.RowKind.values",
    "frpqp.plan.rows.base.sample_times",
    "frpqp.plan.rows.limits.LimitRows",
    "frpqp.plan.rows.limits.LimitRows.block",
    "frpqp.plan.rows.limits.LimitRows.cones",
    "frpqp.plan.rows.obstacles.ObstacleRows",
    "frpqp.plan.rows.obstacles.ObstacleRows.add",
    "frpqp.plan.rows.obstacles.ObstacleRows.add_pairs",
    "frpqp.plan.rows.obstacles.ObstacleRows.block",
    "frpqp.plan.rows.obstacles.ObstacleRows.follow",
    "frpqp.plan.rows.obstacles.ObstacleRows.rows_at",
    "frpqp.plan.rows.obstacles.ObstacleRows.values",
    "frpqp.plan.rows.regions.RegionRows",
    "frpqp.plan.rows.regions.RegionRows.block",
    "frpqp.plan.rows.separation.SeparationRows",
    "frpqp.plan.rows.separation.SeparationRows.add_pairs",
    "frpqp.plan.rows.separation.SeparationRows.block",
    "frpqp.plan.rows.separation.SeparationRows.index_of",
    "frpqp.plan.rows.separation.SeparationRows.normals",
    "frpqp.plan.rows.separation.SeparationRows.pair_sum_base",
    "frpqp.plan.rows.separation.SeparationRows.separation",
    "frpqp.plan.rows.separation.SeparationRows.values",
    "frpqp.plan.scp.run_scp",
    "frpqp.plan.screening.Grid.positions",
    "frpqp.plan.screening.Grid.screen",
    "frpqp.plan.split.SplitStep",
    "frpqp.plan.split.SplitStep.observe",
    "frpqp.plan.split.SplitStep.reset",
    "frpqp.plan.split.SplitStep.solve",
    "frpqp.plan.step.Step.observe",
    "frpqp.plan.step.Step.reset",
    "frpqp.plan.step.Step.solve",
    "frpqp.plan.step.register_step",
    "frpqp.plan.variables.Variables",
    "frpqp.plan.variables.Variables.base_accel",
    "frpqp.plan.variables.Variables.base_velocity",
    "frpqp.plan.variables.Variables.coef",
    "frpqp.plan.variables.Variables.cost",
    "frpqp.plan.variables.Variables.perturbed_start",
    "frpqp.plan.variables.Variables.project",
    "frpqp.plan.variables.Variables.series",
    "frpqp.plan.variables.Variables.tie_direction",
    "frpqp.poly.affine_composition",
    "frpqp.poly.bounds",
    "frpqp.poly.derivative",
    "frpqp.poly.extrema",
    "frpqp.poly.horner",
    "frpqp.poly.legendre_affine",
    "frpqp.poly.legendre_to_monomial",
    "frpqp.poly.poly_norm_min",
    "frpqp.poly.real_roots",
    "frpqp.poly.squared_norm",
    "frpqp.poly.stacked_squares",
    "frpqp.poly.to_monomial",
}


def test_the_walk_finds_the_api():
    names = {q for q, _, _ in CASES}
    assert {"frpqp.api.solve", "frpqp.api.solve_problem", "frpqp.io.library.load_library"} <= names
    assert {"frpqp.plan.scp.run_scp", "frpqp.qp.select.auto_backend", "frpqp.poly.horner"} <= names
    assert len(CASES) > 350
    assert UNDOCUMENTED <= names, f"UNDOCUMENTED names callables that are gone: {sorted(UNDOCUMENTED - names)}"


def _case(qual, obj, doc):
    marks = [pytest.mark.xfail(strict=True, reason="not documented yet")] if qual in UNDOCUMENTED else []
    return pytest.param(qual, obj, doc, id=qual, marks=marks)


@pytest.mark.parametrize("qual, obj, doc", [_case(*c) for c in CASES])
def test_every_parameter_is_documented(qual, obj, doc):
    assert doc, f"{qual} has no docstring"
    missing = [p for p in _parameters(obj) if p not in documented(doc)]
    assert not missing, f"{qual} does not document {missing} (numpydoc 'Parameters' or 'Attributes')"


def test_documented_reads_numpydoc():
    doc = """Summary.

    Parameters
    ----------
    a, b : int
        Two.
    *args : float
    c

    Returns
    -------
    d : float
    """
    assert documented(doc) == {"a", "b", "args", "c"}
