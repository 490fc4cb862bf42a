"""Drone shows at record scale: assigned rho = 5 transitions of N = 4,096 and 10,000, and the goal assignment alone.

Each case is the protocol of frpqp.swarm (rho = 5, eps = 0.35 m, T = 10 s, K = 6, seed 0) with
``assign=True`` and frpqp's defaults, in a forked child (harness.run_case): the solve time
(assignment included, instance generation not), the child's peak RSS, J / LB, certified.
Then the assignment alone (frpqp.plan.assignment.optimal_assignment: time, rounds, candidate
pairs, the proven gap), and with ``--dense`` scipy's dense linear_sum_assignment beside it.
``--profile`` adds the top functions of the N = 4,096 solve. ``--shapes`` adds assigned
shape-to-shape transitions of a show at each N (sphere -> grid -> ring -> logo -> sphere,
:func:`frpqp.instances.shapes.show_shape`, points ``--spacing`` apart, eps ``--eps``, T = 20 s),
each row with the assignment the solve made (recorded in the child as it is returned: its time,
method, rounds, candidate pairs and proven gap); ``--profile`` profiles them too.

    .venv/bin/python benchmarks/bench_show.py [--n 4096 10000] [--dense] [--profile] [--shapes]
"""

from __future__ import annotations

import argparse
import resource
import sys
import time
from typing import Any

import numpy as np
from harness import Recorder, execute, fork, git_commit, loadavg, machine, run_case, versions, warm

from frpqp.plan import assignment as assignment_module
from frpqp.plan.assignment import optimal_assignment
from frpqp.swarm import random_transition


