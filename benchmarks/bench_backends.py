"""Issue 3: QP backends and peers side by side on the same FRP problems (pytest-benchmark).

Instances: the paper's four reconfigurations (solved in sequence, one case), and protocol
instances (rho = 5, seed 0) at N = 16 and 64 with fixed assignment and N = 256 with optimal
assignment (fixed assignment at N = 256 took 416 s with Clarabel when this suite was written,
beyond any per-case budget here; see RESULTS.md).

Solvers: frpqp's persistent backends (osqp, clarabel, daqp), persistent PIQP and ProxQP
(benchmarks/peers/persistent_qp.py), every solver qpsolvers has installed through frpqp's
generic path, and the peers: the same SCP with CVXPY-modelled QPs, and the non-convex problem
in CasADi + IPOPT. Each QP backend runs the central SCP (``method="central"``) with exactly
that backend (no fallbacks).

Each case runs in a forked child under a wall-clock budget (harness.run_case); a timeout is a
failure, and a solver that timed out on an instance is not run on the larger ones. The file
stops starting cases after FILE_BUDGET seconds (recorded as not run). A generic
``qpsolvers:<name>`` case is not run (recorded as a timeout at the budget, "not run") on an
instance where the persistent backend or peer of the same solver (``<name>``, ``peer:<name>``)
timed out: the generic path is that solver with the problem rebuilt each QP, so no faster (on
N = 64 this saves two 40 s timeouts, daqp and proxqp). Records go to
benchmarks/results/bench_backends.json; run.py renders them.
"""

from __future__ import annotations

import importlib.util

import pytest
from harness import QUICK, Recorder

from frpqp.qp import available_backends

FILE_BUDGET = 150.0 if QUICK else 8 * 60.0  # the last full run needed about 6.5 min

INSTANCES = [
    # key, spec, per-case budget (s), rounds
    ("paper", dict(instance="paper"), 60.0, 5),
    ("N16 fixed", dict(instance="protocol", n=16, rho=5, seed=0, assign=False), 30.0, 3),
    ("N64 fixed", dict(instance="protocol", n=64, rho=5, seed=0, assign=False), 40.0, 1),
    ("N256 optimal", dict(instance="protocol", n=256, rho=5, seed=0, assign=True), 40.0, 1),
]
if QUICK:
    INSTANCES = [
        ("paper", dict(instance="paper"), 30.0, 2),
        ("N16 fixed", dict(instance="protocol", n=16, rho=5, seed=0, assign=False), 10.0, 1),
    ]


def _solvers() -> list[str]:
    names = [b for b in available_backends() if ":" not in b]  # persistent ones
    for mod, name in (("piqp", "peer:piqp"), ("proxsuite", "peer:proxqp")):
        if importlib.util.find_spec(mod) is not None:
            names.append(name)
    names += [b for b in available_backends() if b.startswith("qpsolvers:")]
    if importlib.util.find_spec("cvxpy") is not None:
        names.append("peer:cvxpy")
    if importlib.util.find_spec("casadi") is not None:
        names.append("peer:casadi")
    return names


SOLVERS = _solvers()
CASES = [(inst, solver) for inst in INSTANCES for solver in SOLVERS]
REC = Recorder("bench_backends")
TIMED_OUT: dict[str, str] = {}


@pytest.mark.benchmark(group="backends")
@pytest.mark.parametrize("inst,solver", CASES, ids=[f"{i[0]}|{s}" for i, s in CASES])
def test_backend(benchmark, inst, solver):
    from harness import run_case, warm

    key, spec, budget, rounds = inst
    meta = dict(instance=key, solver=solver, budget=budget)
    if solver in TIMED_OUT:
        REC.add(f"{key}|{solver}", dict(certified=False, skipped=f"timed out on {TIMED_OUT[solver]}"), **meta)
        pytest.skip(f"{solver} timed out on {TIMED_OUT[solver]}")
    if REC.elapsed() > FILE_BUDGET:
        REC.add(f"{key}|{solver}", dict(certified=False, skipped="file budget spent"), **meta)
        pytest.skip("file budget spent")
    if solver.startswith("qpsolvers:"):
        base = solver.split(":", 1)[1]
        same = [s for s in (base, f"peer:{base}") if TIMED_OUT.get(s) == key]
        if same:
            why = f"not run: {same[0]} timed out on {key} (the generic path is the same solver, rebuilt each QP)"
            REC.add(f"{key}|{solver}", dict(certified=False, timeout=True, skipped=why), **meta)
            TIMED_OUT[solver] = key
            pytest.skip(why)
    full = dict(spec, solver=solver, rounds=rounds)
    warm(solver, bool(spec.get("assign", False)))
    rec = benchmark.pedantic(run_case, args=(full, budget), rounds=1, iterations=1)
    if rec.get("timeout"):
        TIMED_OUT[solver] = key
    rec = REC.add(f"{key}|{solver}", rec, **meta)
    benchmark.extra_info.update(
        {k: rec.get(k) for k in ("certified", "time", "iterations", "cost", "error", "min_separation", "timeout")}
    )
