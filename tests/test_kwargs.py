"""Every public callable that takes ``**kwargs`` says where they go and refuses an unknown one.

After python-control's ``control/tests/kwargs_test.py``: the walk of tests/test_docstrings.py
(every name in every module's ``__all__``) finds each function, constructor and method with a
``**`` parameter. Each must document it (a ``**name`` entry under "Parameters" that names where
the keywords go) and be in :data:`CALLS`, a call that passes one unknown keyword and must raise
a TypeError naming it, before any work is done; so a new ``**kwargs`` needs a row here.
"""

from __future__ import annotations

import inspect
import re

import numpy as np
import pytest
from test_docstrings import CASES

import frpqp
from frpqp import paper

BAD = "not_a_keyword"
START = np.array([[0.0, 0.0], [20.0, 0.0]])


def _plan():
    return frpqp.solve(START, START[::-1], T=20, eps=5)


def _library():
    from frpqp.paper.run import paper_library

    return paper_library([("line", "diamond")])


def _qp(name):
    from frpqp.qp import make_backend

    return lambda **kw: make_backend(name, **kw)


#: One call per callable with ``**kwargs``, given the keywords to pass.
CALLS = {
    "frpqp.hybrid.mintime.solve_min_time": lambda **kw: frpqp.solve_min_time(START, START[::-1], 5.0, v_max=2.0, **kw),
    "frpqp.hybrid.replan.replan": lambda **kw: frpqp.replan(_plan(), 5.0, **kw),
    "frpqp.hybrid.inflight.simulate_inflight": lambda **kw: __import__(
        "frpqp.hybrid.inflight", fromlist=["simulate_inflight"]
    ).simulate_inflight(_plan(), (), **kw),
    "frpqp.hybrid.batch.simulate_batch": lambda **kw: __import__(
        "frpqp.hybrid.batch", fromlist=["simulate_batch"]
    ).simulate_batch(_library(), ["line", "diamond"], [0], **kw),
    "frpqp.instances.swarm.protocol_problem": lambda **kw: frpqp.instances.protocol_problem(4, 5.0, 0, **kw),
    "frpqp.paper.instance.problem": lambda **kw: paper.problem("line", "diamond", **kw),
    "frpqp.paper.experiment": lambda **kw: paper.experiment(**kw),
    "frpqp.paper.run.paper_library": lambda **kw: __import__(
        "frpqp.paper.run", fromlist=["paper_library"]
    ).paper_library([("line", "diamond")], **kw),
    "frpqp.problem.Problem.replace": lambda **kw: paper.problem("line", "diamond").replace(**kw),
    "frpqp.qp.make_backend": _qp("osqp"),
    "frpqp.qp.auto.AutoBackend": _qp("auto"),
    "frpqp.qp.clarabel_.ClarabelBackend": _qp("clarabel"),
    "frpqp.qp.daqp_.DAQPBackend": _qp("daqp"),
    "frpqp.qp.osqp_.OSQPBackend": _qp("osqp"),
}

#: Callables whose keywords go on to another package that checks them itself, and why.
PASSED_ON = {
    "frpqp.qp.generic.QpsolversBackend": "qpsolvers hands them to the named solver, whose own keywords they are",
}


def _var_keyword(obj):
    try:
        params = inspect.signature(obj).parameters.values()
    except (TypeError, ValueError):
        return None
    return next((p.name for p in params if p.kind is p.VAR_KEYWORD), None)


KWARGS = sorted((q, obj, doc, name) for q, obj, doc in CASES if (name := _var_keyword(obj)) is not None)


def test_the_walk_finds_the_kwargs():
    found = {q for q, *_ in KWARGS}
    assert {"frpqp.qp.make_backend", "frpqp.hybrid.replan.replan", "frpqp.paper.instance.problem"} <= found
    assert set(CALLS) | set(PASSED_ON) == found, "a callable with **kwargs needs a row in CALLS (or PASSED_ON)"


@pytest.mark.parametrize("qual, obj, doc, name", KWARGS, ids=[k[0] for k in KWARGS])
def test_kwargs_are_documented_with_where_they_go(qual, obj, doc, name):
    text = inspect.cleandoc(doc or "")
    entry = re.search(rf"^(?:\S.*, )?\*\*{name}\b.*?\n((?:[ \t]+\S.*\n?)+)", text, re.M)
    assert entry, f"{qual}: no '**{name}' entry in its Parameters"
    assert re.search(r":(func|class|meth):|``\w|qpsolvers|clarabel|OSQP|daqp", entry.group(1)), (
        f"{qual}: the '**{name}' entry does not say where the keywords go"
    )


@pytest.mark.parametrize("qual", sorted(CALLS))
def test_an_unknown_keyword_is_a_type_error_that_names_it(qual):
    with pytest.raises(TypeError, match=BAD):
        CALLS[qual](**{BAD: 1})


@pytest.mark.parametrize(
    "name, settings",
    [("osqp", {"eps_abs": 1e-8, "max_iter": 50}), ("clarabel", {"tol_gap_abs": 1e-12}), ("daqp", {}), ("auto", {})],
)
def test_the_solvers_own_settings_are_taken(name, settings):
    from frpqp.qp import make_backend

    assert make_backend(name, **settings).name == name
