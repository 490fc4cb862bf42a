"""Benchmarks of the hybrid layer (pytest-benchmark).

Run: .venv/bin/python -m pytest benchmarks/bench_hybrid.py --benchmark-only -s

- simulator: 1,000 vehicles x 3,000 steps of the exact-ZOH PD loop (target <= 1 s), and the
  same closed loop integrated per vehicle with scipy.integrate.solve_ivp; that peer is timed
  on a subset of vehicles and extrapolated linearly to 1,000 (target ratio >= 100);
- library of the paper's four formations, 12 ordered pairs (target <= 50 ms total), inline
  and through a process pool.
"""

import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from frpqp import paper
from frpqp.hybrid.formations import grid, sphere
from frpqp.hybrid.library import build_library
from frpqp.hybrid.tracking import track
from frpqp.paper.run import paper_library
from frpqp.poly import derivative, polyval

N, STEPS, DT = 1000, 3000, 0.01
OMEGA, ETA = 10 * np.pi, 0.7
PEER_SUBSET = 5


def _references():
    """Rest-to-rest quintic references of 1,000 vehicles, grid -> sphere, over the 30 s run."""
    p0 = grid(N, 3.0, dimension=3).offsets
    p1 = sphere(N, 3.0).offsets
    T = STEPS * DT
    d = p1 - p0
    pos = np.zeros((N, 3, 6))
    pos[..., 0], pos[..., 3], pos[..., 4], pos[..., 5] = p0, 10 * d / T**3, -15 * d / T**4, 6 * d / T**5
    return pos, derivative(pos), derivative(derivative(pos))


POS, VEL, ACC = _references()


def reference(t):
    return polyval(POS, t)[None], polyval(VEL, t)[None], polyval(ACC, t)[None]


def simulate_vectorised():
    return track(reference, POS[None, :, :, 0], dt=DT, steps=STEPS, omega_n=OMEGA, eta=ETA, record=False)


def simulate_solve_ivp(vehicles):
    """The same closed loop, one vehicle at a time, with an adaptive Runge-Kutta integrator."""
    t_eval = np.arange(STEPS + 1) * DT
    out = []
    for i in vehicles:
        pos, vel, acc = POS[i], VEL[i], ACC[i]

        def rhs(t, x, pos=pos, vel=vel, acc=acc):
            p, v = x[:3], x[3:]
            a = polyval(acc, t) - 2 * ETA * OMEGA * (v - polyval(vel, t)) - OMEGA**2 * (p - polyval(pos, t))
            return np.concatenate([v, a])

        sol = solve_ivp(
            rhs, (0, t_eval[-1]), np.concatenate([pos[:, 0], np.zeros(3)]), t_eval=t_eval, rtol=1e-6, atol=1e-9
        )
        out.append(sol.y[:3, -1])
    return np.array(out)


def test_simulator_1000_vehicles_3000_steps(benchmark):
    res = benchmark.pedantic(simulate_vectorised, rounds=3, iterations=1)
    err = np.linalg.norm(res.p[0] - polyval(POS, STEPS * DT), axis=-1).max()
    assert err < 1e-5
    t_vec = benchmark.stats.stats.min
    start = time.perf_counter()
    peer_final = simulate_solve_ivp(range(PEER_SUBSET))
    t_peer = (time.perf_counter() - start) * N / PEER_SUBSET  # extrapolated linearly to N vehicles
    np.testing.assert_allclose(peer_final, res.p[0, :PEER_SUBSET], atol=1e-5)
    benchmark.extra_info.update(vehicle_steps=N * STEPS, solve_ivp_s=t_peer, ratio=t_peer / t_vec)
    print(
        f"\nsimulator {N} x {STEPS}: {t_vec:.3f} s (best of 3); solve_ivp per vehicle, {PEER_SUBSET} "
        f"vehicles timed, extrapolated to {N}: {t_peer:.1f} s; ratio {t_peer / t_vec:.0f}x"
    )


KW = dict(T=paper.T, eps=paper.eps, K=paper.K, center=paper.center, regions=[paper.region])


@pytest.mark.parametrize("backend, mirror", [("auto", True), ("osqp", True), ("auto", False), ("osqp", False)])
def test_library_12_pairs_inline(benchmark, backend, mirror):
    lib = benchmark.pedantic(
        lambda: paper_library(pairs=_all_pairs(), backend=backend, mirror=mirror),
        rounds=7,
        iterations=1,
        warmup_rounds=1,
    )
    benchmark.extra_info.update(
        backend=backend,
        mirror=mirror,
        edges=len(lib.entries),
        failures=len(lib.failures),
        mirrored=sum("time reversal" in r.solver_status for r in lib.entries.values()),
        failed_pairs=["->".join(p) for p in lib.failures],
        edge_ms={"->".join(p): r.solve_time * 1e3 for p, r in lib.entries.items()},
    )
    print(
        f"\nlibrary, 12 pairs inline ({backend}, mirror {mirror}): {benchmark.stats.stats.min * 1e3:.0f} ms; "
        f"{len(lib.entries)} certified, {len(lib.failures)} without a certified solution "
        f"({', '.join('->'.join(p) for p in lib.failures)}); per-edge solve times (ms): "
        + ", ".join(f"{'->'.join(p)} {r.solve_time * 1e3:.0f}" for p, r in lib.entries.items())
    )


def _all_pairs():
    names = list(paper.formations)
    return [(a, b) for a in names for b in names if a != b]


@pytest.mark.parametrize("workers", [2])
def test_library_12_pairs_process_pool(benchmark, workers):

    with ProcessPoolExecutor(max_workers=workers) as pool:
        pool.submit(int).result()  # start the workers outside the timing
        lib = benchmark.pedantic(
            lambda: build_library(paper.formation_set(), executor=pool, **KW), rounds=7, iterations=1, warmup_rounds=1
        )
    best = benchmark.stats.stats.min * 1e3
    print(f"\nlibrary, 12 pairs, process pool of {workers} (warm): {best:.0f} ms; {len(lib.entries)} certified")
