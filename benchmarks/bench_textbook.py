"""frpqp's default against the textbook sampled SCP a user would write in CVXPY.

The peer is benchmarks/peers/textbook_cvxpy.py (:func:`peers.textbook_cvxpy.solve_textbook`):
sampled half-spaces at M uniform times, re-linearised each iteration, every QP solved by
CVXPY. Its answers are converted to frpqp trajectories (:func:`frpqp.basis.from_paper`) and
checked with frpqp's continuous-time certificate.

What is measured, in one process, interleaved (every round runs every configuration once,
in a rotated order; the figures are medians over the timed rounds after one warm-up round):

- ``frpqp``: ``frpqp.solve_problem(problem, backend="auto")`` on the paper's four
  reconfigurations, certificates included (each round's figure is the median of
  ``FRPQP_INNER`` back-to-back runs: one run takes milliseconds);
- ``textbook``: the peer as specified (CVXPY's default QP solver, the directions as a DPP
  ``cp.Parameter``) at M = 31, 61, 121, 301;
- ``textbook, rebuilt``: the same with the ``cp.Problem`` rebuilt every iteration (at M = 301
  timed once, in the warm-up round: OSQP's cold starts stall there and the run takes minutes);
- ``textbook, Clarabel``: the same as ``textbook`` with ``solver="CLARABEL"`` named (what a
  user does after CVXPY's "solution may be inaccurate" warnings from OSQP);
- ``certify-and-inflate``: the peer wrapped in a loop a user holding frpqp's certificate
  could write: solve, certify, and while the certificate finds a shortfall below eps, add
  1.1 times that shortfall to the sampled rows' margin and solve again (at most
  ``INFLATE_ROUNDS`` solves); timed at the smallest M where its four answers certify (the
  loop's certifications are in its time).

The peer's time is the four ``solve_textbook`` calls (building, CVXPY compilation and
solves; not the certification done here afterwards), frpqp's time its four solves with
their certificates. The selection rule of issue 10 is "the smallest M whose four answers
the certificate accepts", and the M = 31 dip is reported against eps.

Run ``.venv/bin/python benchmarks/bench_textbook.py [--rounds R] [--quick]``: writes
benchmarks/results/textbook.json and prints :func:`textbook_markdown` of it. Under pytest
(``.venv/bin/python -m pytest benchmarks/bench_textbook.py``) the pytest-benchmark cases time
frpqp and the plain peer per M, and two tests check the answers.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import json
import os
import statistics
import sys
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))

from harness import git_commit, machine, table, versions, write_json  # noqa: E402

import frpqp  # noqa: E402
from frpqp import paper  # noqa: E402
from frpqp.basis import from_paper  # noqa: E402
from frpqp.trajectory import Trajectory  # noqa: E402

QUICK = os.environ.get("FRPQP_BENCH_QUICK", "") not in ("", "0")
M_VALUES: tuple[int, ...] = (31, 61, 121, 301)
EDGES: list[tuple[str, str]] = list(paper.reconfigurations())
PROBLEMS: list[frpqp.Problem] = [paper.problem(a, b) for a, b in EDGES]
FRPQP_INNER = 15
INFLATE_ROUNDS = 6
RESULTS_PATH = HERE / "results" / "textbook.json"
HEADING = "## frpqp against the textbook sampled SCP in CVXPY"  #: its RESULTS.md section
PACKAGES = ["numpy", "scipy", "cvxpy", "osqp", "clarabel", "daqp", "frpqp"]


# ---- the two solvers -------------------------------------------------------------------------


def solve_frpqp() -> list[Any]:
    """frpqp's default on the four reconfigurations (backend ``"auto"``, certified)."""
    return [frpqp.solve_problem(p, backend="auto") for p in PROBLEMS]


def _peer(problem: frpqp.Problem, M: int, **kw: Any) -> Any:
    from peers.textbook_cvxpy import solve_textbook

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # OSQP's "solution may be inaccurate": recorded in the history
        return solve_textbook(problem, M, **kw)


def to_trajectory(problem: frpqp.Problem, accel_coeffs: np.ndarray) -> Trajectory:
    """frpqp's trajectory of monomial acceleration coefficients in t (N, D, K+1)."""
    return Trajectory(problem, from_paper(accel_coeffs, problem.T))


