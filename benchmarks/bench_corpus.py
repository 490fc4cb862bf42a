"""The adversarial corpus, solved with every persistent backend and checked densely.

Usage
-----
    .venv/bin/python benchmarks/bench_corpus.py                     # all instances, 4 backends
    .venv/bin/python benchmarks/bench_corpus.py --quick             # a 40-instance subset
    .venv/bin/python benchmarks/bench_corpus.py --backends auto,osqp --only antipodal2d,cube
    .venv/bin/python benchmarks/bench_corpus.py --render            # markdown from corpus.json only
    .venv/bin/python -m pytest benchmarks/bench_corpus.py           # the small pytest-benchmark test

The solves run in ``--workers`` (default 2) forked worker processes (the parent has imported
frpqp and solved a small instance with every backend, so imports and first-call set-up are not
timed). By default a worker is long-lived: it solves one instance after another, as a user's
process solving many problems does, and is replaced only when it is killed; with ``--fresh``
every solve gets a new fork (its first touch of the parent's memory, copy-on-write page faults
that no user's own process pays, is then timed too). The worker times ``frpqp.solve`` with
``time.perf_counter``, reports, then runs the independent dense check
(benchmarks/dense_check.py) on a certified answer; the parent kills a worker that has not
answered within ``--limit`` seconds (default 10: a timeout). Raw records go to
benchmarks/results/corpus.json, rewritten as the run goes; :func:`corpus_markdown` renders the
RESULTS.md section from them.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):  # 2 workers on 2 cores
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import datetime as dt  # noqa: E402
import gc  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import multiprocessing.connection as mpc  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import traceback  # noqa: E402
import warnings  # noqa: E402
from collections.abc import Iterable  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402
from tqdm import tqdm  # noqa: E402

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))

from corpus import CATEGORIES, Instance, corpus, lower_bound, quick_subset  # noqa: E402
from dense_check import check_solution  # noqa: E402
from harness import fmt_time, fork, loadavg, met, plain, table, write_json  # noqa: E402

import frpqp  # noqa: E402

RESULTS = HERE / "results" / "corpus.json"
BACKENDS = ("auto", "osqp", "clarabel", "daqp")
PERSISTENT = ("osqp", "clarabel", "daqp")
LIMIT = 10.0  #: hard wall-clock limit per solve (s): the worker is killed
OVER = 5.0  #: "over 5 s"
DENSE_LIMIT = 180.0  #: wall-clock limit of the dense check after a solve (s)
HEADING = "## The adversarial corpus: every persistent backend, checked densely"  #: its RESULTS.md section
WITHIN = 0.01  #: "within 1 % of the best backend's cost"


# ---- one solve, in a worker --------------------------------------------------------------------


def solve_record(inst: Instance, backend: str) -> tuple[dict[str, Any], Any]:
    """Solve ``inst`` with ``backend`` in this process; (record, solution or None).

    The record has ``status`` ("certified", "infeasible", "uncertified" or "error"), ``time``
    (s, ``frpqp.solve`` alone), and the cost, iterations, kind of failure and warnings.
    """
    rec: dict[str, Any] = {"name": inst.name, "category": inst.category, "backend": backend}
    sol = None
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            sol = frpqp.solve(**inst.kwargs, backend=backend)
            rec["time"] = time.perf_counter() - t0
            rec["cpu"] = time.process_time() - c0
            cert = sol.certificate
            rec.update(
                status="certified" if cert.holds else "uncertified",
                cost=float(sol.cost),
                iterations=int(sol.iterations),
                solver_status=str(sol.status),
                backend_used=str(getattr(sol, "backend", "")),
                cert_min_separation=plain(cert.min_separation),
            )
        except frpqp.InfeasibleError as exc:
            rec["time"] = time.perf_counter() - t0
            rec["cpu"] = time.process_time() - c0
            rec.update(
                status="infeasible",
                kind=str(exc.kind),
                pair=plain(exc.pair),
                fail_time=plain(exc.time),
                violation=plain(exc.violation),
                message=str(exc)[:300],
            )
        except Exception as exc:  # noqa: BLE001 - a failure is a result
            rec["time"] = time.perf_counter() - t0
            rec.update(
                status="error",
                error_type=type(exc).__name__,
                message=str(exc)[:300],
                traceback=traceback.format_exc()[-1500:],
            )
    if caught:
        rec["warnings"] = sorted({f"{w.category.__name__}: {str(w.message)[:160]}" for w in caught})
    return rec, sol


def _serve(conn: Any) -> None:
    """A long-lived worker: solve each ``(instance, backend)`` received until ``None`` or EOF."""
    while True:
        try:
            job = conn.recv()
        except (EOFError, OSError):
            return
        if job is None:
            return
        _worker(*job, conn, close=False)


def _worker(inst: Instance, backend: str, conn: Any, *, close: bool = True) -> None:
    try:
        rec, sol = solve_record(inst, backend)
        rec["dense_follows"] = sol is not None
        conn.send(("solve", rec))
        if sol is not None:
            try:
                dense = check_solution(sol, inst.kwargs)
            except Exception as exc:  # noqa: BLE001
                dense = {"check_error": f"{type(exc).__name__}: {exc}"[:300]}
            conn.send(("dense", dense))
    except BaseException as exc:  # noqa: BLE001 - never leave the parent waiting
        try:
            conn.send(
                (
                    "solve",
                    {
                        "status": "error",
                        "error_type": type(exc).__name__,
                        "message": str(exc)[:300],
                        "dense_follows": False,
                    },
                )
            )
        except Exception:  # noqa: BLE001
            pass
    finally:
        if close:
            conn.close()


# ---- the run -----------------------------------------------------------------------------------


def warm(backends: Iterable[str]) -> None:
    """Solve a small swap (and one with limits) with every backend, and dense-check it, here.

    Forked workers inherit what this imported and cached, so a solve's time is not first-call set-up.
    """
    start = np.array([[0.0, 0.0], [10.0, 0.0], [5.0, 5.0]])
    for b in backends:
        for kw in (dict(), dict(v_max=20.0, a_max=20.0, regions=[(0, [-1.0, -6.0], [11.0, 6.0])])):
            try:
                sol = frpqp.solve(start, start[[1, 2, 0]], T=5.0, eps=2.0, K=5, backend=b, **kw)
                check_solution(sol, dict(initial=start, final=start[[1, 2, 0]], T=5.0, eps=2.0, **kw))
            except Exception:  # noqa: BLE001 - warming only
                pass


def run_corpus(
    instances: list[Instance],
    backends: Iterable[str] = BACKENDS,
    *,
    workers: int = 2,
    limit: float = LIMIT,
    dense_limit: float = DENSE_LIMIT,
    path: Path | None = RESULTS,
    progress: bool = True,
    merge: bool = False,
    seed: int = 0,
    fresh: bool = False,
) -> dict[str, Any]:
    """Solve every instance with every backend in forked workers, each solve with a hard time limit.

    Parameters
    ----------
    instances : list of Instance
        What to solve.
    backends : iterable of str
        frpqp backends, passed as ``backend=...``.
    workers : int
        Worker processes at once.
    limit : float
        Seconds a solve may take before its worker is killed (a timeout).
    dense_limit : float
        Seconds the dense check may take after the solve.
    path : Path or None
        JSON file, rewritten as the run goes (None: not written).
    progress : bool
        Draw a progress bar on stderr.
    merge : bool
        Keep the records of ``path`` that this run does not redo.
    seed : int
        The corpus seed (recorded).
    fresh : bool
        A new forked worker for every solve, instead of long-lived workers that solve one
        instance after another (a killed one is replaced).

    Returns
    -------
    dict
        ``{"meta": ..., "instances": {name: summary with LB}, "records": [...]}``.
    """
    backends = list(backends)
    warm(backends)
    gc.collect()
    gc.freeze()  # forked workers then do not copy the parent's pages when their collector runs
    meta = dict(
        date=dt.datetime.now().isoformat(timespec="seconds"),
        seed=seed,
        backends=backends,
        limit=limit,
        over=OVER,
        workers=workers,
        worker_mode="fresh" if fresh else "long-lived",
        n_instances=len(instances),
        frpqp=getattr(frpqp, "__version__", "?"),
        python=sys.version.split()[0],
        cpu_count=os.cpu_count(),
        load_at_start=loadavg(),
    )
    info: dict[str, dict[str, Any]] = {}
    for inst in instances:
        s = inst.summary()
        try:
            s["LB"] = lower_bound(inst.kwargs)
        except Exception as exc:  # noqa: BLE001
            s["LB"], s["LB_error"] = None, repr(exc)[:200]
        info[inst.name] = s
    kept: list[dict[str, Any]] = []
    if merge and path is not None and path.exists():
        old = json.loads(path.read_text())
        redo = {(i.name, b) for i in instances for b in backends}
        kept = [r for r in old.get("records", []) if (r["name"], r["backend"]) not in redo]
        info = {**old.get("instances", {}), **info}
        meta["merged_from"] = old.get("meta")
    data: dict[str, Any] = {"meta": meta, "instances": info, "records": list(kept)}

    jobs = [(inst, b) for inst in instances for b in backends]
    # On a terminal the bar redraws in place; in a log, a line every 30 s.
    bar = tqdm(total=len(jobs), desc="corpus", disable=not progress, mininterval=0.2 if sys.stderr.isatty() else 30.0)
    counts: dict[str, int] = {}
    running: dict[Any, dict[str, Any]] = {}
    idle: list[Any] = []  # long-lived workers waiting for a job
    nxt = 0
    started = time.perf_counter()

    def finish(job: dict[str, Any], *, reuse: bool = False) -> None:
        child = job["child"]
        if reuse and not fresh and child.proc.is_alive():
            idle.append(child)
        else:
            child.kill()
            child.conn.close()
        rec = job["rec"]
        rec.setdefault("status", "error")
        rec["exitcode"] = child.proc.exitcode
        s = info.get(rec["name"], {})
        lb = s.get("LB")
        if rec.get("cost") is not None and lb:
            rec["ratio_lb"] = rec["cost"] / lb
        rec.pop("dense_follows", None)
        data["records"].append(rec)
        counts[rec["status"]] = counts.get(rec["status"], 0) + 1
        bar.set_postfix_str(" ".join(f"{k} {v}" for k, v in sorted(counts.items())), refresh=False)
        bar.update()
        if len(data["records"]) % 20 == 0 and path is not None:
            data["meta"]["elapsed"] = time.perf_counter() - started
            write_json(path, data)

    while nxt < len(jobs) or running:
        while nxt < len(jobs) and len(running) < workers:
            inst, b = jobs[nxt]
            nxt += 1
            if fresh:
                child = fork(_worker, inst, b)
                t0 = child.t0
            else:
                child = idle.pop() if idle else fork(_serve, duplex=True)
                t0 = time.perf_counter()
                child.conn.send((inst, b))
            running[child.conn] = dict(
                child=child,
                t0=t0,
                deadline=t0 + limit,
                phase="solve",
                rec={"name": inst.name, "category": inst.category, "backend": b},
            )
        now = time.perf_counter()
        wait = max(0.0, min(j["deadline"] for j in running.values()) - now)
        ready = mpc.wait(list(running), timeout=wait)
        for conn in ready:
            job = running[conn]
            try:
                what, payload = conn.recv()
            except (EOFError, OSError):
                if job["phase"] == "solve":
                    job["rec"].update(
                        status="error", error_type="WorkerDied", message="worker exited without an answer"
                    )
                else:
                    job["rec"]["dense"] = {"check_error": "worker exited during the dense check"}
                finish(running.pop(conn))
                continue
            if what == "solve":
                job["rec"].update(payload)
                job["rec"]["wall"] = time.perf_counter() - job["t0"]
                if payload.get("dense_follows"):
                    job["phase"] = "dense"
                    job["deadline"] = time.perf_counter() + dense_limit
                else:
                    finish(running.pop(conn), reuse=True)
            else:
                job["rec"]["dense"] = payload
                finish(running.pop(conn), reuse=True)
        now = time.perf_counter()
        for conn in [c for c, j in running.items() if j["deadline"] <= now]:
            job = running.pop(conn)
            if job["phase"] == "solve":
                job["rec"].update(
                    status="timeout", time=None, wall=now - job["t0"], message=f"killed after {limit:g} s"
                )
            else:
                job["rec"]["dense"] = {"check_error": f"dense check over {dense_limit:g} s"}
            finish(job)
    bar.close()
    for child in idle:
        child.conn.send(None)
        child.kill()
        child.conn.close()
    data["meta"]["elapsed"] = time.perf_counter() - started
    data["meta"]["load_at_end"] = loadavg()
    if path is not None:
        write_json(path, data)
    return data


# ---- the report --------------------------------------------------------------------------------


def _t(rec: dict[str, Any], limit: float) -> float:
    """A record's time, a timeout counted as the limit."""
    if rec.get("status") == "timeout" or rec.get("time") is None:
        return limit
    return float(rec["time"])


