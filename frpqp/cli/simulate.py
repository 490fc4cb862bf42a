"""``frpqp simulate``: the hybrid system flying a library's formations (batches, wind, events, replanning)."""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from ..errors import InputError
from ._common import EXIT_INFEASIBLE, EXIT_OK, _fmt, _note, _num, _number_list, _progress


def _cmd_simulate(args: argparse.Namespace) -> int:

    from ..executors import executor_for
    from ..hybrid.batch import simulate_batch
    from ..hybrid.tracking import Wind
    from ..io import load_library, write_json_atomic

    lib = load_library(args.library)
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
    from ..hybrid.events import FormationCommanded, OffPlan, VehicleLeaves, ZoneAppears
    from ..obstacles import Cylinder, Sphere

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
    from ..hybrid.inflight import simulate_inflight
    from ..hybrid.legs import library_legs
    from ..io import encode_number, load_events, write_json_atomic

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


def add_parser(verbs: Any, parents: dict[str, argparse.ArgumentParser]) -> None:
    """Add ``simulate`` to the verbs of the ``frpqp`` parser."""
    sim = verbs.add_parser(
        "simulate",
        parents=[parents["cluster"]],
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
    sim.add_argument("--deadline", type=float, default=None, help="seconds per replan (default half a period)")
    sim.add_argument("--no-replan", action="store_true", help="fly the legs as planned whatever happens")
    sim.add_argument("-o", "--output", metavar="RUNS.json", help="write the run summaries (JSON)")
    sim.set_defaults(run=_cmd_simulate)