def solve_inflated(problem: frpqp.Problem, M: int, **kw: Any) -> tuple[Any, float, int]:
    """The peer under certify-and-inflate: re-solve with a larger margin while the certificate fails.

    Returns
    -------
    result, margin, solves
        The last answer (its ``iterations`` counts the QPs of every solve), the margin (m) it was
        solved with, the number of peer solves.
    """
    margin, solves, qps = 0.0, 0, 0
    while True:
        res = _peer(problem, M, margin=margin, **kw)
        solves += 1
        qps += res.iterations
        cert = frpqp.certify(to_trajectory(problem, res.accel_coeffs))
        shortfall = problem.eps - cert.min_separation
        # stop when certified, when inflating cannot help (a boundary-accuracy or region failure), or out of solves
        if cert.holds or shortfall <= 0 or solves >= INFLATE_ROUNDS:
            return dataclasses.replace(res, iterations=qps), margin, solves
        margin += 1.1 * shortfall + 1e-7 * problem.eps


def edge_record(problem: frpqp.Problem, res: Any, margin: float = 0.0, solves: int = 1) -> dict[str, Any]:
    """One peer answer, converted, verified and certified."""
    traj = to_trajectory(problem, res.accel_coeffs)
    cert = frpqp.certify(traj)
    p0_err = float(np.max(np.abs(traj.position(0.0) - problem.initial.p)))
    pT_err = float(np.max(np.abs(traj.position(problem.T) - problem.final.p)))
    return dict(
        cost=float(res.cost),
        traj_cost=float(traj.cost),
        cost_mismatch=float(abs(traj.cost - res.cost)),
        p0_error=p0_err,
        pT_error=pT_err,
        iterations=int(res.iterations),
        status=res.status,
        solver=res.solver,
        min_sampled_separation=float(res.min_sampled_separation),
        certified=bool(cert.holds),
        min_separation=float(cert.min_separation),
        pair=[int(x) for x in cert.pair],
        time_of_min=float(cert.time),
        region_violation=float(cert.region_violation),
        boundary_error=float(cert.boundary_error),
        margin=float(margin),
        solves=int(solves),
    )


def frpqp_record(sols: list[Any]) -> list[dict[str, Any]]:
    """frpqp's answers, per edge."""
    return [
        dict(
            cost=float(s.cost),
            iterations=int(s.iterations),
            certified=bool(s.certificate.holds),
            min_separation=float(s.certificate.min_separation),
            pair=[int(x) for x in s.certificate.pair],
            time_of_min=float(s.certificate.time),
            region_violation=float(s.certificate.region_violation),
            backend=str(getattr(s, "backend", "")),
        )
        for s in sols
    ]


# ---- configurations --------------------------------------------------------------------------


def _config(key: str, label: str, M: int, inflate: bool = False, once: bool = False, **kw: Any) -> dict[str, Any]:
    return dict(key=key, label=label, M=M, inflate=inflate, once=once, kw=kw)


def plain_configs(ms: tuple[int, ...]) -> list[dict[str, Any]]:
    """The peer as specified, rebuilt each iteration, and with Clarabel named, at every M."""
    out = []
    for M in ms:
        out.append(_config(f"textbook|M={M}", "textbook (CVXPY default solver, DPP parameters)", M))
    for M in ms:
        # at M = 301 OSQP's cold starts stall (50 QPs, over a minute): timed once, in the warm-up round
        out.append(
            _config(f"rebuilt|M={M}", "textbook, problem rebuilt each iteration", M, once=M >= 301, parameters=False)
        )
    for M in ms:
        out.append(_config(f"clarabel|M={M}", "textbook, solver=CLARABEL named", M, solver="CLARABEL"))
    return out


def run_config(cfg: dict[str, Any]) -> tuple[float, list[dict[str, Any]]]:
    """Time one configuration on the four edges; return (seconds, per-edge records)."""
    answers = []
    t0 = time.perf_counter()
    for p in PROBLEMS:
        if cfg["inflate"]:
            answers.append((p, *solve_inflated(p, cfg["M"], **cfg["kw"])))
        else:
            answers.append((p, _peer(p, cfg["M"], **cfg["kw"]), 0.0, 1))
    elapsed = time.perf_counter() - t0
    return elapsed, [edge_record(p, r, margin, n) for p, r, margin, n in answers]


def time_frpqp(inner: int) -> tuple[float, list[Any]]:
    """Median of ``inner`` back-to-back runs of frpqp's four solves, and the last answers."""
    times, sols = [], []
    for _ in range(inner):
        t0 = time.perf_counter()
        sols = solve_frpqp()
        times.append(time.perf_counter() - t0)
    return float(statistics.median(times)), sols


