"""``frpqp paper``: the paper's experiment end to end (library, runs, figures)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from ._common import EXIT_INFEASIBLE, EXIT_OK, _fmt, _note, _num, _progress, _stdout_to_stderr


def _cmd_paper(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from .. import paper
    from ..io import dump_library, load_library
    from ..paper.run import paper_library

    out = Path(args.output)
    if args.library:
        lib = load_library(args.library)
    else:
        with _stdout_to_stderr():
            lib = paper_library(progress=_progress(args))
        dump_library(lib, out / "library.json")
        _note(f"wrote {out / 'library.json'}")
    for (a, b), r in lib.entries.items():
        _note(
            f"  {a} -> {b}: J = {r.cost:.6g}, min separation {r.certificate.min_separation:.6g} m "
            f"(eps {paper.eps:g}), {r.iterations} iterations"
        )
    records = []
    with tqdm(total=len(args.communication), desc="experiment", disable=True if args.no_progress else None) as bar:
        for communication in args.communication:
            records.append(
                paper.experiment(seed=args.seed, wind=not args.no_wind, communication=communication, library=lib)
            )
            bar.update()
    status = EXIT_OK
    for rec in records:
        err = np.linalg.norm(rec.actual - rec.desired, axis=-1)
        _note(
            f"{rec.communication}: {rec.status} after {rec.t[-1]:.1f} s; modes {' -> '.join(rec.modes)}; "
            f"max tracking error UAV1 {err[:, 0].max():.3f} m, virtual {err[:, 1:].max():.2e} m"
        )
        if rec.status != "completed":
            status = EXIT_INFEASIBLE
        if not args.no_figures:
            from ..paper.figures import all_figures

            for path in all_figures(rec, out):
                _note(f"wrote {path}")
    return status


def add_parser(verbs: Any, parents: dict[str, argparse.ArgumentParser]) -> None:
    """Add ``paper`` to the verbs of the ``frpqp`` parser."""
    pp = verbs.add_parser(
        "paper",
        help="the paper's experiment end to end (library, runs, figures)",
        description="Build the paper's library (line, diamond, wedge, rectangle), fly the experiment "
        "with UAV1 in wind (synchronous and asynchronous switching) and write Figures 5, 6 "
        "and the automaton's state diagram.",
        **_fmt(
            "  frpqp paper -o out/\n"
            "  frpqp paper -o out/ --communication async --seed 3\n"
            "  frpqp paper -o out/ --library out/library.json --no-figures"
        ),
    )
    pp.add_argument("-o", "--output", metavar="DIR", default="out", help="output directory (default out)")
    pp.add_argument("--communication", nargs="+", choices=("sync", "async"), default=["sync", "async"])
    pp.add_argument("--seed", type=_num("count"), default=0)
    pp.add_argument("--no-wind", action="store_true", help="no wind on UAV1")
    pp.add_argument("--library", metavar="LIB.json", help="use this library instead of building it")
    pp.add_argument("--no-figures", action="store_true", help="only the runs and their summary")
    pp.set_defaults(run=_cmd_paper)