def _pct(k: int, n: int) -> str:
    return f"{100 * k / n:.0f} % ({k}/{n})" if n else "-"


def _ratio(x: float | None, digits: int = 3) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{x:.{digits}g}"


def _short(rec: dict[str, Any] | None, limit: float) -> str:
    """One cell: time and status of a record."""
    if rec is None:
        return "-"
    st = rec.get("status")
    if st == "timeout":
        return f"timeout (> {limit:g} s)"
    tail = {
        "certified": "",
        "infeasible": f" infeasible ({rec.get('kind')})",
        "error": f" {rec.get('error_type')}",
        "uncertified": " uncertified",
    }.get(st, f" {st}")
    return fmt_time(rec.get("time")) + tail


def analyse(results: dict[str, Any]) -> dict[str, Any]:
    """Per-record derived figures: best cost per instance, cost ratio to it, false certificates."""
    recs = results["records"]
    best: dict[str, float] = {}
    for r in recs:
        if r.get("status") == "certified" and r.get("cost") is not None:
            best[r["name"]] = min(best.get(r["name"], math.inf), float(r["cost"]))
    for r in recs:
        b = best.get(r["name"])
        if r.get("status") == "certified" and b is not None:
            r["ratio_best"] = float(r["cost"]) / b if b > 0 else (1.0 if r["cost"] <= 0 else math.inf)
        dense = r.get("dense") or {}
        r["false_certificate"] = bool(dense.get("false_certificate"))
        r["dense_ok"] = bool(dense.get("ok")) if "ok" in dense else None
    return {"best": best}