def smallest_certified(configs: list[dict[str, Any]], records: dict[str, list[dict[str, Any]]]) -> int | None:
    """The smallest M among ``configs`` whose four answers are all certified."""
    for cfg in sorted(configs, key=lambda c: c["M"]):
        if all(e["certified"] for e in records[cfg["key"]]):
            return int(cfg["M"])
    return None


# ---- the measurement -------------------------------------------------------------------------


def measure(rounds: int = 5, ms: tuple[int, ...] = M_VALUES, inner: int = FRPQP_INNER) -> dict[str, Any]:
    """Everything of issue 10 in one process: a warm-up round (selection), then ``rounds`` timed rounds."""
    started = time.perf_counter()
    configs = plain_configs(ms)
    records: dict[str, list[dict[str, Any]]] = {}
    # warm-up round: imports, CVXPY's first use, frpqp's cached bases; it also selects the M of
    # the certify-and-inflate variants (the smallest M whose four answers certify)
    _, sols = time_frpqp(2)
    fr_records = frpqp_record(sols)
    times: dict[str, list[float]] = {c["key"]: [] for c in configs}
    for cfg in configs:
        t_cfg, records[cfg["key"]] = run_config(cfg)
        if cfg["once"]:  # timed by this run only (cvxpy is warm by then: earlier configurations used it)
            times[cfg["key"]].append(t_cfg)
    inflate_search: dict[str, dict[str, Any]] = {}
    for name, kw in (("inflate", {}), ("inflate-clarabel", {"solver": "CLARABEL"})):
        found = None
        tried = {}
        for M in ms:
            cfg = _config(f"{name}|M={M}", "", M, inflate=True, **kw)
            t, recs = run_config(cfg)
            tried[str(M)] = dict(certified=sum(e["certified"] for e in recs), time=t)
            if all(e["certified"] for e in recs):
                records[cfg["key"]] = recs
                found = M
                break
        inflate_search[name] = dict(M=found, tried=tried)
        if found is not None:
            label = (
                "certify-and-inflate (CVXPY default solver)"
                if name == "inflate"
                else ("certify-and-inflate, solver=CLARABEL")
            )
            configs.append(_config(f"{name}|M={found}", label, found, inflate=True, **kw))
            times[configs[-1]["key"]] = []
    # timed rounds, interleaved, order rotated each round
    fr_times: list[float] = []
    for r in range(rounds):
        order = configs[r % len(configs) :] + configs[: r % len(configs)]
        t, sols = time_frpqp(inner)
        fr_times.append(t)
        for cfg in order:
            if cfg["once"]:
                continue
            t_cfg, recs = run_config(cfg)
            times[cfg["key"]].append(t_cfg)
            records[cfg["key"]] = recs
            if r % 2:  # frpqp between the peer's configurations too, not only at the round's start
                t, sols = time_frpqp(inner)
                fr_times.append(t)
    fr_median = float(statistics.median(fr_times))
    fr_cost = sum(e["cost"] for e in fr_records)
    out_configs = []
    for cfg in configs:
        recs = records[cfg["key"]]
        med = float(statistics.median(times[cfg["key"]]))
        cost = sum(e["cost"] for e in recs)
        out_configs.append(
            dict(
                key=cfg["key"],
                label=cfg["label"] + (" (one run)" if cfg["once"] else ""),
                M=cfg["M"],
                options={k: v for k, v in cfg["kw"].items()},
                inflate=cfg["inflate"],
                times=times[cfg["key"]],
                time=med,
                ratio=med / fr_median,
                certified=sum(e["certified"] for e in recs),
                cost=cost,
                frpqp_cost_rel=(fr_cost - cost) / cost,
                min_separation=min(e["min_separation"] for e in recs),
                iterations=sum(e["iterations"] for e in recs),
                solvers=sorted({e["solver"] for e in recs}),
                edges=recs,
            )
        )
    by_key = {c["key"]: c for c in out_configs}
    plain = [c for c in configs if c["key"].startswith("textbook|")]
    accepted = smallest_certified(plain, records)
    m31 = by_key.get(f"textbook|M={ms[0]}")
    return dict(
        name="textbook",
        quick=QUICK,
        date=time.strftime("%Y-%m-%d %H:%M:%S %Z"),
        rounds=rounds,
        ms=list(ms),
        frpqp_inner=inner,
        machine=machine(),
        versions=versions(PACKAGES),
        commit=git_commit(),
        eps=float(PROBLEMS[0].eps),
        edges=[f"{a} -> {b}" for a, b in EDGES],
        frpqp=dict(times=fr_times, time=fr_median, cost=fr_cost, edges=fr_records),
        configs=out_configs,
        accepted_M=accepted,
        accepted_key=f"textbook|M={accepted}" if accepted is not None else None,
        inflate_search=inflate_search,
        dip=(
            dict(
                M=ms[0],
                min_separation=m31["min_separation"],
                shortfall=float(PROBLEMS[0].eps) - m31["min_separation"],
                edges=[
                    dict(
                        edge=f"{a} -> {b}",
                        min_separation=e["min_separation"],
                        time=e["time_of_min"],
                        pair=e["pair"],
                        region_violation=e["region_violation"],
                    )
                    for (a, b), e in zip(EDGES, m31["edges"], strict=True)
                ],
            )
            if m31
            else None
        ),
        wall=time.perf_counter() - started,
    )


