"""`make bench`: run every benchmarks/bench_*.py with pytest-benchmark and rewrite benchmarks/RESULTS.md.

Usage
-----
    .venv/bin/python benchmarks/run.py            # the full suite (about 35 min on 2 cores)
    .venv/bin/python benchmarks/run.py --quick    # small sizes only (a few minutes), for testing
    .venv/bin/python benchmarks/run.py --render   # rewrite RESULTS.md from the last results only
    .venv/bin/python benchmarks/run.py --only bench_swarm bench_scaling   # a subset, then render

Each pytest script runs in its own pytest process (``--benchmark-json`` to
benchmarks/results/<script>.pytest.json, its output to benchmarks/results/<script>.log);
the scripts that keep per-case records (backends, swarm, scaling) also write
benchmarks/results/<script>.json. bench_textbook and bench_corpus run through their own
command lines (``benchmarks/bench_textbook.py``, ``benchmarks/bench_corpus.py --no-progress``)
and write benchmarks/results/textbook.json and benchmarks/results/corpus.json. Every script
runs under a hard wall-clock limit (SCRIPT_LIMIT: its whole process group is killed, recorded
as exit "timeout"). RESULTS.md is rendered from those files; a subset run (``--only``) keeps
the other scripts' results. What a person writes about a section (a quiet re-run, a side-by-side
timing) goes in benchmarks/notes/<section>.md (``head``, ``paper``, ``swarm``, ``shows``,
``hybrid``, ``textbook``, ``corpus``, ``replan``): every render puts it, verbatim, at the end of
its section (``head``: a ``- Label: ...`` line replaces the rendered line of that label).
"""

from __future__ import annotations

import argparse
import datetime as dt
import inspect
import json
import math
import os
import signal
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from harness import (  # benchmarks/ is on sys.path: this script runs from there
    fmt_time,
    git_commit,
    machine,
    met,
    sgm,
    table,
    versions,
    write_json,
)

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
RESULTS = HERE / "results"
OUT = HERE / "RESULTS.md"
NOTES = HERE / "notes"  # hand-written notes per section, kept verbatim by every render
SCRIPTS = [
    "bench_core",
    "bench_hybrid",
    "bench_textbook",
    "bench_swarm",
    "bench_scaling",
    "bench_backends",
    "bench_corpus",
    "bench_replan",
]
#: scripts with their own command line (the others run under pytest); output JSON under results/
OWN_RUNNER = {
    "bench_textbook": (["bench_textbook.py"], ["--quick"], "textbook.json"),
    "bench_corpus": (["bench_corpus.py", "--no-progress"], ["--quick"], "corpus.json"),
    "bench_replan": (["bench_replan.py"], ["--quick"], "bench_replan.json"),
}
#: hard wall-clock limit per script (s); the process group is killed after it
SCRIPT_LIMIT = {
    "bench_core": 300.0,
    "bench_hybrid": 300.0,
    "bench_textbook": 900.0,
    "bench_swarm": 1200.0,
    "bench_scaling": 900.0,
    "bench_backends": 1200.0,
    "bench_corpus": 2400.0,
    "bench_replan": 2400.0,
}
SHIFT = 10.0  # qpbenchmark's shift for run times (s)
PACKAGES = [
    "numpy",
    "scipy",
    "osqp",
    "clarabel",
    "daqp",
    "qpsolvers",
    "cvxpy",
    "casadi",
    "piqp",
    "proxsuite",
    "highspy",
    "quadprog",
    "scs",
    "pytest-benchmark",
    "matplotlib",
]

sys.path.insert(0, str(HERE))


# ---- running ---------------------------------------------------------------------------------


def run_scripts(names: list[str], quick: bool) -> dict[str, dict[str, Any]]:
    RESULTS.mkdir(exist_ok=True)
    env = dict(os.environ, FRPQP_BENCH_QUICK="1" if quick else "0")
    runs: dict[str, dict[str, Any]] = {}
    for name in names:
        if name in OWN_RUNNER:
            args, quick_args, _ = OWN_RUNNER[name]
            cmd = [sys.executable, str(HERE / args[0]), *args[1:], *(quick_args if quick else [])]
        else:
            for stale in (RESULTS / f"{name}.json", RESULTS / f"{name}.pytest.json"):
                stale.unlink(missing_ok=True)
            cmd = [
                sys.executable,
                "-m",
                "pytest",
                str(HERE / f"{name}.py"),
                "-q",
                "-s",
                "-p",
                "no:cacheprovider",
                "--rootdir",
                str(HERE),
                f"--benchmark-json={RESULTS / f'{name}.pytest.json'}",
                "--benchmark-sort=name",
                "--benchmark-columns=min,median,max,rounds",
            ]
        print(f"[bench] {name} ...", flush=True)
        t0 = time.perf_counter()
        rc = _call(cmd, env, RESULTS / f"{name}.log", SCRIPT_LIMIT.get(name, 1800.0))
        took = time.perf_counter() - t0
        print(f"[bench] {name}: exit {rc}, {took:.0f} s", flush=True)
        runs[name] = dict(rc=rc, seconds=took, quick=quick, date=_now())
    prev = _load("runs.json") or {}
    if set(names) != set(SCRIPTS) and prev.get("runs"):  # a subset: keep the other scripts' entries
        kept = {k: {"quick": bool(prev.get("quick")), **v} for k, v in prev["runs"].items()}
        runs = {**kept, **runs}
    write_json(RESULTS / "runs.json", dict(quick=quick, runs=runs, date=_now()))
    return runs