def corpus_markdown(results: dict[str, Any]) -> str:
    """The RESULTS.md section of a corpus run (the dict :func:`run_corpus` returns or wrote).

    Per category and backend: instances, certified, infeasible, errors and timeouts, over 5 s,
    median and max time, median and max J / LB, share of certified answers within 1 % of the
    best backend's cost, worst ratio to it, false certificates; then the targets of the default
    backend "auto", and the slowest, failing and costliest instances.
    """
    meta = results.get("meta", {})
    limit = float(meta.get("limit", LIMIT))
    over = float(meta.get("over", OVER))
    info = results.get("instances", {})
    recs = [r for r in results["records"]]
    analyse(results)
    backends = [b for b in BACKENDS if any(r["backend"] == b for r in recs)]
    backends += sorted({r["backend"] for r in recs} - set(backends))
    cats = [c for c in CATEGORIES if any(r["category"] == c for r in recs)]
    by: dict[tuple[str, str], dict[str, Any]] = {(r["name"], r["backend"]): r for r in recs}
    certified_somewhere = {r["name"] for r in recs if r.get("status") == "certified"}
    names = list(dict.fromkeys(r["name"] for r in recs))

    out = [HEADING, ""]
    out += [
        f"`benchmarks/bench_corpus.py` ({meta.get('date', '?')}, {len(names)} instances of `benchmarks/corpus.py` "
        f"seed {meta.get('seed', 0)}, backends {', '.join(backends)}; "
        + (
            "each solve in its own forked worker, "
            if meta.get("worker_mode", "fresh") == "fresh"
            else "long-lived forked workers, each solving one instance after another (a killed one replaced), "
        )
        + f"{meta.get('workers', 2)} at once, a solve killed after {limit:g} s; run took "
        f"{meta.get('elapsed', math.nan) / 60:.1f} min). Times are `frpqp.solve` alone (timeouts count as "
        f"{limit:g} s); J / LB is the cost over the unconstrained minimum-energy cost (same boundary data); "
        "'best' is the lowest certified cost any backend found on the instance. Every certified answer is "
        "re-checked by `benchmarks/dense_check.py` (dense grid plus bounded refinement of every candidate "
        "extremum, no frpqp certificate code): a false certificate is a certified answer it finds violating "
        "a bound by more than 1e-7 (relative). 'infeasible (another certified)': InfeasibleError answers, in "
        "brackets those on instances another backend certified (wrong verdicts of infeasibility). Median CPU: "
        "process CPU time of the answered solves (the machine is shared; load average "
        f"{meta.get('load_at_start', '?')} at the start, {meta.get('load_at_end', '?')} at the end).",
        "",
    ]

    def row(label: str, rs: list[dict[str, Any]], b: str) -> list[Any]:
        n = len(rs)
        cert = [r for r in rs if r.get("status") == "certified"]
        inf_ = sum(r.get("status") == "infeasible" for r in rs)
        inf_s = f"{inf_} ({sum(r['name'] in certified_somewhere for r in rs if r.get('status') == 'infeasible')})"
        cpus = [r["cpu"] for r in rs if r.get("cpu") is not None]
        bad = [r for r in rs if r.get("status") in ("error", "timeout", "uncertified")]
        bad_s = ", ".join(f"{k} {v}" for k, v in sorted(_count(r.get("status") for r in bad).items())) or "0"
        slow = sum(r.get("status") == "timeout" or (r.get("time") or 0) > over for r in rs)
        times = [_t(r, limit) for r in rs]
        lbs = [r["ratio_lb"] for r in cert if r.get("ratio_lb") is not None]
        rb = [r["ratio_best"] for r in cert if r.get("ratio_best") is not None]
        within = sum(x <= 1 + WITHIN for x in rb)
        fc = sum(r["false_certificate"] for r in cert)
        return [
            label,
            b,
            n,
            len(cert),
            inf_s,
            bad_s,
            slow,
            fmt_time(statistics.median(times)) if times else "-",
            fmt_time(max(times)) if times else "-",
            fmt_time(statistics.median(cpus)) if cpus else "-",
            _ratio(statistics.median(lbs)) if lbs else "-",
            _ratio(max(lbs)) if lbs else "-",
            _pct(within, len(rb)),
            _ratio(max(rb), 4) if rb else "-",
            fc if fc == 0 else f"**{fc}**",
        ]

    head = [
        "category",
        "backend",
        "instances",
        "certified",
        "infeasible (another certified)",
        "error / timeout",
        f"over {over:g} s",
        "median time",
        "max time",
        "median CPU",
        "median J/LB",
        "max J/LB",
        "within 1 % of best",
        "worst vs best",
        "false certificates",
    ]
    rows = []
    for c in cats:
        for b in backends:
            rs = [r for r in recs if r["category"] == c and r["backend"] == b]
            if rs:
                rows.append(row(c, rs, b))
    for b in backends:
        rows.append(row("**all**", [r for r in recs if r["backend"] == b], b))
    out += [table(head, rows), ""]

    # targets of the default backend
    dflt = "auto"
    if dflt in backends:
        ra = [by[(n, dflt)] for n in names if (n, dflt) in by]
        answered = [r for r in ra if r.get("status") in ("certified", "infeasible") and _t(r, limit) <= over]
        med = statistics.median([_t(r, limit) for r in ra])
        cpus = [r["cpu"] for r in ra if r.get("cpu") is not None]
        cpu = f" (CPU time of the answered: median {fmt_time(statistics.median(cpus))})" if cpus else ""
        anti = [r for r in ra if "antipodal" in (info.get(r["name"], {}).get("tags") or [])]
        anti_ok = [r for r in anti if r.get("status") == "certified" and _t(r, limit) <= 2.0]
        fc = sum(r["false_certificate"] for r in ra)
        fc_all = sum(r["false_certificate"] for r in recs)
        lost = [
            n
            for n in names
            if (n, dflt) in by
            and by[(n, dflt)].get("status") != "certified"
            and any(by.get((n, b), {}).get("status") == "certified" for b in backends if b != dflt)
        ]
        tg = [
            [
                f"every instance answered (certified or InfeasibleError) within {over:g} s",
                f"{len(answered)}/{len(ra)}",
                met(len(answered) == len(ra)),
            ],
            ["median time <= 10 ms", fmt_time(med) + cpu, met(med <= 0.010)],
            [
                "every antipodal swap certified within 2 s",
                f"{len(anti_ok)}/{len(anti)} (max {fmt_time(max((_t(r, limit) for r in anti), default=None))})",
                met(len(anti_ok) == len(anti)),
            ],
            ["0 false certificates", f"{fc} (all backends: {fc_all})", met(fc == 0)],
            [
                "never fails where another backend certifies",
                f"{len(lost)} instance(s)"
                + (f": {', '.join(lost[:12])}{' ...' if len(lost) > 12 else ''}" if lost else ""),
                met(not lost),
            ],
        ]
        # Issue 19: within 2x of the fastest other backend that certifies (wall time; CPU time beside it,
        # the machine being shared).
        quick: list[bool] = []
        quick_cpu: list[bool] = []
        for n in names:
            others = [by[(n, b)] for b in backends if b != dflt and by.get((n, b), {}).get("status") == "certified"]
            r = by.get((n, dflt), {})
            if not others or not r:
                continue
            ok = r.get("status") == "certified"
            quick.append(ok and _t(r, limit) <= 2.0 * min(_t(o, limit) for o in others))
            quick_cpu.append(ok and r.get("cpu", math.inf) <= 2.0 * min(o.get("cpu", math.inf) for o in others))
        if quick:
            share2, share2_cpu = sum(quick) / len(quick), sum(quick_cpu) / len(quick_cpu)
            tg.append(
                [
                    "within 2x of the fastest other certifying backend's time on >= 95 %",
                    f"{100 * share2:.1f} % of {len(quick)} (CPU time: {100 * share2_cpu:.1f} %)",
                    met(share2 >= 0.95),
                ]
            )
        for b in backends:
            rb = [by[(n, b)]["ratio_best"] for n in names if by.get((n, b), {}).get("ratio_best") is not None]
            if not rb:
                continue
            share = sum(x <= 1 + WITHIN for x in rb) / len(rb)
            worst = max(rb)
            tg.append(
                [
                    f"{b}: within 1 % of the best cost on >= 97 % of its certified instances, never above 1.5x",
                    f"{100 * share:.1f} % of {len(rb)}, worst {worst:.4g}x",
                    met(share >= 0.97 and worst <= 1.5),
                ]
            )
        out += [
            f"Targets of the default backend `{dflt}` (cost rows: every backend):",
            "",
            table(["target", "measured", ""], tg),
            "",
        ]

    # slowest instances
    def worst_time(n: str) -> float:
        return max(_t(by[(n, b)], limit) for b in backends if (n, b) in by)

    slow = sorted(names, key=lambda n: -worst_time(n))[:15]
    out += [
        "15 slowest instances (by the slowest backend):",
        "",
        table(
            ["instance", "what", *backends],
            [[n, info.get(n, {}).get("note", ""), *[_short(by.get((n, b)), limit) for b in backends]] for n in slow],
        ),
        "",
    ]
    over1 = {b: sum(_t(by[(n, b)], limit) > 1.0 for n in names if (n, b) in by) for b in backends}
    out += ["Answers slower than 1 s: " + ", ".join(f"{b} {k}" for b, k in over1.items()) + ".", ""]

    # costliest instances
    def worst_ratio(n: str) -> float:
        return max((by[(n, b)].get("ratio_best") or 0.0 for b in backends if (n, b) in by), default=0.0)

    costly = [n for n in sorted(names, key=lambda n: -worst_ratio(n)) if worst_ratio(n) > 1.0 + 1e-6][:15]
    if costly:
        out += [
            "15 worst cost ratios (a backend's certified cost over the best one's; J / LB of the best):",
            "",
            table(
                ["instance", "what", "best J/LB", *backends],
                [
                    [
                        n,
                        info.get(n, {}).get("note", ""),
                        _ratio(results_best_lb(n, by, backends, info)),
                        *[_ratio(by.get((n, b), {}).get("ratio_best"), 5) for b in backends],
                    ]
                    for n in costly
                ],
            ),
            "",
        ]

    # not certified
    failing = [
        n for n in names if any(by.get((n, b), {}).get("status") != "certified" for b in backends if (n, b) in by)
    ]
    expected = [
        n
        for n in failing
        if info.get(n, {}).get("expect") == "infeasible"
        and all(by.get((n, b), {}).get("status") == "infeasible" for b in backends if (n, b) in by)
    ]
    other = [n for n in failing if n not in expected]
    if expected:
        out += [
            f"Provably infeasible instances (1-D order changes) answered InfeasibleError by every backend: "
            f"{len(expected)} of {sum(info.get(n, {}).get('expect') == 'infeasible' for n in names)}.",
            "",
        ]
    if other:
        out += [
            f"Instances some backend did not certify ({len(other)}):",
            "",
            table(
                ["instance", "what", *backends],
                [
                    [
                        n,
                        info.get(n, {}).get("note", "")
                        + (" (expect infeasible)" if info.get(n, {}).get("expect") else ""),
                        *[_short(by.get((n, b)), limit) for b in backends],
                    ]
                    for n in other
                ],
            ),
            "",
        ]
    fcs = [r for r in recs if r["false_certificate"]]
    if fcs:
        out += [
            "False certificates:",
            "",
            table(
                ["instance", "backend", "dense verdict"],
                [[r["name"], r["backend"], "; ".join(r["dense"].get("gross", []))[:200]] for r in fcs],
            ),
            "",
        ]
    if names:
        ex = slow[0]
        out += [
            f"Reproduce an instance (here the slowest, `{ex}`), from the repository root:",
            "",
            "```python",
            "import sys; sys.path.insert(0, 'benchmarks')",
            "import frpqp",
            "from corpus import get",
            f"inst = get({ex!r})",
            "sol = frpqp.solve(**inst.kwargs, backend='auto')",
            "```",
            "",
        ]
    return "\n".join(out)