# ---- rendering -------------------------------------------------------------------------------


def _ms(t: float) -> str:
    return f"{t * 1e3:.1f} ms" if t < 1 else f"{t:.2f} s"


def textbook_markdown(results: dict[str, Any]) -> str:
    """A RESULTS.md section of :func:`measure`'s results."""
    fr = results["frpqp"]
    eps = results["eps"]
    by_key = {c["key"]: c for c in results["configs"]}
    acc = results.get("accepted_M")
    out = [
        HEADING,
        "",
        "The peer (`benchmarks/peers/textbook_cvxpy.py`): monomial input coefficients in s = t/T, boundary "
        "conditions as equalities, exact energy (Gauss-Legendre), the separation half-spaces at M uniform "
        "samples re-linearised each iteration, the region box at the samples, first iterate the minimum-energy "
        "QP, stop at a relative cost change < 1e-4 once the samples are feasible (at most 50 QPs); its answers "
        "are converted with `frpqp.basis.from_paper` and certified by `frpqp.certify`. "
        f"One process, interleaved rounds, medians of {results['rounds']} timed rounds after a warm-up round "
        f"(frpqp: median of {results['frpqp_inner']} back-to-back runs per sample). Peer time: the four "
        '`solve_textbook` calls; frpqp time: `frpqp.solve_problem(p, backend="auto")` on the four edges, '
        "certificates included.",
        "",
        f"- frpqp: **{_ms(fr['time'])}** for the four reconfigurations, "
        f"{sum(e['certified'] for e in fr['edges'])}/4 certified, J = {fr['cost']:.6f} "
        f"(worst certified separation {min(e['min_separation'] for e in fr['edges']):.6f} m).",
    ]
    if acc is not None:
        c = by_key[results["accepted_key"]]
        out.append(
            f"- Smallest M whose four textbook answers the certificate accepts: **M = {acc}**; peer "
            f"{_ms(c['time'])}, **{c['ratio']:.0f}x** frpqp's time (target >= 100x)."
        )
    else:
        out.append(
            f"- Smallest M of {', '.join(str(m) for m in results['ms'])} whose four textbook answers the certificate "
            "accepts: **none**. At every M the converged answer touches eps at a sample and dips below it "
            "between samples (the dip shrinks like (T/M)^2 but does not vanish), so no M of the textbook peer "
            "is certified; the table gives the ratio at each M and the certify-and-inflate variant the cheapest "
            "certified textbook answers."
        )
    d = results.get("dip")
    if d:
        worst = min(d["edges"], key=lambda e: e["min_separation"])
        regs = [e for e in d["edges"] if e["region_violation"] > 0]
        out.append(
            f"- M = {d['M']} dip: certified minimum separation **{d['min_separation']:.4f} m** against eps = "
            f"{eps:g} ({worst['edge']}, pair {tuple(worst['pair'])}, t = {worst['time']:.2f} s; "
            f"{d['shortfall']:.4f} m short); region violation: "
            + (", ".join(f"{e['edge']} {e['region_violation']:.3g} m" for e in regs) if regs else "none")
            + "."
        )
    out += ["", "Peer configurations (four edges each):", ""]
    rows = []
    for c in results["configs"]:
        rows.append(
            [
                c["label"] + (" (extra information, not the textbook peer)" if c["inflate"] else ""),
                str(c["M"]),
                "/".join(c["solvers"]),
                f"{c['certified']}/4",
                f"{c['min_separation']:.6f}",
                f"{c['cost']:.6f}",
                f"{100 * c['frpqp_cost_rel']:+.3f} %",
                str(c["iterations"]),
                _ms(c["time"]),
                f"{c['ratio']:.0f}x",
            ]
        )
    out += table(
        [
            "peer",
            "M",
            "QP solver",
            "certified",
            "min separation (m)",
            "J (4 edges)",
            "frpqp J rel. to peer",
            "QPs",
            "median time",
            "peer / frpqp",
        ],
        rows,
    ).splitlines()
    out += [
        "",
        "Per edge, J of frpqp and of the textbook peer (CVXPY default solver), certified minimum separation:",
        "",
    ]
    head = ["edge", "frpqp J", "frpqp min sep"]
    plain = [c for c in results["configs"] if c["key"].startswith("textbook|")]
    for c in plain:
        head += [f"peer J, M={c['M']}", f"min sep, M={c['M']}"]
    rows = []
    for k, name in enumerate(results["edges"]):
        row = [name, f"{fr['edges'][k]['cost']:.6f}", f"{fr['edges'][k]['min_separation']:.4f}"]
        for c in plain:
            e = c["edges"][k]
            row += [f"{e['cost']:.6f}", f"{e['min_separation']:.4f}" + ("" if e["certified"] else " ✗")]
        rows.append(row)
    out += table(head, rows).splitlines()
    infl = [c for c in results["configs"] if c["inflate"]]
    if infl:
        out += ["", "Certify-and-inflate margins (m) per edge, and peer solves:", ""]
        out += table(
            ["variant", "M"] + results["edges"],
            [[c["label"], str(c["M"])] + [f"{e['margin']:.4g} ({e['solves']})" for e in c["edges"]] for c in infl],
        ).splitlines()
    for name, s in results.get("inflate_search", {}).items():
        if s["M"] is None:
            out += ["", f"{name}: no M certified all four edges (tried {s['tried']})."]
    edges = [e for c in results["configs"] for e in c["edges"]]
    out += [
        "",
        "Conversion check over every peer answer above (`Trajectory(problem, from_paper(accel_coeffs, T))`): "
        f"max |p(0) - p0| = {max(e['p0_error'] for e in edges):.1e} m, "
        f"max |p(T) - pT| = {max(e['pT_error'] for e in edges):.1e} m (the solver's equality accuracy), "
        f"max |traj.cost - J| = {max(e['cost_mismatch'] for e in edges):.1e}; the certificate's boundary error "
        f"(relative, p, v, a at 0 and T) is at most {max(e['boundary_error'] for e in edges):.1e} "
        "(the certificate requires <= 1e-8).",
    ]
    out += [
        "",
        "- Machine: " + "; ".join(f"{k} {v}" for k, v in results["machine"].items()),
        "- Versions: " + ", ".join(f"{k} {v}" for k, v in results["versions"].items()),
        f"- frpqp commit {results['commit']}; {results['date']}; the run took {results['wall']:.0f} s.",
        "",
    ]
    return "\n".join(out)


