"""The ``frpqp`` command line: solve, build libraries, simulate, plot, export, the paper.

Longer than 500 lines: one argparse parser, every verb with its help and examples; each verb's body is short.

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
import os
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any, NoReturn

from .errors import FrpqpError, InfeasibleError, InputError, SolverError

__all__ = ["main", "EXIT_OK", "EXIT_INFEASIBLE", "EXIT_INPUT", "EXIT_SOLVER", "EXIT_INTERNAL"]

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
    from .hybrid.library import LibraryError
    from .io import DocumentError, DocumentNotFoundError

    if isinstance(exc, DocumentNotFoundError) or "no such file" in str(exc):
        return " (check the path)"
    if isinstance(exc, (DocumentError, LibraryError)):
        return " (fix that field; the schemas are in docs/file-formats.md)"
    from .errors import BackendError, BackendNotInstalledError, SeparationError

    if isinstance(exc, SeparationError):
        return " (move the vehicles apart or lower eps)"
    if isinstance(exc, BackendError) and not isinstance(exc, BackendNotInstalledError):
        from .qp import available_backends

        return f" (installed backends: {', '.join(available_backends())})"
    return ""


def _one_line(text: str) -> str:
    return " ".join(text.split())


# --------------------------------------------------------------------------- verbs


def _cmd_solve(args: argparse.Namespace) -> int:
    from .api import solve_problem
    from .io import load_problem
    from .units import check_units

    problem = load_problem(args.problem)
    if args.min_time:
        return _solve_min_time(args, problem)
    if not args.no_unit_check:
        check_units(problem)
    from tqdm import tqdm

    # No total: a solve stops after a few QPs, far below max_iter.
    with _stdout_to_stderr(), tqdm(desc="SCP iterations", unit="QP", disable=True if args.no_progress else None) as bar:
        sol = solve_problem(
            problem,
            backend=_backend(args.backend),
            tol=args.tol,
            max_iter=args.max_iter,
            assign=args.assign,
            method=args.method,
            callback=lambda it, traj: bar.update(),
        )
    return _write_solution(args, sol)


def _solve_min_time(args: argparse.Namespace, problem: Any) -> int:
    """``frpqp solve --min-time``: the problem's T is only where the search starts from; its limits bind."""
    import dataclasses

    from .hybrid.mintime import solve_min_time

    if problem.v_max is None and problem.a_max is None:
        raise InputError("--min-time: the problem document needs v_max or a_max")
    if args.assign:
        raise InputError("--min-time: not with --assign (assign the goals in the document first)")
    rest = {
        f.name: getattr(problem, f.name)
        for f in dataclasses.fields(problem)
        if f.name not in ("initial", "final", "T", "eps", "v_max", "a_max")
    }
    with _stdout_to_stderr():
        sol = solve_min_time(
            problem.initial,
            problem.final,
            problem.eps,
            v_max=problem.v_max,
            a_max=problem.a_max,
            rtol=args.rtol,
            backend=_backend(args.backend),
            tol=args.tol,
            max_iter=args.max_iter,
            method=args.method,
            **rest,
        )
    if not args.quiet:
        _note(f"minimum time T = {sol.T:.6g} s (within {args.rtol:g} relative)")
    return _write_solution(args, sol)


def _write_solution(args: argparse.Namespace, sol: Any) -> int:
    from .io import dump_solution, dumps, solution_to_dict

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


def _cmd_library_build(args: argparse.Namespace) -> int:
    from .executors import executor_for
    from .hybrid.library import build_library
    from .io import LibraryFile, load_formations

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
            backend=args.backend,
            tol=args.tol,
            max_iter=args.max_iter,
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


def _cmd_library_show(args: argparse.Namespace) -> int:
    lib = _load_library(args.library)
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


def _load_library(path: str) -> Any:
    from .io import load_library

    return load_library(path)