def results_best_lb(
    name: str, by: dict[tuple[str, str], dict[str, Any]], backends: list[str], info: dict[str, Any]
) -> float | None:
    """J / LB of the best certified answer on ``name``."""
    vals = [
        by[(name, b)].get("ratio_lb")
        for b in backends
        if (name, b) in by and by[(name, b)].get("status") == "certified"
    ]
    vals = [v for v in vals if v is not None]
    return min(vals) if vals else None


def _count(items: Iterable[Any]) -> dict[Any, int]:
    out: dict[Any, int] = {}
    for x in items:
        out[x] = out.get(x, 0) + 1
    return out


# ---- command line ------------------------------------------------------------------------------


def select(args: argparse.Namespace) -> list[Instance]:
    """The instances the command line asks for."""
    insts = corpus(args.seed)
    if args.quick:
        insts = quick_subset(insts, 40)
    if args.only:
        keys = [k.strip() for k in args.only.split(",") if k.strip()]
        insts = [i for i in insts if any(i.category == k or i.name == k or i.name.startswith(k) for k in keys)]
    if args.limit_instances:
        insts = insts[: args.limit_instances]
    return insts


def main(argv: list[str] | None = None) -> int:
    """Run the corpus (or render the last results) and print the markdown section."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="a 40-instance subset")
    ap.add_argument("--backends", default=",".join(BACKENDS), help="comma-separated (default: all four)")
    ap.add_argument("--only", default="", help="comma-separated categories, names or name prefixes")
    ap.add_argument("--limit-instances", type=int, default=0, help="the first n selected instances only")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--fresh", action="store_true", help="a new forked worker for every solve")
    ap.add_argument("--limit", type=float, default=LIMIT, help="seconds before a solve is killed")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=RESULTS)
    ap.add_argument("--merge", action="store_true", help="keep the records of --out that this run does not redo")
    ap.add_argument("--render", action="store_true", help="only render the markdown of --out")
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)
    if args.render:
        results = json.loads(args.out.read_text())
    else:
        insts = select(args)
        backends = [b.strip() for b in args.backends.split(",") if b.strip()]
        results = run_corpus(
            insts,
            backends,
            workers=args.workers,
            limit=args.limit,
            path=args.out,
            progress=not args.no_progress,
            merge=args.merge,
            seed=args.seed,
            fresh=args.fresh,
        )
    print(corpus_markdown(results))
    return 0


# ---- pytest-benchmark: a handful of instances with the default backend -------------------------

HANDFUL = [
    "random2d-03",
    "antipodal2d-02",
    "antipodal3d-03",
    "rotation-03",
    "collinear-01",
    "boundary_va-04",
    "limits-00",
    "regions-03",
    "extremes-00",
    "oned-12",
]


def _bench_case(name: str) -> tuple[Instance, str]:
    from corpus import get

    return get(name), "auto"


def test_corpus_handful(benchmark: Any) -> None:
    """Times a handful of corpus instances in sequence with ``backend="auto"``; every answer is checked."""
    import pytest

    insts = [_bench_case(n)[0] for n in HANDFUL]

    def run() -> list[tuple[dict[str, Any], Any]]:
        return [solve_record(inst, "auto") for inst in insts]

    run()  # warm imports and caches
    got = benchmark.pedantic(run, rounds=5, iterations=1, warmup_rounds=1)
    statuses = {}
    for inst, (rec, sol) in zip(insts, got, strict=True):
        statuses[inst.name] = rec["status"]
        if inst.expect == "infeasible":
            assert rec["status"] == "infeasible", rec
            continue
        assert rec["status"] == "certified", rec
        verdict = check_solution(sol, inst.kwargs)
        if verdict["false_certificate"]:
            pytest.fail(f"{inst.name}: false certificate: {verdict['gross']}")
    benchmark.extra_info["instances"] = statuses


if __name__ == "__main__":
    sys.exit(main())
