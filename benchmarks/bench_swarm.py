"""Swarm targets (issues 3, 10 and 19): the protocol cases, one record per (case, seed).

| case | target |
|---|---|
| rho = 5, fixed, N = 20, 20 seeds | 100 % certified; median <= 0.5 s (issue 3) |
| rho = 5, fixed, N = 100, seeds 0-4 | certified; median <= 1.5 s; J / LB <= 1.4 on every seed (issue 19) |
| rho = 5, fixed, N = 256, seeds 0-4 | certified; median <= 8 s; J / LB <= 1.4 on every seed (issue 19) |
| rho = 5, fixed, N = 1024, seeds 0-4 | certified; median <= 90 s; J / LB <= 1.5; peak RSS <= 4 GB (issue 19) |
| rho = 5, optimal, N = 1024, seed 0 | certified; about 2 s (not worse: <= 2.5 s); peak RSS <= 4 GB |

LB is the cost of the unconstrained minimum-energy trajectories with the same boundary data
(no separation; :func:`corpus.unconstrained`). Each solve is ``frpqp.solve_problem(problem,
assign=...)`` with frpqp's defaults (backend "auto", method "auto"), in a forked child under a
hard wall-clock budget (a timeout is a failure, never a hang). A case whose first seed times out
does not run its other seeds. A side table runs ``method="split"`` and ``method="central"`` on
N = 100, seeds 0 and 1 (information, no target; "auto" is the consensus step there). A record
keeps certified, time, iterations, cost, LB, J / LB, peak RSS, and for an uncertified answer the
certificate's worst pair and the slack left (eps - min separation). Records: benchmarks/results/bench_swarm.json.
"""

from __future__ import annotations

import pytest
from harness import QUICK, Recorder, run_case, swarm_backend, warm

CASES = [
    # key, n, rho, assign, seeds, budget per seed (s), target (s), memory target (MB), J/LB target, method
    ("rho5 fixed N20", 20, 5.0, False, list(range(20)), 30.0, 0.5, None, None, "auto"),
    ("rho5 fixed N100", 100, 5.0, False, list(range(5)), 30.0, 1.5, None, 1.4, "auto"),
    ("rho5 fixed N256", 256, 5.0, False, list(range(5)), 60.0, 8.0, None, 1.4, "auto"),
    ("rho5 fixed N1024", 1024, 5.0, False, list(range(5)), 150.0, 90.0, 4096.0, 1.5, "auto"),
    ("rho5 optimal N1024", 1024, 5.0, True, [0], 60.0, 2.5, 4096.0, None, "auto"),
    ("side: split, rho5 fixed N100", 100, 5.0, False, [0, 1], 45.0, None, None, None, "split"),
    ("side: central, rho5 fixed N100", 100, 5.0, False, [0, 1], 45.0, None, None, None, "central"),
]
if QUICK:
    CASES = [
        ("rho5 fixed N20", 20, 5.0, False, [0, 1, 2], 20.0, 0.5, None, None, "auto"),
        ("rho5 fixed N100", 100, 5.0, False, [0], 30.0, 3.0, None, 1.4, "auto"),
        ("rho5 fixed N64 (quick stand-in for N256)", 64, 5.0, False, [0], 20.0, 20.0, None, 1.5, "auto"),
        ("rho5 optimal N128 (quick stand-in for N1024)", 128, 5.0, True, [0], 30.0, 2.5, 4096.0, None, "auto"),
        ("side: split, rho5 fixed N100", 100, 5.0, False, [0], 30.0, None, None, None, "split"),
        ("side: central, rho5 fixed N100", 100, 5.0, False, [0], 30.0, None, None, None, "central"),
    ]

PARAMS = [(c, s) for c in CASES for s in c[4]]
REC = Recorder("bench_swarm")
TIMED_OUT: set[str] = set()


@pytest.mark.benchmark(group="swarm targets")
@pytest.mark.parametrize("case,seed", PARAMS, ids=[f"{c[0]}|seed{s}" for c, s in PARAMS])
def test_swarm(benchmark, case, seed):
    key, n, rho, assign, seeds, budget, target, mem, jlb, method = case
    solver = "auto" if method == "auto" else f"method:{method}"
    meta = dict(
        case=key,
        n=n,
        rho=rho,
        assign="optimal" if assign else "fixed",
        seed=seed,
        target_s=target,
        target_mb=mem,
        target_jlb=jlb,
        side=target is None,
        method=method,
        n_seeds=len(seeds),
        solver=swarm_backend(n) if method == "auto" else solver,
    )
    if key in TIMED_OUT:
        REC.add(f"{key}|{seed}", dict(certified=False, skipped="an earlier seed timed out"), **meta)
        pytest.skip("an earlier seed of this case timed out")
    spec = dict(instance="protocol", n=n, rho=rho, seed=seed, assign=assign, solver=solver)
    warm("auto", assign)
    rec = benchmark.pedantic(run_case, args=(spec, budget), rounds=1, iterations=1)
    if rec.get("timeout"):
        TIMED_OUT.add(key)
    rec = REC.add(f"{key}|{seed}", rec, **meta)
    benchmark.extra_info.update(
        {
            k: rec.get(k)
            for k in (
                "certified",
                "time",
                "iterations",
                "cost",
                "j_lb",
                "slack",
                "worst_pair",
                "peak_rss_mb",
                "timeout",
            )
        }
    )