def write_results(results: dict[str, Any], path: Path = RESULTS_PATH) -> None:
    """Write the results as JSON."""
    write_json(path, results)


def main(argv: list[str] | None = None) -> int:
    """Measure, write benchmarks/results/textbook.json, print the markdown."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rounds", type=int, default=3 if QUICK else 5, help="timed rounds (default 5)")
    ap.add_argument("--quick", action="store_true", help="M = 31 and 61 only, 2 rounds")
    ap.add_argument("--render", action="store_true", help="only print the markdown of the last results")
    args = ap.parse_args(argv)
    if args.render:
        print(textbook_markdown(json.loads(RESULTS_PATH.read_text())))
        return 0
    ms = M_VALUES[:2] if args.quick or QUICK else M_VALUES
    rounds = 2 if args.quick else args.rounds
    results = measure(rounds=rounds, ms=ms)
    results["quick"] = bool(args.quick or QUICK)
    write_results(results)
    print(textbook_markdown(results))
    print(f"[bench_textbook] wrote {RESULTS_PATH.relative_to(ROOT)}", file=sys.stderr)
    return 0


# ---- pytest ----------------------------------------------------------------------------------

_needs_cvxpy = pytest.mark.skipif(importlib.util.find_spec("cvxpy") is None, reason="cvxpy (bench extra) not installed")
_MS_TESTED = M_VALUES[:2] if QUICK else M_VALUES
_GROUP = "issue 10: paper's four reconfigurations, frpqp vs the textbook sampled SCP in CVXPY"


@pytest.mark.benchmark(group=_GROUP)
def test_textbook_frpqp(benchmark: Any) -> None:
    """frpqp's default (backend "auto"), four edges, certified."""
    solve_frpqp()
    sols = benchmark.pedantic(solve_frpqp, rounds=30, iterations=1, warmup_rounds=2)
    assert all(s.certificate.holds for s in sols)
    benchmark.extra_info.update(
        certified=4, cost=sum(s.cost for s in sols), min_separation=min(s.certificate.min_separation for s in sols)
    )


