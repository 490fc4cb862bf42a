"""The ``frpqp`` command line: solve, build libraries, simulate, plot, export, the paper.

One module per verb (:mod:`~frpqp.cli.solve`, :mod:`~frpqp.cli.library`,
:mod:`~frpqp.cli.simulate`, :mod:`~frpqp.cli.plot`, :mod:`~frpqp.cli.export`,
:mod:`~frpqp.cli.paper`), each with its parser and its body; :mod:`~frpqp.cli._common`
holds the exit codes, the one-line errors, the argument types and the option blocks
several verbs share (argparse parent parsers).

Exit codes
    ``0`` done; ``1`` infeasible (the diagnosis on stderr: kind, pair or vehicle,
    time, violation); ``2`` bad input (one line naming the field and the fix);
    ``3`` a QP backend failed (:class:`frpqp.SolverError`); ``4`` an internal error
    (a bug: rerun with ``--debug`` and report the traceback).

Errors are one line on stderr, never a traceback, unless ``--debug`` is given.
Documents go to the files named by ``-o`` (or, for ``solve`` without ``-o``, to
stdout); summaries and progress bars go to stderr.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable, Sequence

from ..errors import FrpqpError, InfeasibleError, SolverError
from . import export, library, paper, plot, simulate, solve
from ._common import (
    EXIT_INFEASIBLE,
    EXIT_INPUT,
    EXIT_INTERNAL,
    EXIT_OK,
    EXIT_SOLVER,
    PROG,
    _describe_infeasible,
    _fmt,
    _hint,
    _note,
    _one_line,
    _Parser,
    _UsageError,
    option_blocks,
)

__all__ = ["main", "build_parser", "EXIT_OK", "EXIT_INFEASIBLE", "EXIT_INPUT", "EXIT_SOLVER", "EXIT_INTERNAL"]


def build_parser() -> argparse.ArgumentParser:
    """Make the ``frpqp`` argument parser (every verb with examples in its ``--help``)."""
    from ..version import __version__

    parser = _Parser(
        prog=PROG,
        description="Certified formation reconfiguration planning (FRP) of vehicle groups.",
        **_fmt(
            "  frpqp solve problem.json -o solution.json\n"
            "  frpqp library build formations.json -o library.json --workers 2\n"
            "  frpqp simulate library.json --sequence line diamond wedge --runs 4\n"
            "  frpqp plot solution.json -o figures/\n"
            "  frpqp export crazyswarm solution.json -o flight/\n"
            "  frpqp paper -o out/\n\n"
            "exit codes: 0 done, 1 infeasible, 2 bad input, 3 QP backend failure, 4 internal error"
        ),
    )
    parser.add_argument("--version", action="version", version=f"frpqp {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks instead of one-line errors")
    parser.add_argument("--no-progress", action="store_true", help="never draw progress bars")
    verbs = parser.add_subparsers(dest="verb", metavar="VERB", required=True)
    parents = option_blocks()
    for verb in (solve, library, simulate, plot, export, paper):
        verb.add_parser(verbs, parents)
    return parser


# --------------------------------------------------------------------------- entry point


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit code (see the module docstring).

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments after ``frpqp`` (default ``sys.argv[1:]``).
    """
    args_list = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    try:
        args = parser.parse_args(args_list)
    except _UsageError as exc:
        _note(f"{exc.prog}: error: {exc} (see '{exc.prog} --help')")
        return EXIT_INPUT
    except SystemExit as exc:  # --help, --version
        return int(exc.code or 0) if not isinstance(exc.code, str) else EXIT_INPUT
    run: Callable[[argparse.Namespace], int] = args.run
    debug = bool(args.debug)
    start = time.perf_counter()
    try:
        return run(args)
    except InfeasibleError as exc:
        if debug:
            raise
        _note(f"{PROG} {args.verb}: {_one_line(_describe_infeasible(exc))}")
        return EXIT_INFEASIBLE
    except SolverError as exc:
        if debug:
            raise
        _note(f"{PROG} {args.verb}: solver failure: {_one_line(str(exc))}")
        return EXIT_SOLVER
    except (FrpqpError, OSError, json.JSONDecodeError) as exc:
        if debug:
            raise
        text = str(exc)
        if isinstance(exc, OSError) and not isinstance(exc, FrpqpError):
            text = f"{exc.filename or ''}: {exc.strerror or exc}".lstrip(": ")
        _note(f"{PROG} {args.verb}: error: {_one_line(text)}{_hint(exc)}")
        return EXIT_INPUT
    except KeyboardInterrupt:
        _note(f"{PROG} {args.verb}: interrupted after {time.perf_counter() - start:.1f} s")
        return 130
    except Exception as exc:  # a bug: say so in one line, keep the traceback for --debug
        if debug:
            raise
        _note(
            f"{PROG} {args.verb}: internal error: {type(exc).__name__}: {_one_line(str(exc))} "
            "(rerun with --debug and report the traceback)"
        )
        return EXIT_INTERNAL