def _call(cmd: list[str], env: dict[str, str], log_path: Path, limit: float) -> int | str:
    """Run ``cmd`` in its own process group, output to ``log_path``; kill the group after ``limit`` s."""
    with open(log_path, "w") as log:
        proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        try:
            return proc.wait(timeout=limit)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
            log.write(f"\n[bench] killed: no end within the {limit:g} s limit of this script\n")
            return "timeout"


# ---- loading ---------------------------------------------------------------------------------


def _load(name: str) -> Any:
    path = RESULTS / name
    return json.loads(path.read_text()) if path.exists() else None


QUICK_NOTE = "**From a --quick run: small sizes only, not the sizes of the targets.**"


def _quick_note(data: Any) -> list[str]:
    return [QUICK_NOTE, ""] if data and data.get("quick") else []


def _bench(pyjson: Any, name: str) -> dict[str, Any] | None:
    if not pyjson:
        return None
    for b in pyjson.get("benchmarks", []):
        if b["name"] == name:
            return b
    return None


# ---- formatting ------------------------------------------------------------------------------


def _now() -> str:
    return dt.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z")


# ---- machine and versions --------------------------------------------------------------------


# ---- sections --------------------------------------------------------------------------------


def default_backend() -> str:
    import frpqp

    return str(inspect.signature(frpqp.solve).parameters["backend"].default)


def section_paper() -> list[str]:
    """The paper's four reconfigurations: frpqp's default, the textbook CVXPY peer, the QP-layer peer."""
    core = _load("bench_core.pytest.json")
    tb = _load("textbook.json")
    out = ["## The paper's four reconfigurations: frpqp against its peers", ""]
    dflt = default_backend()
    frp: dict[str, dict[str, Any]] = {}
    for b in (core or {}).get("benchmarks", []):
        if b["name"].startswith("test_paper_frpqp"):
            frp[b["params"]["backend"]] = b
    peer = _bench(core, "test_paper_cvxpy_peer")
    tg: list[list[Any]] = []
    d = frp.get(dflt)
    if d:
        med = d["stats"]["median"]
        ok = bool(d["extra_info"].get("certified"))
        tg.append(
            [
                f"4 reconfigurations solved and certified, default backend ({dflt}), bench_core.py",
                fmt_time(med) + (", 4/4 certified" if ok else ", **not all certified**"),
                "certified, <= 10 ms",
                met(ok and med <= 0.010),
            ]
        )
    elif core:
        tg.append([f"4 reconfigurations, default backend ({dflt})", "not measured", "<= 10 ms", met(False)])
    if tb:
        tg += _textbook_targets(tb)
    if tg:
        out += ["Targets:", "", table(["figure", "value", "target", ""], tg), ""]
    if tb:
        out += _textbook_per_m(tb)
    if not core:
        return out + ["bench_core.py did not produce results.", ""]
    rows = []
    for be, b in sorted(frp.items()):
        rows.append(_core_row(f"frpqp, {be}" + (" (default)" if be == dflt else ""), b))
    if peer:
        rows.append(_core_row("CVXPY peer: frpqp's SCP, each QP in CVXPY + Clarabel (QP layer)", peer))
    out += [
        "Per backend (bench_core.py, pytest-benchmark; each round solves and certifies the four):",
        "",
        table(
            [
                "solver",
                "median (4 solves + certificates)",
                "min",
                "rounds",
                "certified",
                "sum of J",
                "SCP iterations",
                "min separation (eps = 10)",
            ],
            rows,
        ),
        "",
    ]
    if peer and d:
        ratio = peer["stats"]["median"] / d["stats"]["median"]
        c_f, c_p = d["extra_info"].get("cost"), peer["extra_info"].get("cost")
        rel = f"{100 * (c_f - c_p) / c_p:+.4f} %" if c_f and c_p else "-"
        out += [
            f"QP-layer figure (no target): the same SCP with each QP modelled in CVXPY takes {ratio:.1f}x the "
            f"time of frpqp with its default backend ({dflt}); frpqp's J relative to it: {rel}. This isolates "
            "the QP layer (same algorithm, same iterates); the CVXPY target is the textbook peer above.",
            "",
        ]
    return out


def _core_row(label: str, b: dict[str, Any]) -> list[Any]:
    ex = b.get("extra_info", {})
    return [
        label,
        fmt_time(b["stats"]["median"]),
        fmt_time(b["stats"]["min"]),
        b["stats"]["rounds"],
        ex.get("certified"),
        f"{ex.get('cost', 0):.6g}",
        ex.get("iterations"),
        f"{ex.get('min_separation', 0):.6g}",
    ]