def _cmd_simulate(args: argparse.Namespace) -> int:
    import numpy as np

    from .executors import executor_for
    from .hybrid.batch import simulate_batch
    from .hybrid.tracking import Wind
    from .io import write_json_atomic

    lib = _load_library(args.library)
    seeds = args.seeds if args.seeds else list(range(args.runs))
    winds = []
    if args.wind is not None:
        n = next(iter(lib.formations.values())).n_vehicles
        vehicles = args.wind_vehicles if args.wind_vehicles else list(range(n))
        winds = [Wind(tuple(vehicles), np.asarray(args.wind, dtype=float), gust=args.gust)]
    options: dict[str, Any] = {
        "communication": args.communication,
        "loss": args.loss,
        "dt": args.dt,
        "hold": args.hold,
        "noise": args.noise,
    }
    for key in ("center", "v_max", "a_max", "radius"):
        if getattr(args, key) is not None:
            options[key] = getattr(args, key)
    if args.event or args.events or args.replan_hz is not None or args.no_replan:
        return _simulate_inflight(args, lib, seeds, winds)
    with executor_for(args.scheduler, args.workers, args.scheduler_timeout) as ex:
        runs = simulate_batch(lib, args.sequence, seeds, executor=ex, progress=_progress(args), wind=winds, **options)
    for r in runs:
        errs = ", ".join(f"{e:.3g}" for e in r.max_error)
        _note(
            f"seed {r.seed}: {r.status} after {r.duration:.2f} s, {len(r.switch_times)} switches, "
            f"{r.violations} invariant violations, max tracking error [{errs}] m"
        )
    if args.output:
        write_json_atomic(
            {
                "format": "frpqp.runs",
                "version": 1,
                "library": str(args.library),
                "sequence": list(args.sequence),
                "runs": [r.to_json() for r in runs],
            },
            args.output,
        )
        _note(f"wrote {args.output}")
    return EXIT_OK if all(r.status == "completed" for r in runs) else EXIT_INFEASIBLE


def _parse_event(spec: str, lib: Any, center: Any) -> Any:
    """One ``--event``: zone:T:X,Y[,Z]:R, cylinder:T:X,Y:R, leave:T:I, formation:T:NAME[:WITHIN], off-plan:TOL[:T]."""
    import numpy as np

    from .hybrid.events import FormationCommanded, OffPlan, VehicleLeaves, ZoneAppears
    from .obstacles import Cylinder, Sphere

    parts = spec.split(":")
    kind, rest = parts[0], parts[1:]
    forms = {"zone": 3, "cylinder": 3, "leave": 2, "formation": (2, 3), "off-plan": (1, 2)}
    want = forms.get(kind)
    counts = want if isinstance(want, tuple) else (want,)
    if want is None or len(rest) not in counts:
        raise InputError(
            f"--event: {spec!r} is not zone:TIME:X,Y[,Z]:RADIUS, cylinder:TIME:X,Y:RADIUS, leave:TIME:VEHICLE, "
            "formation:TIME:NAME[:WITHIN] or off-plan:TOLERANCE[:TIME]"
        )
    try:
        if kind in ("zone", "cylinder"):
            xyz = [float(x) for x in rest[1].split(",")]
            shape = Sphere if kind == "zone" else Cylinder
            return ZoneAppears(float(rest[0]), shape(np.asarray(xyz), float(rest[2])))
        if kind == "leave":
            return VehicleLeaves(float(rest[0]), int(rest[1]))
        if kind == "formation":
            if rest[1] not in lib.formations:
                raise InputError(f"unknown formation {rest[1]!r}; the library has {list(lib.formations)}")
            final = lib.formations[rest[1]].offsets + center
            return FormationCommanded(float(rest[0]), final, float(rest[2]) if len(rest) > 2 else None, rest[1])
        return OffPlan(float(rest[0]), float(rest[1]) if len(rest) > 1 else 0.0)
    except ValueError as exc:  # InputError included: the message names the field
        raise InputError(f"--event {spec!r}: {exc}") from None


