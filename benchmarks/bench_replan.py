"""Replanning in flight at 10 Hz (issue 17): latency, certified share, and the same flights without replanning.

Cases:

- the paper's 4 vehicles, first leg (line -> diamond, time-scaled), UAV1 in wind with its slow loop,
  a keep-out zone that appears on a vehicle's path; replans from the measured state and from the
  reference (off-plan tolerance 0.1 eps);
- rho = 5 swarms (Luis & Schoellig's protocol, eps 0.35 m, T 10 s, K 6), N = 20 and N = 100, in
  mid-flight: a zone appears on a vehicle's path at 3 s, a new goal (back to the start) at 6 s.

For each: the latencies (median, p99, max) and statuses of every replan, the flown minimum
separation and clearance, the incursions, the flight's duration and how many replans found the
group held at rest by a fallback (its solve going on over them); the same flight with a deadline
of one period instead of the default half period (``DEADLINE_SHARE``: what the policy costs); the
same flight without replanning; a cold solve from the state of the zone's replan beside the warm
one. Run:
``python benchmarks/bench_replan.py`` (``--quick``: N = 20 only). Writes
``benchmarks/results/bench_replan.json`` and prints Markdown. The machine is shared: the times
are wall-clock and depend on its load (printed).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Any


def _blas_threads(argv: list[str]) -> str:
    """BLAS threads for the run (``--blas-threads N``, default 1; 0: the library's default), set before numpy loads.

    A replan is a real-time loop of many small matrix products: on a shared 2-core machine OpenBLAS's
    threads made a 20-vehicle certificate 5x slower in CPU time (23 ms against 4.5 ms), so the
    benchmark pins BLAS to one thread as a flight computer's loop would, and says so.
    """
    n = "1"
    if "--blas-threads" in argv:
        n = argv[argv.index("--blas-threads") + 1]
    if n != "0":
        for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
            os.environ[var] = n
    return n if n != "0" else "library default"


BLAS_THREADS = _blas_threads(sys.argv)

import numpy as np  # noqa: E402

import frpqp  # noqa: E402
from frpqp.hybrid.events import FormationCommanded, ZoneAppears  # noqa: E402
from frpqp.hybrid.inflight import DEADLINE_SHARE, simulate_inflight  # noqa: E402
from frpqp.hybrid.legs import library_legs  # noqa: E402
from frpqp.hybrid.tracking import Wind  # noqa: E402
from frpqp.paper.run import REAL_OMEGA_N, paper_library  # noqa: E402
from frpqp.problem import pairwise_min_distance  # noqa: E402
from frpqp.swarm import random_transition  # noqa: E402

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from harness import git_commit, machine, versions  # noqa: E402

PERIOD = 0.1  # the replan period of 10 Hz (s)

# (the case's suffix, simulate_inflight's deadline): the default, then one whole period beside it
DEADLINES = (("", None), (", deadline one period", PERIOD))


def _stats(run: Any, deadline: float | None = None) -> dict[str, Any]:
    lat = 1e3 * run.latencies()
    st = run.statuses()
    n = max(len(run.replans), 1)
    certified = st.get("kept", 0) + st.get("replanned", 0)
    return {
        "deadline_ms": 1e3 * (DEADLINE_SHARE * PERIOD if deadline is None else deadline),
        "replans": len(run.replans),
        "statuses": st,
        "median_ms": float(np.median(lat)) if lat.size else None,
        "p99_ms": float(np.percentile(lat, 99)) if lat.size else None,
        "max_ms": float(lat.max()) if lat.size else None,
        "certified_share": certified / n,
        "fallback_share": st.get("fallback", 0) / n,
        "failed": st.get("failed", 0),
        "min_separation": run.min_separation,
        "eps": run.eps,
        "tracking_bound": run.tracking_bound,
        "below_eps_steps": int(np.sum(run.separation < run.eps)),
        "min_clearance": run.min_clearance,
        "incursions": run.incursions,
        "flight_s": float(run.t[-1]),
        "held_replans": sum(1 for r in run.replans if r.reason.startswith("braking already")),
        # what the replans overran their own deadline by (a replan while braking has ten; see docs/replanning.md)
        "overruns": sum(1 for r in run.replans if r.latency > r.deadline),
        "max_overrun_ms": max((1e3 * (r.latency - r.deadline) for r in run.replans), default=None),
    }


def _cold_vs_warm(plan: Any, run: Any, t_zone: float) -> dict[str, Any]:
    """The zone's replan again from the flown state at that time: warm (frpqp.replan) and cold (solve)."""
    k = int(np.searchsorted(run.t, t_zone))
    p = run.actual[k]
    v = (run.actual[k + 1] - run.actual[k - 1]) / (run.t[k + 1] - run.t[k - 1])
    state = frpqp.Configuration(p, v, plan.acceleration(t_zone))
    dmin, _, _ = pairwise_min_distance(p)
    if dmin < plan.problem.eps:  # flown closer than eps (tracking): from the plan's own state, as the simulator does
        state = frpqp.Configuration(plan.position(t_zone), plan.velocity(t_zone), plan.acceleration(t_zone))
    zone = run.zones[0][1]
    t0 = time.perf_counter()
    try:
        r = frpqp.replan(plan, t_zone, state, obstacles=[zone])
        warm = {"ms": 1e3 * (time.perf_counter() - t0), "status": r.status, "iterations": r.solution.iterations}
    except frpqp.FrpqpError as exc:
        warm = {"ms": 1e3 * (time.perf_counter() - t0), "status": f"error: {type(exc).__name__}"}
    pr = plan.problem
    t0 = time.perf_counter()
    try:
        sol = frpqp.solve(
            state, pr.final, T=pr.T - t_zone, eps=pr.eps, K=pr.K, ellipsoid=pr.ellipsoid, obstacles=[zone]
        )
        cold = {"ms": 1e3 * (time.perf_counter() - t0), "iterations": sol.iterations, "cost": sol.cost}
    except frpqp.FrpqpError as exc:
        cold = {"ms": 1e3 * (time.perf_counter() - t0), "status": f"error: {type(exc).__name__}"}
    return {"warm": warm, "cold": cold}


def paper_case() -> list[dict[str, Any]]:
    paper = frpqp.paper
    legs, modes = library_legs(
        paper_library(), ["line", "diamond"], center=paper.center, v_max=paper.v_max, a_max=paper.a_max
    )
    leg = legs[0]
    t_zone = 0.3 * leg.T
    zone = frpqp.Cylinder(leg.position(0.5 * leg.T)[3], 2.0)  # vehicle 3 (virtual) at mid-leg
    wind = [Wind((0,), np.array([0.15, -0.1]), gust=0.2, gust_time=3.0)]
    omega = np.full(4, frpqp.paper.omega_n)
    omega[0] = REAL_OMEGA_N
    common = dict(wind=wind, omega_n=omega, eta=frpqp.paper.eta, noise=np.array([0.02, 0, 0, 0]), modes=modes)
    out = []
    for suffix, deadline in DEADLINES:
        for mode in ("measured", "reference"):
            t0 = time.perf_counter()
            run = simulate_inflight(leg, [ZoneAppears(t_zone, zone)], replan_from=mode, deadline=deadline, **common)
            case = f"paper, 4 vehicles, wind, pop-up zone, from the {mode} state{suffix}"
            rec = {"case": case, **_stats(run, deadline)}
            rec["wall_s"] = time.perf_counter() - t0
            if mode == "measured" and deadline is None:
                rec["cold_vs_warm"] = _cold_vs_warm(leg, run, t_zone)
            out.append(rec)
    blind = simulate_inflight(leg, [ZoneAppears(t_zone, zone)], replan=False, **common)
    out.append({"case": "paper, same flight without replanning", **_stats(blind)})
    return out


def swarm_case(n: int, seed: int = 0) -> list[dict[str, Any]]:
    start, goal = random_transition(n, density=5.0, seed=seed)
    t0 = time.perf_counter()
    plan = frpqp.solve(start, goal, T=10.0, eps=0.35, K=6)
    plan_s = time.perf_counter() - t0
    # the vehicle that moves the most: a zone on its path at mid-flight, known at 3 s
    who = int(np.argmax(np.linalg.norm(goal - start, axis=1)))
    center = plan.position(5.0)[who]
    others = np.delete(np.concatenate([start, goal]), [who, n + who], axis=0)
    radius = float(min(0.3, 0.5 * (np.min(np.linalg.norm(others - center, axis=1)))))
    zone = frpqp.Sphere(center, radius)
    events = [ZoneAppears(3.0, zone), FormationCommanded(6.0, start, T=6.0, name="back to the start")]
    out = []
    for suffix, deadline in DEADLINES:
        for mode in ("measured", "reference"):
            t0 = time.perf_counter()
            run = simulate_inflight(plan, events, replan_from=mode, hold=0.5, deadline=deadline)
            case = f"rho = 5, N = {n}, zone at 3 s + new goal at 6 s, from the {mode} state{suffix}"
            rec = {"case": case, **_stats(run, deadline)}
            rec["wall_s"] = time.perf_counter() - t0
            rec["plan_s"] = plan_s
            if mode == "measured" and deadline is None:
                rec["cold_vs_warm"] = _cold_vs_warm(plan, run, 3.0)
            out.append(rec)
    blind = simulate_inflight(plan, events, replan=False, hold=0.5)
    out.append({"case": f"rho = 5, N = {n}, same flight without replanning", **_stats(blind)})
    return out


def _ms(x: Any) -> str:
    return "" if x is None else f"{x:.1f}"


def markdown(records: list[dict[str, Any]], meta: dict[str, Any]) -> str:
    lines = [
        "## Issue 17: replanning in flight at 10 Hz",
        "",
        f"- Command: `{meta['command']}`; commit {meta['commit']}; {meta['date']}",
        f"- Machine: {meta['machine']}; load average before/after {meta['load_before']} / {meta['load_after']}",
        f"- BLAS threads: {meta['blas_threads']} (a replan is a loop of small matrix products; `--blas-threads 0` "
        "leaves the library's default)",
        "- Latencies are wall-clock: a loaded 2-core machine stretches them (the load averages above say how "
        "loaded this one was; compare rows measured together).",
        "",
        f"- Deadline: {1e3 * DEADLINE_SHARE * PERIOD:.0f} ms per replan by default (`DEADLINE_SHARE` "
        f"{DEADLINE_SHARE:g} of the {1e3 * PERIOD:.0f} ms period); the rows ending in 'deadline one period' fly "
        "the same flights with 100 ms, the cost of the default beside them (fallbacks, held replans, flight duration).",
        "- Overruns: the replans whose latency passed their own deadline (a replan while braking has ten), and "
        "the largest latency minus deadline (negative: every replan ended in time). Each flight calibrates the "
        "replans' budget before t = 0 (`frpqp.hybrid.calibrate.calibrate`, outside any latency).",
        "",
        "| case | deadline (ms) | replans | median / p99 / max (ms) | kept / replanned / fallback / failed | "
        "certified | flown min sep (eps - bound) | min clearance | incursions | flight (s), held replans | "
        "overruns, max (ms) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in records:
        st = r["statuses"]
        counts = "/".join(str(st.get(k, 0)) for k in ("kept", "replanned", "fallback", "failed"))
        lat = f"{_ms(r['median_ms'])} / {_ms(r['p99_ms'])} / {_ms(r['max_ms'])}" if r["replans"] else "-"
        share = f"{100 * r['certified_share']:.0f} %" if r["replans"] else "-"
        sep = f"{r['min_separation']:.4g} ({r['eps'] - r['tracking_bound']:.4g})"
        clear = f"{r['min_clearance']:.3g}"
        flight = f"{r['flight_s']:.1f}, {r['held_replans']}"
        dl = f"{r['deadline_ms']:.0f}" if r["replans"] else "-"
        over = f"{r['overruns']}, {r['max_overrun_ms']:+.1f}" if r["replans"] else "-"
        lines.append(
            f"| {r['case']} | {dl} | {r['replans']} | {lat} | {counts} | {share} | {sep} | {clear} | "
            f"{r['incursions']} | {flight} | {over} |"
        )
    lines.append("")
    for r in records:
        if "cold_vs_warm" in r:
            cw = r["cold_vs_warm"]
            lines.append(
                f"- {r['case']}: the zone's replan from the flown state again, warm (`frpqp.replan`) "
                f"{cw['warm']['ms']:.1f} ms ({cw['warm'].get('status')}), cold (`frpqp.solve` from the same state) "
                f"{cw['cold']['ms']:.1f} ms ({cw['cold'].get('iterations', cw['cold'].get('status'))} iterations)"
            )
    return "\n".join(lines) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="the paper and N = 20 only")
    ap.add_argument("--out", default=str(HERE / "results"), help="folder of bench_replan.json and .md")
    ap.add_argument("--blas-threads", default="1", help="BLAS threads (default 1; 0: the library's default)")
    args = ap.parse_args()
    meta = {
        "command": "python benchmarks/bench_replan.py"
        + (" --quick" if args.quick else "")
        + (f" --blas-threads {args.blas_threads}" if args.blas_threads != "1" else ""),
        "blas_threads": BLAS_THREADS,
        "commit": git_commit(),
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "machine": "; ".join(f"{k} {v}" for k, v in machine().items()),
        "versions": versions(["numpy", "scipy", "daqp", "clarabel", "osqp"]),
        "load_before": " ".join(f"{x:.2f}" for x in os.getloadavg()),
    }
    records = paper_case() + swarm_case(20)
    if not args.quick:
        records += swarm_case(100)
    meta["load_after"] = " ".join(f"{x:.2f}" for x in os.getloadavg())
    out = Path(args.out) / "bench_replan.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"meta": meta, "records": records}, indent=1, default=str))
    md = markdown(records, meta)
    (out.parent / "bench_replan.md").write_text(md)
    print(md)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