def _textbook_targets(tb: dict[str, Any]) -> list[list[Any]]:
    """The ">= 100x the textbook sampled SCP in CVXPY" row(s), from results/textbook.json."""
    by = {c["key"]: c for c in tb["configs"]}
    plain = [c for c in tb["configs"] if c["key"].startswith("textbook|")]
    ms = ", ".join(str(c["M"]) for c in plain)
    acc = tb.get("accepted_M")
    quick = " (--quick: M = 31, 61 only)" if tb.get("quick") else ""
    fr = tb["frpqp"]
    label = (
        "textbook sampled SCP in CVXPY / frpqp default, at the smallest M of "
        f"{ms} whose four answers frpqp's certificate accepts (bench_textbook.py){quick}"
    )
    if acc is not None:
        c = by[tb["accepted_key"]]
        val = f"M = {acc}: {fmt_time(c['time'])} / {fmt_time(fr['time'])} = {c['ratio']:.0f}x"
        return [[label, val, ">= 100x", met(c["ratio"] >= 100)]]
    worst = ", ".join(f"M = {c['M']}: {c['certified']}/4" for c in plain)
    return [
        [
            label,
            f"no M certifies ({worst} answers certified); ratio undefined, per-M ratios below",
            ">= 100x",
            "**not evaluable** (no certified textbook answer)",
        ]
    ]


def _textbook_per_m(tb: dict[str, Any]) -> list[str]:
    eps = tb["eps"]
    fr = tb["frpqp"]
    rows = []
    for c in tb["configs"]:
        if not c["key"].startswith("textbook|"):
            continue
        rows.append(
            [
                c["M"],
                f"{c['certified']}/4",
                f"{c['min_separation']:.4f} m"
                + (f" ({eps - c['min_separation']:.4f} m short)" if c["min_separation"] < eps else ""),
                fmt_time(c["time"]),
                f"{c['ratio']:.0f}x",
                f"{100 * c['frpqp_cost_rel']:+.3f} %",
            ]
        )
    out = [
        f"The textbook peer at each M (CVXPY's default QP solver; frpqp {fmt_time(fr['time'])} in the same "
        f"process, interleaved; eps = {eps:g} m; full detail in the textbook section below):",
        "",
        table(
            ["M", "certified", "min separation (certificate)", "peer time", "peer / frpqp", "frpqp J rel. to peer"],
            rows,
        ),
        "",
    ]
    d = tb.get("dip")
    if d:
        worst = min(d["edges"], key=lambda e: e["min_separation"])
        out += [
            f"M = {d['M']}'s uncertified dip: minimum separation {d['min_separation']:.4f} m against eps = "
            f"{eps:g} m ({d['shortfall']:.4f} m short; {worst['edge']}, pair {tuple(worst['pair'])}, "
            f"t = {worst['time']:.2f} s).",
            "",
        ]
    extra = [c for c in tb["configs"] if c.get("inflate")]
    if extra:
        out += [
            "Extra information, **not the textbook peer**: certify-and-inflate (the peer wrapped in a loop "
            "that uses frpqp's certificate to inflate the sampled rows' margin): "
            + "; ".join(
                f"{c['label']} at M = {c['M']}: {c['certified']}/4 certified, {fmt_time(c['time'])}, "
                f"{c['ratio']:.0f}x frpqp"
                for c in extra
            )
            + ".",
            "",
        ]
    return out


def section_textbook() -> list[str]:
    """The textbook-peer detail, from results/textbook.json (``benchmarks/bench_textbook.py``)."""
    from bench_textbook import HEADING, textbook_markdown

    data = _load("textbook.json")
    if not data:
        return [HEADING, "", "bench_textbook.py did not produce results.", ""]

    return _quick_note(data) + textbook_markdown(data).splitlines() + [""]


def section_swarm() -> list[str]:
    out = ["## Swarm scale: the Luis & Schoellig protocol, QP backends, scaling in N", ""]
    out += swarm_targets() + backends() + scaling()
    return out


def _median_with_failures(recs: list[dict[str, Any]]) -> float:
    vals = [r["time"] if r.get("certified") and r.get("time") is not None else math.inf for r in recs]
    return statistics.median(vals) if vals else math.inf


def _jlb(r: dict[str, Any] | None) -> str:
    v = (r or {}).get("j_lb")
    return f"{v:.3f}" if isinstance(v, (int, float)) and math.isfinite(v) else "-"


