"""Issue 3 scaling: time and peak memory against N, fixed and optimal assignment (pytest-benchmark).

Protocol instances at rho = 5, seed 0, N = 4 ... 1024; each solve is ``frpqp.solve_problem``
with frpqp's defaults (harness solver "auto") in a forked child under a 60 s budget;
peak memory is the child's ``ru_maxrss`` (it includes the interpreter and the imported
modules, ``base_rss_mb``, which the child inherits at fork). Once an assignment times out at
some N, its larger N are not run (recorded as such). The last test profiles the
N = 1024 optimal-assignment case with cProfile (a separate run: the profiler slows it) and
draws benchmarks/scaling.png (log-log time against N, with the fitted exponent).
Records: benchmarks/results/bench_scaling.json.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from harness import HERE, QUICK, Recorder, run_case, warm

NS = [4, 8, 16, 32, 64, 128, 256, 512, 1024]
BUDGET = 60.0  # fixed N = 1024 has its own 150 s case in bench_swarm.py
PROFILE_N = 1024
if QUICK:
    NS, BUDGET, PROFILE_N = [4, 8, 16, 32, 64], 30.0, 64
ASSIGNS = ["fixed", "optimal"]
PLOT = HERE / "scaling.png"

PARAMS = [(a, n) for a in ASSIGNS for n in NS]
REC = Recorder("bench_scaling")
TIMED_OUT: dict[str, int] = {}


@pytest.mark.benchmark(group="scaling")
@pytest.mark.parametrize("assign,n", PARAMS, ids=[f"{a}|N{n}" for a, n in PARAMS])
def test_scaling(benchmark, assign, n):
    from harness import swarm_backend

    meta = dict(kind="case", assign=assign, n=n, solver=swarm_backend(n))
    if assign in TIMED_OUT:
        REC.add(f"{assign}|{n}", dict(certified=False, skipped=f"timed out at N = {TIMED_OUT[assign]}"), **meta)
        pytest.skip(f"{assign} timed out at N = {TIMED_OUT[assign]}")
    spec = dict(instance="protocol", n=n, rho=5.0, seed=0, assign=assign == "optimal", solver="auto")
    warm("auto", assign == "optimal")
    rec = benchmark.pedantic(run_case, args=(spec, BUDGET), rounds=1, iterations=1)
    if rec.get("timeout"):
        TIMED_OUT[assign] = n
    rec = REC.add(f"{assign}|{n}", rec, **meta)
    benchmark.extra_info.update({k: rec.get(k) for k in ("certified", "time", "iterations", "peak_rss_mb")})


def test_profile_largest_optimal():
    spec = dict(
        instance="protocol",
        n=PROFILE_N,
        rho=5.0,
        seed=0,
        assign=True,
        solver="auto",
        profile=True,
        profile_top=30,
    )
    rec = run_case(spec, 5.0 * BUDGET)
    REC.add(f"profile|{PROFILE_N}", rec, kind="profile", assign="optimal", n=PROFILE_N)


def fit_exponent(ns: list[int], ts: list[float], n_min: int = 16) -> float | None:
    """Slope of log t against log N over the certified cases with N >= n_min."""
    pts = [(n, t) for n, t in zip(ns, ts, strict=True) if n >= n_min and t]
    if len(pts) < 2:
        return None
    x, y = np.log([p[0] for p in pts]), np.log([p[1] for p in pts])
    return float(np.polyfit(x, y, 1)[0])


def plot(records: list[dict], path: Path = PLOT) -> dict[str, float | None]:
    """Log-log time and memory against N; returns the fitted exponents (time) per assignment."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    fits: dict[str, float | None] = {}
    for assign, colour in zip(ASSIGNS, ("tab:blue", "tab:orange"), strict=True):
        ok = [r for r in records if r.get("kind") == "case" and r["assign"] == assign and r.get("certified")]
        bad = [r for r in records if r.get("kind") == "case" and r["assign"] == assign and r.get("timeout")]
        ns, ts = [r["n"] for r in ok], [r["time"] for r in ok]
        fit = fit_exponent(ns, ts)
        fits[assign] = fit
        label = f"{assign}" + (f" (fit N^{fit:.2f}, N >= 16)" if fit is not None else "")
        ax.loglog(ns, ts, "o-", color=colour, label=label)
        if bad:
            ax.loglog(
                [r["n"] for r in bad],
                [r["budget"] for r in bad],
                "x",
                color=colour,
                ms=10,
                label=f"{assign}: timeout (at budget)",
            )
        mem = [(r["n"], r["peak_rss_mb"]) for r in ok if r.get("peak_rss_mb")]
        if mem:
            ax2.loglog(*zip(*mem, strict=True), "o-", color=colour, label=f"{assign}: peak RSS")
    for a in (ax, ax2):
        a.set_xticks(NS, [str(n) for n in NS])
        a.minorticks_off()
    ax.set_xlabel("vehicles N")
    ax.set_ylabel("solve time (s)")
    ax.set_title("certified solve time, rho = 5, seed 0")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    ax2.set_xlabel("vehicles N")
    ax2.set_ylabel("peak RSS of the solving process (MB)")
    ax2.set_title("peak memory (includes the interpreter)")
    ax2.grid(True, which="both", alpha=0.3)
    ax2.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return fits


def test_plot():
    if not any(r.get("kind") == "case" for r in REC.records):
        pytest.skip("no scaling cases ran in this session")
    fits = plot(REC.records)
    REC.add("fit", dict(fits=fits, plot=str(PLOT.name)), kind="fit")
