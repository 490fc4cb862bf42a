"""``frpqp solve``: a problem document in, the certified solution document out (``--min-time``: the shortest T)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from ..errors import InputError
from ..options import SolverOptions
from ..plan.scp import STEPS  # the loop's module: every built-in step is registered there
from ._common import EXIT_OK, _backend, _fmt, _note, _num, _stdout_to_stderr


def _cmd_solve(args: argparse.Namespace) -> int:
    from ..api import solve_problem
    from ..io import load_problem
    from ..units import check_units

    problem = load_problem(args.problem)
    if args.min_time:
        return _solve_min_time(args, problem)
    if not args.no_unit_check:
        check_units(problem)
    from tqdm import tqdm

    # No total: a solve stops after a few QPs, far below max_iter.
    with _stdout_to_stderr(), tqdm(desc="SCP iterations", unit="QP", disable=True if args.no_progress else None) as bar:
        sol = solve_problem(
            problem, **_solver(args).keywords(), assign=args.assign, callback=lambda it, traj: bar.update()
        )
    return _write_solution(args, sol)


def _solve_min_time(args: argparse.Namespace, problem: Any) -> int:
    """``frpqp solve --min-time``: the problem's T is only where the search starts from; its limits bind."""
    import dataclasses

    from ..hybrid.mintime import solve_min_time

    if problem.v_max is None and problem.a_max is None:
        raise InputError("--min-time: the problem document needs v_max or a_max")
    if args.assign:
        raise InputError("--min-time: not with --assign (assign the goals in the document first)")
    rest = {
        f.name: getattr(problem, f.name)
        for f in dataclasses.fields(problem)
        if f.name not in ("initial", "final", "T", "eps", "v_max", "a_max")
    }
    solver = _solver(args).keywords()
    with _stdout_to_stderr():
        sol = solve_min_time(
            problem.initial,
            problem.final,
            problem.eps,
            v_max=problem.v_max,
            a_max=problem.a_max,
            rtol=args.rtol,
            **solver,
            **rest,
        )
    if not args.quiet:
        _note(f"minimum time T = {sol.T:.6g} s (within {args.rtol:g} relative)")
    return _write_solution(args, sol)


def _solver(args: argparse.Namespace) -> SolverOptions:
    """The solver options of ``--backend``, ``--tol``, ``--max-iter`` and ``--method``, checked here."""
    return SolverOptions(backend=_backend(args.backend), tol=args.tol, max_iter=args.max_iter, method=args.method)


def _write_solution(args: argparse.Namespace, sol: Any) -> int:
    from ..io import dump_solution, dumps, solution_to_dict

    problem = sol.problem
    c = sol.certificate
    if args.output:
        dump_solution(sol, args.output)
    else:
        sys.stdout.write(dumps(solution_to_dict(sol)) + "\n")
    if not args.quiet:
        where = f" -> {args.output}" if args.output else ""
        norm = " m" if problem.ellipsoid is None else " (ellipsoid norm)"
        clear = (
            ""
            if c.obstacle_index < 0
            else (
                f"obstacle clearance {c.obstacle_clearance:.6g} m (vehicle "
                f"{c.obstacle_vehicle}, obstacle {c.obstacle_index}), "
            )
        )
        _note(
            f"solved{where}: J = {sol.cost:.6g}, min separation {c.min_separation:.6g}{norm} "
            f"(pair {c.pair[0]}-{c.pair[1]} at t = {c.time:.4g} s, eps {problem.eps:g}), {clear}"
            f"{sol.iterations} iterations, {1e3 * sol.solve_time:.1f} ms, backend {sol.backend}"
        )
    return EXIT_OK


def add_parser(verbs: Any, parents: dict[str, argparse.ArgumentParser]) -> None:
    """Add ``solve`` to the verbs of the ``frpqp`` parser."""
    s = verbs.add_parser(
        "solve",
        parents=[parents["solver"]],
        help="solve a problem document; write the solution document",
        description="Solve the FRP of a problem document (JSON) and write the certified solution document.",
        **_fmt(
            "  frpqp solve problem.json -o solution.json\n"
            "  frpqp solve problem.json --backend daqp,osqp > solution.json\n"
            "  frpqp solve show.json -o show_solution.json --assign\n"
            "  frpqp solve problem.json -o sol.json --tol 1e-8 --max-iter 200\n"
            "  frpqp solve limited.json -o fastest.json --min-time --rtol 0.005"
        ),
    )
    s.add_argument("problem", metavar="PROBLEM.json")
    s.add_argument("-o", "--output", metavar="SOLUTION.json", help="solution file (default: stdout)")
    s.add_argument(
        "--min-time",
        action="store_true",
        help="find the shortest T (within --rtol) that keeps the document's v_max and a_max",
    )
    s.add_argument("--rtol", type=_num("positive"), default=0.01, help="relative accuracy of --min-time (default 0.01)")
    s.add_argument(
        "--method",
        choices=("auto", *STEPS),  # the registered steps (frpqp.plan.step.STEPS), as solve takes them
        default=SolverOptions.method,
        help="one central QP, one QP per vehicle, the central QP by consensus ADMM, or auto "
        "(central for formations, consensus beyond)",
    )
    s.add_argument(
        "--assign",
        action="store_true",
        help="assign the goals (min sum of squared distances); the solution holds the permutation",
    )
    s.add_argument(
        "--no-unit-check",
        action="store_true",
        help="skip the checks of frpqp.units (moves needing > 1000 g, limits no trajectory meets)",
    )
    s.add_argument("-q", "--quiet", action="store_true", help="no summary line on stderr")
    s.set_defaults(run=_cmd_solve)