def _simulate_inflight(args: argparse.Namespace, lib: Any, seeds: list[int], winds: list[Any]) -> int:
    """``frpqp simulate`` with events or ``--replan-hz``: the flight replans in the air."""
    import numpy as np

    from .hybrid.inflight import simulate_inflight
    from .hybrid.legs import library_legs
    from .io import encode_number, load_events, write_json_atomic

    if args.communication != "sync":
        raise InputError("--communication: a flight that replans is synchronous (one ground station replans)")
    if args.replan_hz is not None and not args.replan_hz > 0:
        raise InputError(f"--replan-hz: expected a positive rate, got {args.replan_hz:g}")
    legs, modes = library_legs(lib, args.sequence, center=args.center, v_max=args.v_max, a_max=args.a_max)
    center = legs[0].problem.initial.p[0] - lib.formations[args.sequence[0]].offsets[0]
    events = [_parse_event(spec, lib, center) for spec in args.event or ()]
    for path in args.events or ():
        events += load_events(path)
    failed = False
    runs = []
    for seed in seeds:
        run = simulate_inflight(
            legs,
            events,
            replan_hz=10.0 if args.replan_hz is None else args.replan_hz,
            replan=not args.no_replan,
            replan_from=args.replan_from,
            deadline=args.deadline,
            dt=args.dt,
            hold=args.hold,
            wind=winds,
            noise=args.noise,
            modes=modes,
            seed=seed,
        )
        lat = 1e3 * run.latencies()
        stat = ", ".join(f"{n} {k}" for k, n in sorted(run.statuses().items()))
        times = (
            f"latency median {np.median(lat):.1f} / p99 {np.percentile(lat, 99):.1f} / max {lat.max():.1f} ms"
            if lat.size
            else "no replans"
        )
        _note(
            f"seed {seed}: {len(run.replans)} replans ({stat or 'none'}), {times}; flown min separation "
            f"{run.min_separation:.4g} m (eps {run.eps:g}), min clearance {run.min_clearance:.4g} m, "
            f"{run.incursions} incursions"
        )
        failed |= run.incursions > 0 or "failed" in run.statuses()
        runs.append(
            {
                "seed": seed,
                "min_separation": encode_number(run.min_separation),
                "min_clearance": encode_number(run.min_clearance),
                "incursions": run.incursions,
                "tracking_error": run.tracking_error,
                "replans": [
                    {
                        "time": r.time,
                        "latency": r.latency,
                        "status": r.status,
                        "trigger": r.trigger,
                        "min_separation": encode_number(r.min_separation),
                        "clearance": encode_number(r.clearance),
                        "cost": encode_number(r.cost),
                    }
                    for r in run.replans
                ],
            }
        )
    if args.output:
        doc = {"format": "frpqp.inflight", "version": 1, "library": str(args.library), "sequence": list(args.sequence)}
        write_json_atomic({**doc, "runs": runs}, args.output)
        _note(f"wrote {args.output}")
    return EXIT_INFEASIBLE if failed else EXIT_OK


_PLOTS = ("paths", "separation", "limits", "animation", "html")


def _cmd_plot(args: argparse.Namespace) -> int:
    from .io import library_from_dict, read_document, solution_from_dict

    doc, source = read_document(args.solution)
    kinds = list(_PLOTS[:3]) if not args.kind else list(dict.fromkeys(args.kind))
    if "all" in kinds:
        kinds = list(_PLOTS)
    out = Path(args.output)
    stem = Path(args.solution).stem
    if doc.get("format") == "frpqp.library":
        if kinds != ["html"]:
            raise InputError("--kind: a library document is drawn by the HTML viewer only (--kind html)")
        from .viz.html import to_html

        _note(f"wrote {to_html(library_from_dict(doc, source), out / f'{stem}.html', sequence=args.sequence)}")
        return EXIT_OK
    if args.sequence:
        raise InputError("--sequence: only with a library document")
    sol = solution_from_dict(doc, source)
    if "html" in kinds:  # the viewer needs no matplotlib
        from .viz.html import to_html

        _note(f"wrote {to_html(sol, out / f'{stem}.html')}")
        kinds.remove("html")
    if not kinds:
        return EXIT_OK
    from .viz import animation, figures  # matplotlib only now: the rest of the CLI starts without it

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