@_needs_cvxpy
@pytest.mark.benchmark(group=_GROUP)
@pytest.mark.parametrize("M", _MS_TESTED)
def test_textbook_peer(benchmark: Any, M: int) -> None:
    """The textbook peer at M samples, four edges (certified or not: recorded)."""

    def run() -> list[Any]:
        return [_peer(p, M) for p in PROBLEMS]

    run()
    results = benchmark.pedantic(run, rounds=3 if M >= 301 else 5, iterations=1, warmup_rounds=0)
    recs = [edge_record(p, r) for p, r in zip(PROBLEMS, results, strict=True)]
    benchmark.extra_info.update(
        M=M,
        certified=sum(e["certified"] for e in recs),
        cost=sum(e["cost"] for e in recs),
        min_separation=min(e["min_separation"] for e in recs),
        solver=sorted({e["solver"] for e in recs}),
    )
    for p, e in zip(PROBLEMS, recs, strict=True):  # the conversion is exact
        assert e["p0_error"] == 0.0 or e["p0_error"] < 1e-12 * np.abs(p.initial.p).max()
        assert e["pT_error"] < 1e-5
        assert e["cost_mismatch"] <= 1e-12 * max(e["cost"], 1.0)
        assert e["min_sampled_separation"] >= p.eps * (1 - 1e-5) or e["status"] != "converged"


@_needs_cvxpy
def test_textbook_accepted_answer_certified_and_cost_close() -> None:
    """At the accepted M the peer's answers certify and cost about what frpqp's do.

    The plain peer is tried first (issue 10's rule: the smallest M of M_VALUES whose four answers
    certify). If no M certifies, as on the paper's instance, the certify-and-inflate peer is used
    at its smallest certified M. The cost difference is printed (``-s``).
    """
    fr = solve_frpqp()
    fr_cost = np.array([s.cost for s in fr])
    accepted, recs, variant = None, None, "textbook"
    for M in _MS_TESTED:
        recs = [edge_record(p, _peer(p, M)) for p in PROBLEMS]
        if all(e["certified"] for e in recs):
            accepted = M
            break
    if accepted is None:
        variant = "certify-and-inflate"
        for M in _MS_TESTED:
            recs = [edge_record(p, *solve_inflated(p, M)) for p in PROBLEMS]
            if all(e["certified"] for e in recs):
                accepted = M
                break
    assert accepted is not None and recs is not None, "no M certifies the peer, even with inflation"
    peer_cost = np.array([e["cost"] for e in recs])
    rel = (fr_cost - peer_cost) / peer_cost
    print(
        f"\n[textbook] {variant} accepted at M = {accepted}: peer J {peer_cost.sum():.6f}, frpqp J "
        f"{fr_cost.sum():.6f}, frpqp relative to peer {100 * (fr_cost.sum() / peer_cost.sum() - 1):+.3f} % "
        f"(per edge {np.array2string(100 * rel, precision=3)} %)"
    )
    assert all(e["certified"] for e in recs)
    assert np.all(np.abs(rel) < 0.02)  # within 2 % per edge
    assert fr_cost.sum() <= peer_cost.sum() * (1 + 1e-4)  # frpqp is not worse than a certified peer


@_needs_cvxpy
def test_textbook_m31_dips_below_eps() -> None:
    """DESIGN.md section 4: the instance solved at 31 samples dips to about 9.88 between them."""
    recs = [edge_record(p, _peer(p, 31)) for p in PROBLEMS]
    assert all(e["min_sampled_separation"] >= p.eps * (1 - 1e-5) for p, e in zip(PROBLEMS, recs, strict=True))
    worst = min(e["min_separation"] for e in recs)
    print(f"\n[textbook] M = 31: certified minimum separation {worst:.4f} m (eps 10)")
    assert 9.8 < worst < 9.95


if __name__ == "__main__":
    raise SystemExit(main())