def swarm_targets() -> list[str]:
    data = _load("bench_swarm.json")
    out = [
        "### Targets (protocol: rho = 5 vehicles per m^3, eps = 0.35 m, T = 10 s, K = 6; median over the seeds listed)",
        "",
    ]
    if not data:
        return out + ["bench_swarm.py did not produce results.", ""]
    out += _quick_note(data)
    cases: dict[str, list[dict[str, Any]]] = {}
    for r in data["records"]:
        cases.setdefault(r["case"], []).append(r)
    rows, side, fails = [], [], []
    for key, recs in cases.items():
        ran = [r for r in recs if not r.get("skipped")]
        cert = [r for r in ran if r.get("certified")]
        med = _median_with_failures(ran)
        target, mem_t, jlb_t = recs[0].get("target_s"), recs[0].get("target_mb"), recs[0].get("target_jlb")
        peak = max((r.get("peak_rss_mb") or 0 for r in ran), default=0)
        its = statistics.median([r["iterations"] for r in cert]) if cert else None
        rate = len(cert) / len(recs) if recs else 0
        jl = [r["j_lb"] if r.get("certified") and r.get("j_lb") is not None else math.inf for r in ran]
        jlb_med = statistics.median(jl) if jl else math.inf
        jlb_max = max(jl) if jl else math.inf  # the J / LB targets hold on every seed (issue 19)
        seeds = [r.get("seed") for r in recs]
        seed_txt = f"{min(seeds)}-{max(seeds)}" if len(seeds) > 1 else str(seeds[0])
        med_s = (
            fmt_time(med)
            if math.isfinite(med)
            else (f"> {recs[0].get('budget', '?'):g} s (budget)" if any(r.get("timeout") for r in ran) else "-")
        )
        how = ", ".join(
            sorted({f"{r.get('method', 'auto')} / {r.get('backend_used') or r.get('solver')}" for r in cert})
        ) or ", ".join(sorted({str(r.get("method", "auto")) for r in recs}))
        common = [
            key,
            seed_txt,
            f"{len(cert)}/{len(recs)}",
            med_s,
            fmt_time(min((r["time"] for r in cert), default=None))
            + " / "
            + fmt_time(max((r["time"] for r in cert), default=None)),
            (f"{jlb_med:.3f}" if math.isfinite(jlb_med) else "-")
            + (f" (max {jlb_max:.3f})" if len(jl) > 1 and math.isfinite(jlb_max) else ""),
            its if its is not None else "-",
            f"{peak:.0f} MB" if peak else "-",
            how,
        ]
        if target is None:
            side.append(common + [f"{statistics.median([r['cost'] for r in cert]):.4f}" if cert else "-"])
        else:
            ok = (
                rate == 1.0
                and med <= target
                and (mem_t is None or peak <= mem_t)
                and (jlb_t is None or jlb_max <= jlb_t)
            )
            tgt = (
                "certified, "
                + ("median " if len(recs) > 1 else "")
                + f"<= {target:g} s"
                + (f", J/LB <= {jlb_t:g} every seed" if jlb_t else "")
                + (f", peak <= {mem_t / 1024:g} GB" if mem_t else "")
            )
            rows.append(common + [tgt, met(ok)])
        for r in recs:
            if not r.get("certified"):
                why = r.get("skipped") or r.get("error") or "certificate does not hold"
                pair = r.get("worst_pair")
                slack = r.get("slack")
                fails.append(
                    [
                        key,
                        r.get("seed"),
                        why[:120],
                        pair if pair else "-",
                        f"{slack:.3g} m" if isinstance(slack, (int, float)) else "-",
                        _jlb(r),
                    ]
                )
    head = [
        "case",
        "seeds",
        "certified",
        "median time",
        "min / max (certified)",
        "median J / LB",
        "median SCP its",
        "peak RSS",
        "method / backend",
    ]
    out.append(table(head + ["target", ""], rows))
    out += [
        "",
        "J / LB: the answer's cost over LB, the cost of the unconstrained minimum-energy trajectories with the "
        "same boundary data (no separation; `corpus.unconstrained`; after goal assignment for the optimal "
        "case); summed over the vehicles. Each solve is `frpqp.solve_problem(problem, assign=...)` with the "
        'defaults (method and backend "auto") in a forked child under a hard budget (N = 1024 fixed: 150 s); '
        "a timeout is a failure. Timeouts and uncertified answers count as failures; the medians treat them "
        "as +inf. Peak RSS is the solving process's maximum resident set (interpreter and imports included). "
        'The optimal-assignment N = 1024 target ("about 2 s, not worse") is read as <= 2.5 s. '
        "Published figures for the fixed-assignment protocol at rho = 5 (MATLAB, unrecorded hardware): "
        "N = 20: SCP 345 s, DMPC 9.57 s (96 %); N = 100: C++ DMPC 12.4 s.",
        "",
    ]
    if side:
        out += [
            "Side table (no target): the split (per-vehicle QPs) and central (one QP) methods forced, default backend:",
            "",
            table(head + ["median J"], side),
            "",
        ]
    if fails:
        out += [
            "Failures (worst pair and slack left, eps - min separation, from frpqp.certify on the best "
            "uncertified iterate where the solver returned one):",
            "",
            table(["case", "seed", "what", "worst pair", "slack", "J / LB"], fails),
            "",
        ]
    return out


