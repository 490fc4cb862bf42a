"""``frpqp plot``: figures of a solution or library (paths, separation, limits, animation, html)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..viz import MAX_FRAMES
from ._common import EXIT_OK, _fmt, _note, _num

_PLOTS = ("paths", "separation", "limits", "animation", "html")


def _cmd_plot(args: argparse.Namespace) -> int:
    from ..io import library_from_dict, read_document, solution_from_dict

    doc, source = read_document(args.solution)
    kinds = list(_PLOTS[:3]) if not args.kind else list(dict.fromkeys(args.kind))
    if "all" in kinds:
        kinds = list(_PLOTS)
    out = Path(args.output)
    stem = Path(args.solution).stem
    if doc.get("format") == "frpqp.library":
        if kinds != ["html"]:
            raise InputError("--kind: a library document is drawn by the HTML viewer only (--kind html)")
        from ..viz.html import to_html

        _note(f"wrote {to_html(library_from_dict(doc, source), out / f'{stem}.html', sequence=args.sequence)}")
        return EXIT_OK
    if args.sequence:
        raise InputError("--sequence: only with a library document")
    sol = solution_from_dict(doc, source)
    if "html" in kinds:  # the viewer needs no matplotlib
        from ..viz.html import to_html

        _note(f"wrote {to_html(sol, out / f'{stem}.html')}")
        kinds.remove("html")
    if not kinds:
        return EXIT_OK
    from ..viz import animation, figures  # matplotlib only now: the rest of the CLI starts without it

    p = sol.problem
    for kind in kinds:
        if kind == "paths":
            path = figures.plot_paths(sol, out / f"{stem}_paths.{args.format}")
        elif kind == "separation":
            path = figures.plot_separation(sol, out / f"{stem}_separation.{args.format}")
        elif kind == "limits":
            path = figures.plot_limits(
                sol,
                out / f"{stem}_limits.{args.format}",
                v_max=args.v_max if args.v_max is not None else p.v_max,
                a_max=args.a_max if args.a_max is not None else p.a_max,
                tau=args.tau,
            )
        else:
            path = animation.animate(sol, out / f"{stem}.gif", frames=args.frames)
        _note(f"wrote {path}")
    return EXIT_OK


def add_parser(verbs: Any, parents: dict[str, argparse.ArgumentParser]) -> None:
    """Add ``plot`` to the verbs of the ``frpqp`` parser."""
    pl = verbs.add_parser(
        "plot",
        help="figures of a solution (paths, separation, limits, GIF, HTML viewer)",
        description="Draw a solution document's figures into a directory "
        "(files, no windows); --kind html writes the offline 3-D viewer, "
        "also of a library document.",
        **_fmt(
            "  frpqp plot solution.json -o figures/\n"
            "  frpqp plot solution.json -o figures/ --kind separation --format pdf\n"
            "  frpqp plot solution.json -o figures/ --kind all --frames 30\n"
            "  frpqp plot lib.json -o figures/ --kind html --sequence line diamond wedge"
        ),
    )
    pl.add_argument("solution", metavar="SOLUTION_OR_LIB.json")
    pl.add_argument("-o", "--output", metavar="DIR", required=True, help="output directory")
    pl.add_argument(
        "--kind",
        nargs="+",
        choices=(*_PLOTS, "all"),
        default=None,
        help="figures to draw (default paths separation limits)",
    )
    pl.add_argument("--format", default="png", choices=("png", "pdf", "svg"), help="file format (default png)")
    pl.add_argument("--v-max", type=_num("positive"), default=None, help="speed limit line (default the problem's)")
    pl.add_argument(
        "--a-max", type=_num("positive"), default=None, help="acceleration limit line (default the problem's)"
    )
    pl.add_argument("--tau", type=_num("positive"), default=1.0, help="time scale of the limits plot")
    pl.add_argument(
        "--frames", type=_num("count", 2, MAX_FRAMES), default=60, help=f"frames of the GIF (2 to {MAX_FRAMES})"
    )
    pl.add_argument(
        "--sequence",
        nargs="+",
        metavar="FORMATION",
        default=None,
        help="with a library and --kind html: the sequence of formations the viewer plays",
    )
    pl.set_defaults(run=_cmd_plot)