def _cmd_export(args: argparse.Namespace) -> int:
    from .io import export_crazyswarm, export_crazyswarm_sequence, export_samples, load_solution, read_document

    def plural(n: int, word: str) -> str:
        return f"{n} {word}{'' if n == 1 else 's'}"

    # A solution or a library document: told apart by its "format" field.
    doc, _ = read_document(args.solution)
    is_library = doc.get("format") == "frpqp.library"
    sequence = getattr(args, "sequence", None)
    if args.target == "skybrush":
        return _export_skybrush(args, is_library)
    if args.target == "crazyswarm" and is_library:
        from .io import load_library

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
        )
    else:
        path = export_samples(
            sol, args.output, rate=args.rate, tau=args.tau, altitude=args.altitude, scale=args.scale, offset=args.offset
        )
        _note(f"wrote {path}")
    return EXIT_OK


def _export_skybrush(args: argparse.Namespace, is_library: bool) -> int:
    from .io import load_library, load_solution
    from .io.skybrush import export_skybrush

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


def _cmd_paper(args: argparse.Namespace) -> int:
    import numpy as np
    from tqdm import tqdm

    from . import paper
    from .io import dump_library
    from .paper.run import paper_library

    out = Path(args.output)
    if args.library:
        lib = _load_library(args.library)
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
            from .paper.figures import all_figures

            for path in all_figures(rec, out):
                _note(f"wrote {path}")
    return status


# --------------------------------------------------------------------------- parser


def _num(kind: str, minimum: int | None = None, maximum: int | None = None) -> Callable[[str], Any]:
    """An argparse ``type`` reading a number under the rule of :mod:`frpqp.numbers` (refusals: one line, exit 2).

    ``kind`` as for :func:`frpqp.numbers.from_text`; ``"count"`` with ``minimum`` (default 0) and ``maximum``.
    """
    from .numbers import count, from_text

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