def assignment_case(n: int, dense: bool) -> dict[str, Any]:
    start, goal = random_transition(n, density=5.0, seed=0)
    t0 = time.perf_counter()
    a = optimal_assignment(start, goal)
    out: dict[str, Any] = {
        "n": n,
        "time": time.perf_counter() - t0,
        "method": a.method,
        "rounds": a.rounds,
        "candidates": a.candidates,
        "cost": a.cost,
        "lower_bound": a.lower_bound,
        "gap": a.gap,
    }
    if dense:
        from scipy.optimize import linear_sum_assignment

        t0 = time.perf_counter()
        cost = np.sum((start[:, None, :] - goal[None, :, :]) ** 2, axis=-1)
        r, c = linear_sum_assignment(cost)
        out["dense_time"] = time.perf_counter() - t0
        out["dense_cost"] = float(cost[r, c].sum())
    out["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return out


def _recording_child(spec: dict[str, Any], conn: Any) -> None:
    """``execute(spec)``, with the goal assignment the solve makes recorded (time and what it proved)."""
    made: list[dict[str, Any]] = []
    inner = assignment_module.optimal_assignment

    def recorded(start: Any, goal: Any) -> Any:
        t0 = time.perf_counter()
        a = inner(start, goal)
        made.append(
            {
                "time": time.perf_counter() - t0,
                "method": a.method,
                "rounds": a.rounds,
                "candidates": a.candidates,
                "gap": a.gap,
            }
        )
        return a

    assignment_module.optimal_assignment = recorded  # this forked child's module only
    try:
        out = execute(spec)
    except BaseException as exc:  # noqa: BLE001 - report, never hang the parent
        out = {"certified": False, "error": f"{type(exc).__name__}: {str(exc)[:300]}"}
    if made:
        out["assignment"] = made[-1]
    out["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    conn.send(out)
    conn.close()


def shape_case(spec: dict[str, Any], budget: float) -> dict[str, Any]:
    """One shape-to-shape transition in a forked child, killed after ``budget`` s; its assignment recorded."""
    warm(str(spec["solver"]), True)
    child = fork(_recording_child, spec)
    if child.conn.poll(budget):
        try:
            out: dict[str, Any] = child.conn.recv()
        except EOFError:
            out = {"certified": False, "error": "child died without an answer"}
    else:
        out = {"certified": False, "timeout": True, "time": None, "error": f"timeout: no answer within {budget:g} s"}
    child.kill()
    out["wall"] = time.perf_counter() - child.t0
    out["spec"] = {k: v for k, v in spec.items() if k != "profile"}
    return out


def _assignment_text(a: dict[str, Any] | None) -> str:
    if not a:
        return "assignment not reached"
    return (
        f"assignment {a['time']:.2f} s ({a['method']}, {a['rounds']} rounds, {a['candidates']} pairs, "
        f"proven gap {a['gap']:.1e})"
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="+", default=[4096, 10000])
    ap.add_argument("--budget", type=float, default=1200.0)
    ap.add_argument("--dense", action="store_true", help="also time scipy's dense assignment (N <= 4096)")
    ap.add_argument("--profile", action="store_true")
    ap.add_argument("--skip-solve", action="store_true", help="no protocol solves (the assignment, and --shapes)")
    ap.add_argument("--shapes", action="store_true", help="also shape-to-shape transitions at each N")
    ap.add_argument("--spacing", type=float, default=1.0, help="the shapes' smallest spacing (m)")
    ap.add_argument("--eps", type=float, default=0.5, help="the shapes' separation (m)")
    args = ap.parse_args(argv)
    rec = Recorder("bench_show")
    rec.add(
        "meta",
        {"machine": machine(), "versions": versions(["numpy", "scipy", "clarabel", "daqp"])},
        commit=git_commit(),
        command=" ".join(["bench_show.py", *(argv if argv is not None else sys.argv[1:])]),
    )
    for n in args.n:
        a = assignment_case(n, args.dense and n <= 4096)
        rec.add(f"assignment N{n}", a)
        dense = f", dense {a['dense_time']:.2f} s (cost {a['dense_cost']:.6f})" if "dense_time" in a else ""
        print(
            f"assignment N={n}: {a['time']:.2f} s, {a['method']}, {a['rounds']} rounds, {a['candidates']} pairs, "
            f"cost {a['cost']:.6f}, proven gap {a['gap']:.1e}{dense}",
            flush=True,
        )
    for n in [] if args.skip_solve else args.n:
        spec = dict(instance="protocol", n=n, rho=5.0, seed=0, assign=True, solver="auto")
        if args.profile and n == 4096:
            spec["profile"] = True
            spec["profile_top"] = 30
        r = run_case(spec, args.budget)
        rec.add(f"rho5 optimal N{n}", r)
        print(
            f"rho5 assigned N={n}: certified {r.get('certified')}, {r.get('time')} s, peak RSS "
            f"{r.get('peak_rss_mb', float('nan')):.0f} MB, J/LB {r.get('j_lb')}, iterations {r.get('iterations')}, "
            f"{r.get('error', '')}",
            flush=True,
        )
        if "profile" in r:
            print(r["profile"], flush=True)
    if args.shapes:
        shapes = ["sphere", "grid", "ring", "logo", "sphere"]
        for n in args.n:
            for a, b in zip(shapes, shapes[1:], strict=False):
                spec: dict[str, Any] = {
                    "instance": "shapes",
                    "from": a,
                    "to": b,
                    "n": n,
                    "spacing": args.spacing,
                    "eps": args.eps,
                    "T": 20.0,
                    "assign": True,
                    "solver": "auto",
                }
                if args.profile:
                    spec.update(profile=True, profile_top=30)
                r = shape_case(spec, args.budget)
                rec.add(f"shapes {a}-{b} N{n}", r)
                t = r.get("time")
                print(
                    f"shapes {a} -> {b} N={n} (spacing {args.spacing} m, eps {args.eps} m): certified "
                    f"{r.get('certified')}, {'-' if t is None else f'{t:.2f}'} s, peak RSS "
                    f"{r.get('peak_rss_mb', float('nan')):.0f} MB, J/LB {r.get('j_lb')}, iterations "
                    f"{r.get('iterations')}; {_assignment_text(r.get('assignment'))} {r.get('error', '')}",
                    flush=True,
                )
                if "profile" in r:
                    print(r["profile"], flush=True)
    rec.add("end", {"loadavg": loadavg()})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