def backends() -> list[str]:
    data = _load("bench_backends.json")
    out = ["### QP backends and peers on the same FRP problems", ""]
    if not data:
        return out + ["bench_backends.py did not produce results.", ""]
    out += _quick_note(data)
    recs = data["records"]
    insts = list(dict.fromkeys(r["instance"] for r in recs))
    solvers = list(dict.fromkeys(r["solver"] for r in recs))
    by = {(r["instance"], r["solver"]): r for r in recs}

    def t_eff(r: dict[str, Any] | None) -> float:
        if r is None:
            return math.nan
        if r.get("certified") and r.get("time") is not None:
            return float(r["time"])
        return float(r.get("budget", 60.0))  # failure, timeout or not run: the time limit

    means = {}
    for s in solvers:
        vals = [t_eff(by.get((i, s))) for i in insts]
        means[s] = sgm([v for v in vals if math.isfinite(v)], SHIFT)
    best = min(means.values())
    rows = []
    for s in sorted(solvers, key=lambda s: means[s]):
        rs = [by.get((i, s)) for i in insts]
        ok = sum(1 for r in rs if r and r.get("certified"))
        rows.append(
            [
                _solver_label(s),
                f"{ok}/{len(insts)} ({100 * ok / len(insts):.0f} %)",
                f"{means[s] / best:.3f}",
                fmt_time(means[s]),
                fmt_time(sgm([t_eff(r) for r in rs if r is not None], 1e-3)),
            ]
        )
    out += [
        table(
            [
                "solver",
                "certified",
                "shifted geo. mean (qpbenchmark: shift 10 s, relative to best)",
                "same, absolute",
                "shifted geo. mean, shift 1 ms",
            ],
            rows,
        ),
        "",
    ]
    out += [
        f"Instances: {', '.join(insts)} (protocol: rho = 5, seed 0; the paper case is its four "
        "reconfigurations in sequence). Shifted geometric mean as qpbenchmark's `shgeom`: "
        "exp(mean(log(t + shift))) - shift over the instances, failures (uncertified, error, timeout, or "
        "not run after a timeout on a smaller instance) counted at the case's time limit, then divided by "
        "the best solver's. A 10 s shift weighs run times well below 1 s (the paper and N = 16 cases) "
        "hardly at all, so the last column gives the same mean with a 1 ms shift.",
        "",
    ]
    for inst in insts:
        rows = []
        ref = _reference(by, inst, solvers)
        for s in solvers:
            r = by.get((inst, s))
            if r is None:
                continue
            status = (
                "certified"
                if r.get("certified")
                else (r.get("skipped") or r.get("error") or f"not certified (slack {r.get('slack', 0):.3g})")
            )
            answered = r.get("time") and r.get("cost") is not None  # certified, or an uncertified answer
            ratio = f"{r['time'] / ref['time']:.1f}x" if ref and answered else "-"
            dcost = (
                f"{100 * (r['cost'] - ref['cost']) / ref['cost']:+.3f} %"
                if ref and r.get("cost") is not None and ref.get("cost")
                else "-"
            )
            rows.append(
                [
                    _solver_label(s),
                    fmt_time(r.get("time")),
                    r.get("iterations", "-"),
                    f"{r['cost']:.6g}" if r.get("cost") is not None else "-",
                    _jlb(r),
                    status[:90],
                    ratio,
                    dcost,
                ]
            )
        out += [
            f"**{inst}** (time: median of {_rounds(by, inst)} run(s) inside the case's process; budget "
            f"{_budget(by, inst):g} s; ratios and cost differences against "
            f"{_solver_label(ref['solver']) if ref else '-'}, the fastest certified QP backend of frpqp):",
            "",
            table(
                [
                    "solver",
                    "time",
                    "SCP iterations",
                    "final cost J",
                    "J / LB",
                    "result",
                    "time ratio",
                    "cost vs ref",
                ],
                rows,
            ),
            "",
        ]
    return out


def _reference(by: dict[tuple[str, str], dict[str, Any]], inst: str, solvers: list[str]) -> dict[str, Any] | None:
    cands = [
        by[(inst, s)]
        for s in solvers
        if (inst, s) in by
        and by[(inst, s)].get("certified")
        and not s.startswith("peer:cvxpy")
        and not s.startswith("peer:casadi")
    ]
    return min(cands, key=lambda r: r["time"]) if cands else None


def _rounds(by: dict, inst: str) -> Any:
    for (i, _), r in by.items():
        if i == inst and r.get("spec"):
            return r["spec"].get("rounds", 1)
    return 1


def _budget(by: dict, inst: str) -> float:
    for (i, _), r in by.items():
        if i == inst:
            return float(r.get("budget", 0))
    return 0.0


def _solver_label(s: str) -> str:
    return {
        "peer:piqp": "piqp (persistent, peers/persistent_qp.py)",
        "peer:proxqp": "proxqp (persistent, peers/persistent_qp.py)",
        "peer:cvxpy": "peer: same SCP, QPs in CVXPY (+Clarabel)",
        "peer:casadi": "peer: non-convex NLP in CasADi + IPOPT",
    }.get(s, f"{s} (generic, rebuilt each QP)" if s.startswith("qpsolvers:") else f"{s} (persistent)")


def scaling() -> list[str]:
    data = _load("bench_scaling.json")
    out = ["### Scaling against N (rho = 5, seed 0)", ""]
    if not data:
        return out + ["bench_scaling.py did not produce results.", ""]
    out += _quick_note(data)
    recs = data["records"]
    cases = [r for r in recs if r.get("kind") == "case"]
    ns = sorted({r["n"] for r in cases})
    by = {(r["assign"], r["n"]): r for r in cases}
    rows = []
    for n in ns:
        row: list[Any] = [n]
        for a in ("fixed", "optimal"):
            r = by.get((a, n))
            if r is None:
                row += ["-"] * 5
            elif r.get("certified"):
                row += [
                    fmt_time(r["time"]),
                    r.get("iterations"),
                    _jlb(r),
                    f"{r.get('peak_rss_mb', 0):.0f}",
                    r.get("max_pairs") if r.get("max_pairs") is not None else "-",
                ]
            else:
                why = r.get("skipped") or ("timeout" if r.get("timeout") else (r.get("error") or "not certified"))
                row += [why[:60], "-", "-", f"{r['peak_rss_mb']:.0f}" if r.get("peak_rss_mb") else "-", "-"]
        used = {
            str(r.get("backend_used") or r.get("solver"))
            for a in ("fixed", "optimal")
            if (r := by.get((a, n))) and r.get("certified")
        }
        row.append(", ".join(sorted(used)) or "-")
        rows.append(row)
    out.append(
        table(
            [
                "N",
                "fixed: time",
                "its",
                "J / LB",
                "peak RSS (MB)",
                "pairs in QP",
                "optimal: time",
                "its",
                "J / LB",
                "peak RSS (MB)",
                "pairs in QP",
                "backend",
            ],
            rows,
        )
    )
    budget = cases[0].get("budget") if cases else None
    base = min((r.get("base_rss_mb") or math.inf for r in cases), default=math.inf)
    out += [
        "",
        f"Budget {budget:g} s per case; after a timeout the larger N of that assignment are not run. "
        "J / LB as in the targets table (LB: unconstrained minimum-energy cost, same boundary data). "
        + (
            f"The solving process starts at about {base:.0f} MB (interpreter, numpy, solvers). "
            if math.isfinite(base)
            else ""
        ),
        "",
    ]
    fit = next((r for r in recs if r.get("kind") == "fit"), None)
    if fit:
        fits = fit.get("fits", {})
        txt = ", ".join(f"{a}: time ~ N^{v:.2f}" for a, v in fits.items() if v is not None)
        out += [
            f"Fitted exponents (least squares on log t against log N, certified cases with N >= 16): {txt}.",
            "",
            "![scaling](scaling.png)",
            "",
        ]
    prof = next((r for r in recs if r.get("kind") == "profile"), None)
    if prof:
        out += profile_section(prof)
    return out


