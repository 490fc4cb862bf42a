"""What every verb of the command line shares: exit codes, one-line errors, argument types, option blocks."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any, NoReturn

from ..errors import InfeasibleError, InputError
from ..options import SolverOptions

EXIT_OK = 0
EXIT_INFEASIBLE = 1
EXIT_INPUT = 2
EXIT_SOLVER = 3
EXIT_INTERNAL = 4

PROG = "frpqp"


class _UsageError(Exception):
    """An argument the parser refused (exit 2, one line)."""

    def __init__(self, prog: str, message: str) -> None:
        super().__init__(message)
        self.prog = prog


class _Parser(argparse.ArgumentParser):
    # argparse prints the usage block and exits; a user error here is one line instead.
    def error(self, message: str) -> NoReturn:
        raise _UsageError(self.prog, message)


def _fmt(examples: str) -> dict[str, Any]:
    return {"epilog": "examples:\n" + examples, "formatter_class": argparse.RawDescriptionHelpFormatter}


# --------------------------------------------------------------------------- helpers


@contextmanager
def _stdout_to_stderr() -> Iterator[None]:
    """Send file descriptor 1 to stderr while solving.

    Some QP libraries print from C (OSQP's "Polishing not needed"); stdout carries
    the solution document and must hold nothing else.
    """
    sys.stdout.flush()
    try:
        saved = os.dup(1)
    except OSError:  # no real stdout (embedded interpreters): nothing to protect
        yield
        return
    try:
        os.dup2(2, 1)
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)


def _note(message: str) -> None:
    print(message, file=sys.stderr)


def _backend(value: str) -> str | tuple[str, ...]:
    names = tuple(v.strip() for v in value.split(",") if v.strip())
    if not names:
        raise InputError("--backend: expected a backend name, e.g. osqp or daqp,osqp")
    return names[0] if len(names) == 1 else names


def _progress(args: argparse.Namespace) -> bool | None:
    return False if args.no_progress else None


def _pairs(values: Sequence[str] | None) -> list[tuple[str, str]] | None:
    if not values:
        return None
    out = []
    for v in values:
        a, sep, b = v.partition(":")
        if not sep or not a or not b:
            raise InputError(f"--pairs: expected FROM:TO (e.g. line:diamond), got {v!r}")
        out.append((a, b))
    return out


def _describe_infeasible(exc: InfeasibleError) -> str:
    parts = [f"infeasible ({exc.kind})"]
    if exc.pair is not None:
        parts.append(f"pair {exc.pair[0]}-{exc.pair[1]}")
    if exc.vehicle is not None:
        parts.append(f"vehicle {exc.vehicle}")
    if exc.time is not None:
        parts.append(f"t = {exc.time:.6g} s")
    if exc.violation == exc.violation:  # not NaN
        parts.append(f"violation {exc.violation:.6g}")
    first = str(exc).splitlines()[0] if str(exc) else ""
    return ", ".join(parts) + (f": {first}" if first else "")


def _hint(exc: BaseException) -> str:
    from ..hybrid.library import LibraryError
    from ..io import DocumentError, DocumentNotFoundError

    if isinstance(exc, DocumentNotFoundError) or "no such file" in str(exc):
        return " (check the path)"
    if isinstance(exc, (DocumentError, LibraryError)):
        return " (fix that field; the schemas are in docs/file-formats.md)"
    from ..errors import BackendError, BackendNotInstalledError, SeparationError

    if isinstance(exc, SeparationError):
        return " (move the vehicles apart or lower eps)"
    if isinstance(exc, BackendError) and not isinstance(exc, BackendNotInstalledError):
        from ..qp import available_backends

        return f" (installed backends: {', '.join(available_backends())})"
    return ""


def _one_line(text: str) -> str:
    return " ".join(text.split())


# --------------------------------------------------------------------------- argument types


def _num(kind: str, minimum: int | None = None, maximum: int | None = None) -> Callable[[str], Any]:
    """An argparse ``type`` reading a number under the rule of :mod:`frpqp.numbers` (refusals: one line, exit 2).

    ``kind`` as for :func:`frpqp.numbers.from_text`; ``"count"`` with ``minimum`` (default 0) and ``maximum``.
    """
    from ..numbers import count, from_text

    def parse(text: str) -> Any:
        try:
            if kind == "count":
                return count(from_text(text, "value", "integer"), "value", minimum or 0, maximum)
            return from_text(text, "value", kind)
        except InputError as exc:
            raise argparse.ArgumentTypeError(str(exc).removeprefix("value: ")) from None

    parse.__name__ = kind
    return parse


def _number_list(n: int | str, metavar: str, kind: str = "number") -> dict[str, Any]:
    return {"nargs": n, "type": _num(kind), "metavar": metavar, "default": None}


# --------------------------------------------------------------------------- option blocks


def option_blocks() -> dict[str, argparse.ArgumentParser]:
    """The option blocks several verbs share, as argparse parent parsers (``parents=[...]``).

    ``"solver"``
        ``--backend``, ``--tol``, ``--max-iter``: the QP solves (``solve``, ``library build``);
    ``"cluster"``
        ``--scheduler``, ``--scheduler-timeout``: where the processes run (``library build``,
        ``simulate``).
    """
    solver = argparse.ArgumentParser(add_help=False)
    solver.add_argument(
        "--backend",
        default=SolverOptions.backend,
        help="QP backend, or a comma-separated list tried in order (default auto; "
        "auto: daqp for formation-size problems, clarabel beyond)",
    )
    solver.add_argument(
        "--tol",
        type=_num("positive"),
        default=SolverOptions.tol,
        help=f"relative cost decrease that stops (default {SolverOptions.tol:g})",
    )
    solver.add_argument(
        "--max-iter",
        type=_num("count", 1),
        default=SolverOptions.max_iter,
        help=f"QPs at most (default {SolverOptions.max_iter})",
    )
    cluster = argparse.ArgumentParser(add_help=False)
    cluster.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        default=None,
        help="Dask scheduler address (tcp://host:port), or 'local' for a local Dask cluster",
    )
    cluster.add_argument(
        "--scheduler-timeout",
        type=_num("positive"),
        default=10.0,
        metavar="S",
        help="seconds to wait for the scheduler (default 10)",
    )
    return {"solver": solver, "cluster": cluster}
