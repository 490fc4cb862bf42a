"""Issue 2 targets: the paper's four reconfigurations, per backend, and the CVXPY peer side by side.

Run through ``make bench`` (benchmarks/run.py), which renders benchmarks/RESULTS.md.
"""

from __future__ import annotations

import importlib.util

import pytest

import frpqp
from frpqp import paper

PROBLEMS = [paper.problem(a, b) for a, b in paper.reconfigurations()]
BACKENDS = [b for b in ("osqp", "clarabel", "daqp") if b in frpqp.available_backends()]
BACKENDS += ["auto"] if "daqp" in BACKENDS else []  # the library's choice: DAQP for QPs this small


def solve_all(backend):
    sols = [frpqp.solve_problem(p, backend=backend) for p in PROBLEMS]
    assert all(s.certificate.holds for s in sols)
    return sols


def record(benchmark, sols):
    benchmark.extra_info["certified"] = all(s.certificate.holds for s in sols)
    benchmark.extra_info["cost"] = sum(s.cost for s in sols)
    benchmark.extra_info["iterations"] = sum(s.iterations for s in sols)
    benchmark.extra_info["min_separation"] = min(s.certificate.min_separation for s in sols)


@pytest.mark.benchmark(group="paper: four reconfigurations, solved and certified")
@pytest.mark.parametrize("backend", BACKENDS)
def test_paper_frpqp(benchmark, backend):
    solve_all(backend)  # warm caches and imports outside the timing
    sols = benchmark.pedantic(solve_all, args=(backend,), rounds=30, iterations=1, warmup_rounds=2)
    record(benchmark, sols)


@pytest.mark.benchmark(group="paper: four reconfigurations, solved and certified")
@pytest.mark.skipif(importlib.util.find_spec("cvxpy") is None, reason="cvxpy (benchmark extra) not installed")
def test_paper_cvxpy_peer(benchmark):
    from peers.cvxpy_scp import CvxpyBackend

    def run():
        return [frpqp.solve_problem(p, backend=CvxpyBackend()) for p in PROBLEMS]

    run()
    sols = benchmark.pedantic(run, rounds=5, iterations=1, warmup_rounds=1)
    record(benchmark, sols)