def profile_section(prof: dict[str, Any]) -> list[str]:
    n = prof.get("n")
    out = [f"#### Where the time goes: N = {n}, optimal assignment (cProfile)", ""]
    if not prof.get("profile_top"):
        return out + [f"No profile: {prof.get('error', 'the profiled run gave none')}.", ""]
    total = prof.get("time") or 1.0
    out.append(
        f"Profiled run: {fmt_time(prof.get('time'))} under the profiler (certified: {prof.get('certified')}, "
        f"{prof.get('iterations')} SCP iterations, peak RSS {prof.get('peak_rss_mb', 0):.0f} MB)."
    )
    out += ["", "frpqp functions by cumulative time:", ""]
    out.append(
        table(
            ["function", "calls", "cumulative", "% of run"],
            [
                [f"`{r['function']}`", r["calls"], fmt_time(r["cumtime"]), f"{100 * r['cumtime'] / total:.0f} %"]
                for r in prof.get("profile_cum", [])[:15]
            ],
        )
    )
    out += ["", "All functions by internal time (time spent in the function itself):", ""]
    out.append(
        table(
            ["function", "calls", "internal", "% of run"],
            [
                [f"`{r['function']}`", r["calls"], fmt_time(r["tottime"]), f"{100 * r['tottime'] / total:.0f} %"]
                for r in prof.get("profile_top", [])[:15]
            ],
        )
    )
    return out + [""]


def section_hybrid() -> list[str]:
    hy = _load("bench_hybrid.pytest.json")
    out = ["## The hybrid layer: simulator and library build", ""]
    if not hy:
        return out + ["bench_hybrid.py did not produce results.", ""]
    sim = _bench(hy, "test_simulator_1000_vehicles_3000_steps")
    libs = [b for b in hy["benchmarks"] if b["name"].startswith("test_library_12_pairs_inline")]
    pool = next((b for b in hy["benchmarks"] if b["name"].startswith("test_library_12_pairs_process_pool")), None)
    rows = []
    if sim:
        ex = sim["extra_info"]
        rows.append(
            [
                "simulator: 1,000 vehicles x 3,000 steps (3e6 vehicle-steps), exact-ZOH PD loop",
                fmt_time(sim["stats"]["median"]) + f" (min {fmt_time(sim['stats']['min'])})",
                "<= 1 s",
                met(sim["stats"]["median"] <= 1.0),
            ]
        )
        if "ratio" in ex:
            ratio = ex["solve_ivp_s"] / sim["stats"]["median"]
            rows.append(
                [
                    "same closed loop, scipy solve_ivp (RK45, rtol 1e-6) per vehicle; 5 vehicles timed, "
                    "extrapolated linearly to 1,000",
                    f"{fmt_time(ex['solve_ivp_s'])}; ratio {ratio:.0f}x",
                    ">= 100x",
                    met(ratio >= 100),
                ]
            )
    for lib in libs:
        ex = lib["extra_info"]
        failed = ex.get("failed_pairs") or []
        default = " (the defaults)" if ex.get("backend") == "auto" and ex.get("mirror", True) else ""
        how = (
            f"{ex.get('mirrored')} of them by time reversal"
            if ex.get("mirror", True)
            else "mirror=False: every edge by the SCP"
        )
        rows.append(
            [
                f"library of the paper's 4 formations, 12 ordered pairs, inline, backend {ex.get('backend')}, "
                f"{how}{default} ({ex.get('edges')} certified"
                + (f"; without a certificate: {', '.join(failed)}" if failed else "")
                + ")",
                fmt_time(lib["stats"]["median"]),
                "<= 50 ms",
                met(lib["stats"]["median"] <= 0.050),
            ]
        )
    if pool:
        rows.append(
            ["same (the defaults), process pool of 2 (workers warm)", fmt_time(pool["stats"]["median"]), "", ""]
        )
    out += [table(["figure", "median", "target", ""], rows), ""]
    for lib in libs:
        e = lib["extra_info"].get("edge_ms")
        if e:
            out += [
                f"Per-edge solve times of the library, backend {lib['extra_info'].get('backend')}, "
                f"mirror {lib['extra_info'].get('mirror', True)} (ms, last round): "
                + ", ".join(f"{k} {v:.1f}" for k, v in e.items())
                + ".",
                "",
            ]
    return out


