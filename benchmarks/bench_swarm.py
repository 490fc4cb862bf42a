"""Issue 3 targets: the swarm protocol cases (pytest-benchmark), one record per (case, seed).

| case | target |
|---|---|
| rho = 5, fixed, N = 20, 20 seeds | 100 % certified; median <= 0.5 s |
| rho = 5, fixed, N = 100 (5 seeds) | 100 % certified; median <= 3 s |
| rho = 1, fixed, N = 256 | certified; <= 60 s |
| rho = 5, optimal, N = 1024 | certified; <= 60 s; peak memory <= 4 GB |

Each solve is ``frpqp.solve_problem(problem, backend=swarm_backend(N), assign=...)`` with frpqp's
defaults otherwise, in a forked child under a wall-clock budget (a timeout is a failure). A
case whose first seed times out does not run its other seeds. A record keeps certified, time,
iterations, cost, peak RSS, and for an uncertified answer the certificate's worst pair and
the slack left (eps - min separation). Records: benchmarks/results/bench_swarm.json.
"""

from __future__ import annotations

import pytest
from harness import QUICK, Recorder, run_case, swarm_backend, warm

CASES = [
    # key, n, rho, assign, seeds, budget per seed (s), target (s), memory target (MB)
    ("rho5 fixed N20", 20, 5.0, False, list(range(20)), 30.0, 0.5, None),
    ("rho5 fixed N100", 100, 5.0, False, list(range(5)), 60.0, 3.0, None),
    ("rho1 fixed N256", 256, 1.0, False, [0], 180.0, 60.0, None),
    ("rho5 optimal N1024", 1024, 5.0, True, [0], 180.0, 60.0, 4096.0),
]
if QUICK:
    CASES = [
        ("rho5 fixed N20", 20, 5.0, False, [0, 1, 2], 20.0, 0.5, None),
        ("rho5 fixed N100", 100, 5.0, False, [0], 20.0, 3.0, None),
        ("rho1 fixed N64 (quick stand-in for N256)", 64, 1.0, False, [0], 20.0, 60.0, None),
        ("rho5 optimal N128 (quick stand-in for N1024)", 128, 5.0, True, [0], 30.0, 60.0, 4096.0),
    ]

PARAMS = [(c, s) for c in CASES for s in c[4]]
REC = Recorder("bench_swarm")
TIMED_OUT: set[str] = set()


@pytest.mark.benchmark(group="swarm targets")
@pytest.mark.parametrize("case,seed", PARAMS, ids=[f"{c[0]}|seed{s}" for c, s in PARAMS])
def test_swarm(benchmark, case, seed):
    key, n, rho, assign, seeds, budget, target, mem = case
    backend = swarm_backend(n)
    meta = dict(
        case=key,
        n=n,
        rho=rho,
        assign="optimal" if assign else "fixed",
        seed=seed,
        target_s=target,
        target_mb=mem,
        n_seeds=len(seeds),
        solver=backend,
    )
    if key in TIMED_OUT:
        REC.add(f"{key}|{seed}", dict(certified=False, skipped="an earlier seed timed out"), **meta)
        pytest.skip("an earlier seed of this case timed out")
    spec = dict(instance="protocol", n=n, rho=rho, seed=seed, assign=assign, solver="auto")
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
                "slack",
                "worst_pair",
                "peak_rss_mb",
                "timeout",
            )
        }
    )