def build_parser() -> argparse.ArgumentParser:
    """Make the ``frpqp`` argument parser (every verb with examples in its ``--help``)."""
    from .version import __version__
    from .viz import MAX_FRAMES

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

    s = verbs.add_parser(
        "solve",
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
        "--backend",
        default="auto",
        help="QP backend, or a comma-separated list tried in order (default auto; "
        "auto: daqp for formation-size problems, clarabel beyond)",
    )
    s.add_argument(
        "--tol", type=_num("positive"), default=1e-4, help="relative cost decrease that stops (default 1e-4)"
    )
    s.add_argument("--max-iter", type=_num("count", 1), default=100, help="QPs at most (default 100)")
    s.add_argument(
        "--min-time",
        action="store_true",
        help="find the shortest T (within --rtol) that keeps the document's v_max and a_max",
    )
    s.add_argument("--rtol", type=_num("positive"), default=0.01, help="relative accuracy of --min-time (default 0.01)")
    s.add_argument(
        "--method",
        choices=("auto", "central", "split", "consensus"),
        default="auto",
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

    lib = verbs.add_parser(
        "library",
        help="build or show a reconfiguration library",
        description="Reconfiguration libraries: FRP solutions between formations.",
        **_fmt("  frpqp library build formations.json -o library.json\n  frpqp library show library.json"),
    )
    lib_verbs = lib.add_subparsers(dest="library_verb", metavar="ACTION", required=True)
    b = lib_verbs.add_parser(
        "build",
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
        "--backend", default="auto", help="QP backend (default auto: daqp for formation-size edges, clarabel beyond)"
    )
    b.add_argument("--tol", type=_num("positive"), default=1e-4)
    b.add_argument("--max-iter", type=_num("count", 1), default=100)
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
    b.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        default=None,
        help="Dask scheduler address (tcp://host:port), or 'local' for a local Dask cluster",
    )
    b.add_argument(
        "--scheduler-timeout",
        type=_num("positive"),
        default=10.0,
        metavar="S",
        help="seconds to wait for the scheduler (default 10)",
    )
    b.set_defaults(run=_cmd_library_build)
    sh = lib_verbs.add_parser(
        "show", help="list a library's edges and certificates", **_fmt("  frpqp library show library.json")
    )
    sh.add_argument("library", metavar="LIB.json")
    sh.set_defaults(run=_cmd_library_show)

    sim = verbs.add_parser(
        "simulate",
        help="fly a formation sequence with a library (hybrid automaton, wind, lossy links)",
        description="Fly a sequence of formations with a library's reconfigurations: the hybrid "
        "automaton switches on its guards, the controller time-scales to the limits, "
        "one run per seed. Exit 1 if a run does not complete.",
        **_fmt(
            "  frpqp simulate library.json --sequence line diamond wedge rectangle line\n"
            "  frpqp simulate library.json --sequence line wedge --wind 0.15 -0.1 --gust 0.2 "
            "--wind-vehicles 0\n"
            "  frpqp simulate library.json --sequence line diamond --communication async --loss 0.3 "
            "--runs 16 --workers 4 -o runs.json\n"
            "  frpqp simulate library.json --sequence line diamond --seeds 3 7 --scheduler tcp://head:8786\n"
            "  frpqp simulate library.json --sequence line diamond wedge --event cylinder:10:60,62:2 "
            "--event leave:70:2 --replan-hz 10 -o replans.json"
        ),
    )
    sim.add_argument("library", metavar="LIB.json")
    sim.add_argument(
        "--sequence", nargs="+", required=True, metavar="FORMATION", help="formations to fly, the first kept at t = 0"
    )
    sim.add_argument("--runs", type=_num("count", 1), default=1, help="runs, with seeds 0..RUNS-1 (default 1)")
    sim.add_argument("--seeds", type=_num("count"), nargs="+", default=None, help="explicit seeds, one run each")
    sim.add_argument("--communication", choices=("sync", "async"), default="sync")
    sim.add_argument("--loss", type=_num("probability"), default=0.2, help="message loss probability (async)")
    sim.add_argument("--wind", **_number_list("+", "A"), help="mean wind acceleration, m/s^2 per axis")
    sim.add_argument("--gust", type=_num("nonnegative"), default=0.0, help="gust standard deviation, m/s^2")
    sim.add_argument(
        "--wind-vehicles", type=_num("count"), nargs="+", default=None, help="vehicles in the wind (default all)"
    )
    sim.add_argument("--noise", type=_num("nonnegative"), default=0.0, help="sensor noise standard deviation (m, m/s)")
    sim.add_argument("--center", **_number_list("+", "X"), help="group center (default the library's)")
    sim.add_argument(
        "--v-max", type=_num("positive"), default=None, help="speed limit for time scaling (default the library's)"
    )
    sim.add_argument("--a-max", type=_num("positive"), default=None, help="acceleration limit (default the library's)")
    sim.add_argument("--radius", type=_num("positive"), default=None, help="guard ball radius, m (default eps/4)")
    sim.add_argument("--dt", type=_num("positive"), default=0.02, help="step, s (default 0.02)")
    sim.add_argument("--hold", type=_num("nonnegative"), default=5.0, help="time kept in each formation, s (default 5)")
    sim.add_argument("--workers", type=_num("count", 1), default=1, help="processes (default 1: this process)")
    sim.add_argument("--scheduler", metavar="ADDRESS", default=None, help="Dask scheduler address, or 'local'")
    sim.add_argument(
        "--scheduler-timeout",
        type=_num("positive"),
        default=10.0,
        metavar="S",
        help="seconds to wait for the scheduler (default 10)",
    )
    sim.add_argument(
        "--event",
        action="append",
        metavar="SPEC",
        help="an event of a flight that replans (repeatable): zone:TIME:X,Y[,Z]:RADIUS (a sphere), "
        "cylinder:TIME:X,Y:RADIUS, leave:TIME:VEHICLE, formation:TIME:NAME[:WITHIN], off-plan:TOLERANCE[:TIME]",
    )
    sim.add_argument("--events", action="append", metavar="EVENTS.json", help="an events document (repeatable)")
    sim.add_argument(
        "--replan-hz", type=float, default=None, help="replan in flight at this rate (default 10 with events)"
    )
    sim.add_argument("--replan-from", choices=("measured", "reference"), default="measured", help="replans start from")
    sim.add_argument("--deadline", type=float, default=None, help="seconds per replan (default one period)")
    sim.add_argument("--no-replan", action="store_true", help="fly the legs as planned whatever happens")
    sim.add_argument("-o", "--output", metavar="RUNS.json", help="write the run summaries (JSON)")
    sim.set_defaults(run=_cmd_simulate)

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
    return parser


# --------------------------------------------------------------------------- entry point


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit code (see the module docstring)."""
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


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
