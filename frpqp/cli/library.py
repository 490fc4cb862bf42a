"""``frpqp library build`` and ``frpqp library show``: reconfiguration libraries."""

from __future__ import annotations

import argparse
from typing import Any

from ..errors import InputError
from ..options import SolverOptions
from ._common import EXIT_OK, _backend, _fmt, _note, _num, _number_list, _one_line, _pairs, _progress, _stdout_to_stderr


def _cmd_library_build(args: argparse.Namespace) -> int:
    from ..executors import executor_for
    from ..hybrid.library import build_library
    from ..io import LibraryFile, load_formations

    forms = load_formations(args.formations)
    with executor_for(args.scheduler, args.workers, args.scheduler_timeout) as ex, _stdout_to_stderr():
        lib = build_library(
            forms,
            _pairs(args.pairs),
            store=LibraryFile(args.output),
            T=args.T,
            eps=args.eps,
            K=args.K,
            a_max=args.a_max,
            v_max=args.v_max,
            center=args.center,
            **_solver(args),
            executor=ex,
            workers=1 if ex is None else None,
            progress=_progress(args),
            mirror=not args.no_mirror,
            ellipsoid=args.ellipsoid,
        )
    _note(f"library -> {args.output}: {len(lib.entries)} certified edges, {len(lib.failures)} infeasible")
    for (a, b), why in lib.failures.items():
        _note(f"  infeasible {a} -> {b}: {_one_line(why)}")
    return EXIT_OK


def _solver(args: argparse.Namespace) -> dict[str, Any]:
    """``--backend`` (one name), ``--tol`` and ``--max-iter`` as a library build's keywords, checked here."""
    solver = SolverOptions(backend=_one_backend(args.backend), tol=args.tol, max_iter=args.max_iter)
    return {"backend": solver.backend, "tol": solver.tol, "max_iter": solver.max_iter}


def _one_backend(value: str) -> str:
    names = _backend(value)
    if not isinstance(names, str):
        raise InputError(f"--backend: a library build takes one backend name, got {value!r}")
    return names


def _cmd_library_show(args: argparse.Namespace) -> int:
    from ..io import load_library

    lib = load_library(args.library)
    n, d = next(iter(lib.formations.values())).offsets.shape
    p = lib.params
    print(
        f"{args.library}: {len(lib.formations)} formations of {n} vehicles in {d}-D; "
        f"T = {p['T']:g} s, eps = {p['eps']:g} m, K = {p['K']}; every edge's certificate computed anew on load"
    )
    for (a, b), r in lib.entries.items():
        c = r.certificate
        print(
            f"  {a} -> {b}: J = {r.cost:.6g}, min separation {c.min_separation:.6g} m, "
            f"max speed {c.max_speed:.4g} m/s, max accel {c.max_accel:.4g} m/s^2"
        )
    for (a, b), why in lib.failures.items():
        print(f"  {a} -> {b}: infeasible ({_one_line(why)})")
    return EXIT_OK


def add_parser(verbs: Any, parents: dict[str, argparse.ArgumentParser]) -> None:
    """Add ``library`` to the verbs of the ``frpqp`` parser."""
    lib = verbs.add_parser(
        "library",
        help="build or show a reconfiguration library",
        description="Reconfiguration libraries: FRP solutions between formations.",
        **_fmt("  frpqp library build formations.json -o library.json\n  frpqp library show library.json"),
    )
    lib_verbs = lib.add_subparsers(dest="library_verb", metavar="ACTION", required=True)
    b = lib_verbs.add_parser(
        "build",
        parents=[parents["solver"], parents["cluster"]],
        help="solve every ordered pair of formations (resumes an existing file)",
        description="Solve the FRP between every ordered pair of the formations of a formation-set "
        "document. The library file is rewritten after every edge, so an interrupted "
        "build resumes where it stopped.",
        **_fmt(
            "  frpqp library build formations.json -o library.json\n"
            "  frpqp library build formations.json -o library.json --T 20 --eps 5 --pairs line:wedge\n"
            "  frpqp library build formations3d.json -o library.json --ellipsoid 1 1 2\n"
            "  frpqp library build formations.json -o library.json --workers 8\n"
            "  frpqp library build formations.json -o library.json --scheduler tcp://10.0.0.5:8786\n"
            "  frpqp library build formations.json -o library.json --scheduler local --workers 2"
        ),
    )
    b.add_argument("formations", metavar="FORMATIONS.json")
    b.add_argument("-o", "--output", metavar="LIB.json", required=True, help="library file (resumed if it exists)")
    b.add_argument("--pairs", nargs="+", metavar="FROM:TO", help="edges to solve (default: every ordered pair)")
    b.add_argument("--T", type=_num("positive"), default=30.0, help="duration of every reconfiguration, s (default 30)")
    b.add_argument("--eps", type=_num("positive"), default=10.0, help="minimum separation, m (default 10)")
    b.add_argument("--K", type=_num("integer"), default=4, help="order of the input polynomial (default 4)")
    b.add_argument("--a-max", type=_num("positive"), default=None, help="acceleration limit, m/s^2")
    b.add_argument("--v-max", type=_num("positive"), default=None, help="speed limit, m/s")
    b.add_argument("--center", **_number_list("+", "X"), help="group center, absolute")
    b.add_argument(
        "--ellipsoid",
        **_number_list("+", "S", "positive"),
        help="axis scales of the separation norm ||(p_i - p_j) / S|| >= eps, one per axis "
        "(e.g. 1 1 2: twice the distance vertically); default a sphere",
    )
    b.add_argument(
        "--no-mirror",
        action="store_true",
        help="solve every edge (default: an edge whose reverse is solved is its time reversal)",
    )
    b.add_argument(
        "--workers",
        type=_num("count", 1),
        default=None,
        help="processes (default: one per core; 1 solves in this process)",
    )
    b.set_defaults(run=_cmd_library_build)
    sh = lib_verbs.add_parser(
        "show", help="list a library's edges and certificates", **_fmt("  frpqp library show library.json")
    )
    sh.add_argument("library", metavar="LIB.json")
    sh.set_defaults(run=_cmd_library_show)