def section_corpus() -> list[str]:
    """The adversarial corpus, from results/corpus.json (``benchmarks/bench_corpus.py``)."""
    data = _load("corpus.json")
    if not data:
        from bench_corpus import HEADING

        return [HEADING, "", "Run `benchmarks/bench_corpus.py` for this section.", ""]
    from bench_corpus import corpus_markdown

    return corpus_markdown(data).splitlines() + [""]


def section_shows() -> list[str]:
    """Drone shows at record scale (issue 18): bench_show.py (solves, assignment) and bench_viewer.py (frame rate)."""
    show, view = _load("bench_show.json"), _load("bench_viewer.json")
    if not show and not view:
        return []
    out = ["## Drone shows at record scale: assigned transitions, the goal assignment, the viewer", ""]
    if show:
        recs = {r["key"]: r for r in show.get("records", [])}
        meta = recs.get("meta", {})
        out += [
            f"`.venv/bin/python benchmarks/{meta.get('command', 'bench_show.py')}` (commit {meta.get('commit', '?')}; "
            f"load average at the end {recs.get('end', {}).get('loadavg', 'not recorded')}). Protocol rho = 5, seed 0, "
            "`assign=True`, frpqp's defaults; time = the solve (assignment included, instance generation "
            "not), peak RSS of the forked child. Targets: N = 4,096 certified in <= 3 s with J / LB <= 1.01; "
            "N = 10,000 in <= 10 s, <= 4 GB, J / LB <= 1.01. Times are wall-clock on a 2-core machine that "
            "may be shared: the load averages given say how loaded it was; compare rows measured together.",
            "",
        ]
        rows = []
        for key, r in recs.items():
            if not key.startswith("rho5 optimal"):
                continue
            n = r["spec"]["n"]
            goal_t, goal_m = (3.0, None) if n == 4096 else (10.0, 4096.0)
            ok = bool(r.get("certified")) and r.get("time") is not None and r["time"] <= goal_t
            ok = ok and (r.get("j_lb") or 9) <= 1.01 and (goal_m is None or r.get("peak_rss_mb", 1e9) <= goal_m)
            rows.append(
                [
                    f"N = {n:,}" + (" (under cProfile)" if r.get("profile_top") else ""),
                    "yes" if r.get("certified") else "no",
                    fmt_time(r.get("time")),
                    f"{r.get('peak_rss_mb', float('nan')):.0f} MB",
                    _jlb(r),
                    str(r.get("iterations")),
                    met(ok),
                ]
            )
        if rows:
            out += [table(["case", "certified", "time", "peak RSS", "J / LB", "iterations", "target met"], rows), ""]
        arows = []
        for key, r in recs.items():
            if key.startswith("assignment"):
                dense = fmt_time(r.get("dense_time")) if "dense_time" in r else "not run"
                arows.append(
                    [
                        f"N = {r['n']:,}",
                        r["method"],
                        fmt_time(r["time"]),
                        str(r["rounds"]),
                        f"{r['candidates']:,}",
                        f"{r['gap']:.1e}",
                        dense,
                    ]
                )
        if arows:
            out += [
                "The goal assignment alone (`frpqp.plan.assignment.optimal_assignment`: a sparse candidate graph, "
                "the matching, its dual, pricing of all N^2 pairs with one k-d tree; gap = proven bound on the "
                "distance to the optimum, 0: optimal):",
                "",
            ]
            out += [table(["N", "method", "time", "rounds", "candidate pairs", "proven gap", "dense LSAP"], arows), ""]
        srows = []
        for key, r in recs.items():
            if key.startswith("shapes "):
                sp, a = r["spec"], r.get("assignment")
                srows.append(
                    [
                        f"{sp['from']} -> {sp['to']}, N = {sp['n']:,}",
                        "yes" if r.get("certified") else ("timeout" if r.get("timeout") else "no"),
                        fmt_time(r.get("time")) if r.get("time") is not None else f"> {fmt_time(r.get('wall'))}",
                        f"{r['peak_rss_mb']:.0f} MB" if "peak_rss_mb" in r else "-",
                        _jlb(r) if r.get("certified") else "-",
                        str(r.get("iterations", "-")),
                        "-" if not a else f"{fmt_time(a['time'])}, {a['method']}, gap {a['gap']:.1e}",
                    ]
                )
        if srows:
            first = next(r["spec"] for k, r in recs.items() if k.startswith("shapes "))
            out += [
                "Shape-to-shape transitions (`--shapes`: `frpqp.instances.show_shape` clouds, spacing "
                f"{first['spacing']:g} m, eps {first['eps']:g} m, T = {first['T']:g} s, `assign=True`, defaults; "
                "each in a forked child killed at the budget; the assignment column is the one the solve made):",
                "",
                table(["transition", "certified", "time", "peak RSS", "J / LB", "iterations", "assignment"], srows),
                "",
            ]
        for key, r in recs.items():
            if key.startswith("rho5 optimal") and r.get("profile_top"):
                out += profile_section({**r, "n": r["spec"]["n"]})
    if view:
        out += [
            f"The browser viewer: `.venv/bin/python benchmarks/{view.get('command', 'bench_viewer.py')}` "
            f"(commit {view.get('commit', '?')}, load average {view.get('loadavg', 'not recorded')}): "
            "N drones from a sphere to a star (the minimum-energy paths), "
            "played in Debian's headless Chromium (software rendering, 1280 x 800); frames drawn per second of "
            "wall time while playing, median of the runs. Target: >= 30 fps at N = 10,000.",
            "",
        ]
        vrows = [
            [
                f"N = {r['n']:,}",
                f"{r['page_bytes'] / 1e6:.2f} MB",
                fmt_time(r["load_s"]),
                f"{r['fps']:.1f}",
                ", ".join(f"{x:.1f}" for x in r["fps_runs"]),
            ]
            for r in view.get("rows", [])
        ]
        out += [table(["drones", "page", "load", "fps (median)", "runs"], vrows), ""]
        if view.get("before"):
            brows = [
                [f"N = {r['n']:,}", f"{r['fps']:.1f}", ", ".join(f"{x:.1f}" for x in r["fps_runs"])]
                for r in view["before"]
            ]
            out += [
                "Before (viewer.js and html.py of the parent of the viewer's commit, the same script run just "
                "before on the same machine):",
                "",
            ]
            out += [table(["drones", "fps (median)", "runs"], brows), ""]
    return out


