"""``frpqp export``: files a fleet flies (Crazyswarm CSV, Skybrush shows, sampled set points)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ..errors import InputError
from ._common import EXIT_OK, _fmt, _note, _num, _number_list


def _cmd_export(args: argparse.Namespace) -> int:
    from ..io import export_crazyswarm, export_crazyswarm_sequence, export_samples, load_solution, read_document

    def plural(n: int, word: str) -> str:
        return f"{n} {word}{'' if n == 1 else 's'}"

    # A solution or a library document: told apart by its "format" field.
    doc, _ = read_document(args.solution)
    is_library = doc.get("format") == "frpqp.library"
    sequence = getattr(args, "sequence", None)
    if args.target == "skybrush":
        return _export_skybrush(args, is_library)
    if args.target == "crazyswarm" and is_library:
        from ..io import load_library

        if not sequence:
            raise InputError(
                f"{args.solution} is a library: give --sequence A B [C ...], the formations "
                "to fly in turn (e.g. --sequence line diamond wedge)"
            )
        res = export_crazyswarm_sequence(
            load_library(args.solution),
            sequence,
            args.output,
            hold=2.0 if args.hold is None else args.hold,
            tau=args.tau,
            tol=args.tol,
            center=args.center,
            altitude=args.altitude,
            scale=args.scale,
            offset=args.offset,
            names=args.names,
        )
        holds = sum(1 for s in res.pieces.segments if s.kind == "hold")
        _note(
            f"wrote {plural(len(res.paths), 'Crazyswarm CSV file')} and {res.summary.name} to {args.output}: "
            f"{' -> '.join(res.formations)} ({plural(len(res.formations) - 1, 'reconfiguration')}, "
            f"{plural(holds, 'hold')}), {plural(res.pieces.n_pieces, 'piece')} = {res.memory_bytes} of 4096 "
            f"bytes a Crazyflie, {res.pieces.duration:.4g} s in total, max position error {res.max_error:.3g} m"
            f"{_verified(res.summary)}"
        )
        return EXIT_OK
    if is_library:
        raise InputError(
            f"{args.solution} is a library; export samples takes a solution document "
            "(export crazyswarm LIB.json --sequence ... flies a library)"
        )
    if sequence or getattr(args, "hold", None) is not None or getattr(args, "center", None) is not None:
        raise InputError(
            f"--sequence, --hold and --center: only for a library document, and {args.solution} is a solution"
        )
    sol = load_solution(args.solution)
    if args.target == "crazyswarm":
        res = export_crazyswarm(
            sol,
            args.output,
            names=args.names,
            tau=args.tau,
            tol=args.tol,
            altitude=args.altitude,
            scale=args.scale,
            offset=args.offset,
        )
        _note(
            f"wrote {plural(len(res.paths), 'Crazyswarm CSV file')} and {res.summary.name} to {args.output}: "
            f"{plural(res.pieces.n_pieces, 'piece')} = {res.memory_bytes} of 4096 bytes a Crazyflie, "
            f"{res.pieces.duration:.4g} s in total, max position error {res.max_error:.3g} m"
            f"{_verified(res.summary)}"
        )
    else:
        path = export_samples(
            sol, args.output, rate=args.rate, tau=args.tau, altitude=args.altitude, scale=args.scale, offset=args.offset
        )
        _note(f"wrote {path}")
    return EXIT_OK


def _verified(summary: Any) -> str:
    """What summary.json claims of the flight, certified anew when exporting (not read from the document)."""
    import json

    sep = json.loads(Path(summary).read_text(encoding="utf-8"))["separation"]
    return f"; flown separation >= {float(sep['flown_min_separation_at_least']):.4g} m (certified anew)"


def _export_skybrush(args: argparse.Namespace, is_library: bool) -> int:
    from ..io import load_library, load_solution
    from ..io.skybrush import export_skybrush

    if is_library and not args.sequence:
        raise InputError(
            f"{args.solution} is a library: give --sequence A B [C ...], the formations "
            "to fly in turn (e.g. --sequence line diamond wedge)"
        )
    if not is_library and (args.sequence or args.hold is not None or args.center is not None):
        raise InputError(
            f"--sequence, --hold and --center: only for a library document, and {args.solution} is a solution"
        )
    source = load_library(args.solution) if is_library else load_solution(args.solution)
    extra = {"sequence": args.sequence, "hold": 2.0 if args.hold is None else args.hold, "center": args.center}
    res = export_skybrush(
        source,
        args.output,
        tau=args.tau,
        tol=args.tol,
        altitude=args.altitude,
        scale=args.scale,
        offset=args.offset,
        names=args.names,
        title=args.title,
        **(extra if is_library else {}),
    )
    sep = res.show["meta"]["frpqp"]["separation"]
    _note(
        f"wrote {res.path}: {res.n_drones} drones, {res.duration:.4g} s, "
        f"{sum(s.n_pieces for s in res.segments)} Bezier segments a drone, max position error "
        f"{float(res.max_error.max()):.3g} m (tol {res.tolerance:g}), certified separation "
        f"{float(sep['certified_min_separation']):.4g} m; take-off and landing not included"
    )
    return EXIT_OK


def add_parser(verbs: Any, parents: dict[str, argparse.ArgumentParser]) -> None:
    """Add ``export`` to the verbs of the ``frpqp`` parser."""
    ex = verbs.add_parser(
        "export",
        help="files a fleet can fly (Crazyswarm CSV, a Skybrush show, sampled set points)",
        description="Export a solution document (or, for crazyswarm and skybrush, a sequence of a library's "
        "formations) for flight.",
        **_fmt(
            "  frpqp export crazyswarm solution.json -o flight/\n"
            "  frpqp export crazyswarm solution.json -o flight/ --tau 0.5 --scale 0.05 "
            "--altitude 1.0\n"
            "  frpqp export crazyswarm library.json --sequence line diamond wedge --hold 2 "
            "-o flight/\n"
            "  frpqp export skybrush solution.json -o show.skyc --offset 0 0 10\n"
            "  frpqp export samples solution.json -o setpoints.csv --rate 50"
        ),
    )
    ex_verbs = ex.add_subparsers(dest="target", metavar="TARGET", required=True)
    for target, helptext, example in (
        (
            "crazyswarm",
            "one uav_trajectory CSV per vehicle and summary.json (errors, memory used); a "
            "solution, or a library with --sequence (one trajectory for the whole sequence)",
            "  frpqp export crazyswarm solution.json -o flight/ --tol 1e-3\n"
            "  frpqp export crazyswarm solution.json -o flight/ --names cf1 cf2 cf3\n"
            "  frpqp export crazyswarm library.json --sequence line diamond wedge --hold 2 -o flight/ "
            "--scale 0.05 --center 0 0",
        ),
        (
            "skybrush",
            "a Skybrush compiled show (.skyc: show.json, one degree-7 Bezier trajectory a drone, the fit "
            "error and the certified separation in its metadata; no take-off or landing); a solution, "
            "or a library with --sequence",
            "  frpqp export skybrush solution.json -o show.skyc --offset 0 0 10\n"
            "  frpqp export skybrush library.json --sequence line diamond wedge --hold 2 -o show.skyc "
            "--altitude 10",
        ),
        (
            "samples",
            "one CSV of t, vehicle, position, velocity, acceleration at a rate",
            "  frpqp export samples solution.json -o setpoints.csv --rate 100",
        ),
    ):
        e = ex_verbs.add_parser(target, help=helptext, description=helptext, **_fmt(example))
        flies = target in ("crazyswarm", "skybrush")
        e.add_argument("solution", metavar="SOLUTION.json|LIBRARY.json" if flies else "SOLUTION.json")
        e.add_argument(
            "-o",
            "--output",
            required=True,
            metavar={"crazyswarm": "DIR", "skybrush": "SHOW.skyc"}.get(target, "FILE.csv"),
        )
        e.add_argument("--tau", type=_num("positive"), default=1.0, help="time scale: solution time t flown at t / tau")
        e.add_argument("--scale", type=_num("positive"), default=1.0, help="spatial scale (e.g. 0.05 for a lab)")
        e.add_argument("--offset", **_number_list("+", "X"), help="added to the scaled positions")
        e.add_argument("--altitude", type=_num("number"), default=None, help="z of a 2-D solution (default 1 m)")
        if flies:
            e.add_argument("--tol", type=_num("positive"), default=1e-3, help="position tolerance of the refit, m")
            e.add_argument(
                "--names", nargs="+", default=None, help="file stems (drone names for skybrush), one per vehicle"
            )
            if target == "skybrush":
                e.add_argument("--title", default=None, help="the show's title")
            e.add_argument(
                "--sequence",
                nargs="+",
                default=None,
                metavar="FORMATION",
                help="library only: formations to fly in turn (a step that is not an edge is "
                "planned through the formation graph)",
            )
            e.add_argument(
                "--hold",
                type=_num("nonnegative"),
                default=None,
                help="library only: hover seconds after every reconfiguration but the last "
                "(default 2; not scaled by --tau)",
            )
            e.add_argument(
                "--center",
                **_number_list("+", "X"),
                help="library only: group center added to the edges (default the library's)",
            )
        else:
            e.add_argument("--rate", type=_num("positive"), default=100.0, help="samples per second (default 100)")
        e.set_defaults(run=_cmd_export)
