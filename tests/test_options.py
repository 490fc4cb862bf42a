"""frpqp/options.py and frpqp/plan/options.py: backend, tol, max_iter and method defined and checked once.

Every entry that takes them (``solve``, ``solve_problem``, ``solve_min_time``, ``build_library``,
:class:`~frpqp.plan.scp.SCPOptions`, the command line) has SolverOptions' defaults and refuses a
bad value with SolverOptions' message.
"""

from __future__ import annotations

import inspect
import json

import numpy as np
import pytest

import frpqp
from frpqp import paper
from frpqp.cli import build_parser, main
from frpqp.hybrid import mintime
from frpqp.hybrid.library import build_library
from frpqp.io import dump_problem
from frpqp.options import FIELDS, SolverOptions
from frpqp.plan.options import SCPOptions
from frpqp.plan.scp import SCPOptions as ReadByTheLoop

BAD = [
    (dict(tol=2.0), r"tol: expected a relative tolerance in \(0, 1\), got 2.0"),
    (dict(tol=0.0), r"tol: expected a relative tolerance in \(0, 1\), got 0.0"),
    (dict(max_iter=0), r"max_iter: expected a positive integer, got 0"),
    (dict(max_iter=2.5), r"max_iter: expected a positive integer, got 2.5"),
]


@pytest.mark.parametrize("kw, match", BAD)
def test_scp_options_refuse_what_solver_options_refuse(kw, match):
    with pytest.raises(frpqp.InputError, match=match):
        SolverOptions(**kw)
    with pytest.raises(frpqp.InputError, match=match):
        SCPOptions(**kw)


@pytest.mark.parametrize("kw, match", BAD)
def test_solve_min_time_refuses_before_any_solve(kw, match, monkeypatch):
    calls = []
    monkeypatch.setattr(mintime, "solve", lambda *a, **k: calls.append(k))
    start = np.array([[0.0, 0.0], [20.0, 0.0]])
    with pytest.raises(frpqp.InputError, match=match):
        frpqp.solve_min_time(start, start[::-1], 5.0, v_max=2.0, **kw)
    assert calls == []


def test_scp_options_hold_one_solver_options():
    solver = SolverOptions(backend="osqp", tol=1e-6, max_iter=7, method="split")
    opts = SCPOptions(solver)
    assert opts.solver is solver
    assert (opts.backend, opts.tol, opts.max_iter, opts.method) == ("osqp", 1e-6, 7, "split")
    # A field given beside the solver replaces the solver's, through SolverOptions (checked again).
    mixed = SCPOptions(solver, max_iter=3)
    assert mixed.solver == SolverOptions(backend="osqp", tol=1e-6, max_iter=3, method="split")
    assert SCPOptions(method="central").solver == SolverOptions(method="central")
    assert SCPOptions().solver == SolverOptions()
    assert ReadByTheLoop is SCPOptions  # where run_scp's callers import it from
    with pytest.raises(TypeError, match="solver: expected a frpqp.options.SolverOptions, got dict"):
        SCPOptions({"tol": 1e-3})  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="unexpected keyword"):
        SCPOptions(tolerance=1e-3)  # type: ignore[call-arg]


def test_take_pops_the_four_options_and_leaves_the_rest():
    kw = {"tol": 1e-3, "K": 6, "method": "split", "W": 2.0}
    solver = SolverOptions.take(kw)
    assert solver == SolverOptions(tol=1e-3, method="split")
    assert kw == {"K": 6, "W": 2.0}
    assert solver.keywords() == {"backend": "auto", "tol": 1e-3, "max_iter": 100, "method": "split"}
    assert tuple(solver.keywords()) == FIELDS


@pytest.mark.parametrize("fn", [frpqp.solve, frpqp.solve_problem, build_library], ids=lambda f: f.__name__)
def test_every_entry_has_the_options_defaults(fn):
    params = inspect.signature(fn).parameters
    defaults = SolverOptions()
    for name in FIELDS:
        if name in params:
            assert params[name].default == getattr(defaults, name), (fn.__name__, name)


def test_the_command_line_has_the_options_defaults():
    args = build_parser().parse_args(["solve", "problem.json"])
    given = SolverOptions(backend=args.backend, tol=args.tol, max_iter=args.max_iter, method=args.method)
    assert given == SolverOptions()


def test_the_command_line_refuses_a_bad_tol_in_one_line(tmp_path, capsys):
    path = tmp_path / "p.json"
    dump_problem(paper.problem("line", "diamond"), path)
    assert main(["solve", str(path), "--tol", "2"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "tol: expected a relative tolerance in (0, 1), got 2.0" in err[0]
    assert json.loads(path.read_text())  # the document is untouched


def test_the_command_line_offers_the_registered_steps(capsys):
    from frpqp.plan.step import STEPS

    assert {"central", "split", "consensus"} <= set(STEPS)
    for method in ("auto", *STEPS):
        assert build_parser().parse_args(["solve", "p.json", "--method", method]).method == method
    assert main(["solve", "p.json", "--method", "fastest"]) == 2  # a usage error: one line, exit 2
    assert "invalid choice: 'fastest'" in capsys.readouterr().err