def section_replan() -> list[str]:
    """Replanning in flight (issue 17), as ``benchmarks/bench_replan.py`` wrote it (results/bench_replan.md)."""
    path = RESULTS / "bench_replan.md"
    if not path.exists():
        return ["## Issue 17: replanning in flight at 10 Hz", "", "bench_replan.py did not produce results.", ""]
    return path.read_text().rstrip().splitlines() + [""]


def render(quick: bool | None = None) -> str:
    runs = _load("runs.json") or {}
    if quick is None:  # any script's last run was a --quick one
        quick = any(v.get("quick", runs.get("quick")) for v in runs.get("runs", {}).values()) or bool(runs.get("quick"))
    cmd = "make bench" if not quick else ".venv/bin/python benchmarks/run.py --quick"
    head = [
        "# Benchmark results",
        "",
        "Rewritten by `benchmarks/run.py` (`make bench`); do not edit by hand (hand-written notes: "
        "benchmarks/notes/<section>.md, kept by every render)."
        + (" **This is a --quick run: small sizes only, not the targets' sizes.**" if quick else ""),
        "",
        f"- Command: `{cmd}`",
        f"- Date: {runs.get('date', _now())}; frpqp commit {git_commit()}",
        "- Machine: " + "; ".join(f"{k} {v}" for k, v in machine().items()),
        "- Versions: " + ", ".join(f"{k} {v}" for k, v in versions(PACKAGES).items()),
        "- The machine is shared (other jobs may run while this does); times are wall-clock medians.",
        "",
    ]
    if runs.get("runs"):
        head += [
            "Scripts: "
            + ", ".join(
                f"`{k}.py` {v['seconds']:.0f} s (exit {v['rc']}{', --quick' if v.get('quick') else ''})"
                for k, v in runs["runs"].items()
            )
            + f"; {sum(v['seconds'] for v in runs['runs'].values()) / 60:.0f} min in all.",
            "",
        ]
    head = _head_notes(head)
    sections = {
        "paper": section_paper,
        "swarm": section_swarm,
        "shows": section_shows,
        "hybrid": section_hybrid,
        "textbook": section_textbook,
        "corpus": section_corpus,
        "replan": section_replan,
    }
    body = [line for key, section in sections.items() for line in with_notes(key, section())]
    return "\n".join(head + body).rstrip() + "\n"


def _head_notes(head: list[str]) -> list[str]:
    """The head with benchmarks/notes/head.md: its ``- Label: ...`` lines replace the rendered ones."""
    path = NOTES / "head.md"
    if not path.exists():
        return head
    out = list(head)
    for line in path.read_text(encoding="utf-8").strip("\n").splitlines():
        label = line.split(":", 1)[0] + ":" if line.startswith("- ") and ":" in line else None
        at = next((k for k, old in enumerate(out) if label and old.startswith(label)), None)
        if at is None:
            out.insert(len(out) - 1, line)  # before the head's closing blank line
        else:
            out[at] = line
    return out


def with_notes(key: str, lines: list[str]) -> list[str]:
    """A section's rendered lines, then its hand-written notes (benchmarks/notes/<key>.md), verbatim.

    RESULTS.md is rewritten at every render; what a person adds to a section (how a figure was
    measured by hand, a side-by-side comparison, a quiet re-run) goes in that section's notes file.
    """
    path = NOTES / f"{key}.md"
    if not path.exists():
        return lines
    note = path.read_text(encoding="utf-8").strip("\n").splitlines()
    body = lines[:-1] if lines and lines[-1] == "" else lines
    return body + ([""] if body else []) + note + [""]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="small sizes only (for testing the suite)")
    ap.add_argument("--render", action="store_true", help="only rewrite RESULTS.md from benchmarks/results/")
    ap.add_argument(
        "--only",
        nargs="+",
        choices=SCRIPTS,
        help="run only these scripts, then render (the other scripts' last results are kept)",
    )
    args = ap.parse_args(argv)
    if not args.render:
        t0 = time.perf_counter()
        run_scripts(args.only or SCRIPTS, args.quick)
        print(f"[bench] all scripts: {time.perf_counter() - t0:.0f} s", flush=True)
    OUT.write_text(render())
    print(f"[bench] wrote {OUT.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
