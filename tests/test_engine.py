"""The SCP engine (issue 10): symmetric swaps, backend agreement, fallbacks of stalled QPs."""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
import pytest

import frpqp
from frpqp.qp import available_backends, make_backend
from frpqp.qp.base import QPBackend, QPResult
from frpqp.qp.select import BackendFallbackWarning, auto_backend

PERSISTENT = [b for b in ("auto", "daqp", "osqp", "clarabel") if b == "auto" or b in available_backends()]


def _antipodal(n: int, eps: float) -> tuple[np.ndarray, np.ndarray]:
    a = 2 * np.pi * np.arange(n) / n
    r = eps / 0.3 / (2 * np.sin(np.pi / n))
    p = r * np.c_[np.cos(a), np.sin(a)]
    return p, -p


def _costs(solve: Any) -> dict[str, float]:
    out: dict[str, float] = {}
    for b in PERSISTENT:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", BackendFallbackWarning)
            sol = solve(b)
        assert sol.certificate.holds, b
        out[b] = float(sol.cost)
    return out


def test_antipodal_swap_12_certifies_alike_with_every_backend() -> None:
    p, q = _antipodal(12, 0.5)
    costs = _costs(lambda b: frpqp.solve(p, q, T=20.0, eps=0.5, K=6, backend=b))
    best = min(costs.values())
    assert all(c <= 1.01 * best for c in costs.values()), costs


_LINE = 67.65834272742761 * np.arange(8)


def _reversal(backend: str) -> Any:
    q = np.c_[_LINE, np.zeros(8)]
    return frpqp.solve(q, q[::-1], T=1.8347441061199306, eps=26.985430853423182, K=7, backend=backend)


@pytest.mark.parametrize("backend", PERSISTENT)
def test_collinear_reversal_8_every_backend_within_one_percent(backend: str) -> None:
    best = min(float(_reversal(b).cost) for b in ("daqp", "clarabel") if b in available_backends())
    sol = _reversal(backend)
    assert sol.certificate.holds
    assert sol.cost <= 1.01 * best


def test_roundabout_start_gives_few_pairs() -> None:
    """A 30-vehicle antipodal swap starts on the roundabout: only ring neighbours get rows."""
    p, q = _antipodal(30, 0.5)
    sol = frpqp.solve(p, q, T=40.0, eps=0.5, K=6)
    assert sol.certificate.holds
    assert sol.history[0]["pairs"] <= 60  # of 435


class _Stalling(QPBackend):
    """DAQP that stalls (``ok=False``) or raises from its ``fail_at``-th solve on."""

    name = "stalling"
    persistent = True

    def __init__(self, fail_at: int, mode: str) -> None:
        super().__init__()
        self.inner = make_backend("daqp")
        self.calls, self.fail_at, self.mode = 0, fail_at, mode

    def _setup(self) -> None:
        self.inner.setup(self.P, self.q, self.A, self.l, self.u)

    def _update(self, *, q: Any, Ax: Any, l: Any, u: Any, Px: Any) -> None:
        self.inner.update(q=q, Ax=Ax, l=l, u=u, Px=Px)

    def solve(self, x0: Any = None) -> QPResult:
        self.calls += 1
        if self.calls >= self.fail_at:
            if self.mode == "raise":
                raise RuntimeError("stalled")
            return QPResult(x=None, ok=False, status="stalled")
        return self.inner.solve(x0)


@pytest.mark.skipif(
    "daqp" not in available_backends() or "clarabel" not in available_backends(), reason="needs daqp and clarabel"
)
@pytest.mark.parametrize("mode", ["ok_false", "raise"])
def test_a_stalling_backend_hands_over_mid_solve(mode: str) -> None:
    p, q = _antipodal(6, 1.0)
    ref = frpqp.solve(p, q, T=10.0, eps=1.0, K=6, backend="clarabel")
    stalling = _Stalling(2, mode)
    with pytest.warns(BackendFallbackWarning):
        sol = frpqp.solve(
            p,
            q,
            T=10.0,
            eps=1.0,
            K=6,
            backend=(stalling, "clarabel"),  # type: ignore[arg-type]
            method="central",
        )
    assert stalling.calls >= 2
    assert sol.certificate.holds
    assert sol.backend == "clarabel"
    assert sol.cost <= 1.01 * ref.cost


def test_split_vehicle_qp_failure_falls_back(monkeypatch: pytest.MonkeyPatch) -> None:
    """DAQP and Clarabel both failing on a vehicle's QP: the vehicle keeps its iterate, no SolverError."""
    from frpqp.plan import split
    from frpqp.qp.clarabel_ import ClarabelBackend

    calls = {"n": 0}
    daqp = pytest.importorskip("daqp")
    real = daqp.solve

    def flaky(*args: Any) -> Any:
        calls["n"] += 1
        if calls["n"] % 5 == 0:
            return np.zeros(len(args[1])), 0.0, -6, {}  # a stalled active set
        return real(*args)

    def broken(self: ClarabelBackend, x0: Any = None) -> QPResult:
        return QPResult(x=None, ok=False, status="MaxIterations")

    kept: list[int] = []
    real_solve = split.SplitStep.solve

    def spy(self: split.SplitStep, *args: Any) -> Any:
        out = real_solve(self, *args)
        kept.append(self.kept)
        return out

    monkeypatch.setattr(daqp, "solve", flaky)
    monkeypatch.setattr(ClarabelBackend, "solve", broken)
    monkeypatch.setattr(split.SplitStep, "solve", spy)
    p = 2.5 * np.c_[np.arange(12) % 4, np.arange(12) // 4].astype(float)
    q = p[::-1] + 0.3
    try:
        sol = frpqp.solve(p, q, T=10.0, eps=1.0, K=6, method="split")
        assert sol.certificate.holds
    except frpqp.InfeasibleError:  # an honest diagnosis is allowed; a SolverError is not
        pass
    assert kept and kept[-1] > 0


def test_auto_counts_limit_rows() -> None:
    """A small QP with many limit rows stays with DAQP (measured 0.23 s against OSQP's 3.1 s)."""
    if "daqp" not in available_backends():
        pytest.skip("needs daqp")
    assert auto_backend((18000, 87), 18000 * 6) == "daqp"
    assert auto_backend((4000, 2000), 4000 * 40) == "clarabel"


def test_tiny_problems_are_solved_in_natural_units():
    """Corpus extremes-10 (eps 2 cm, T 10 min, J ~ 1e-13): DAQP's absolute tolerances once left its
    iterates breaking the rows (infeasible after 100 iterations) where Clarabel certified; in units of
    eps and of the cost of a step of eps every backend certifies, at one cost."""
    p = [[0.0, 0.0], [0.024234263852648714, 0.0]]
    kw = dict(T=610.8517291079022, eps=0.019498365336110962, K=11)
    costs = {b: frpqp.solve(p, p[::-1], backend=b, **kw) for b in PERSISTENT}
    assert all(s.certificate.holds for s in costs.values())
    best = min(s.cost for s in costs.values())
    assert all(s.cost <= 1.01 * best for s in costs.values()), {b: s.cost for b, s in costs.items()}


def test_auto_takes_exact_cones_for_limits():
    a = 2 * np.pi * np.arange(3) / 3
    p = 15.0 * np.c_[np.cos(a), np.sin(a)]
    sol = frpqp.solve(p, -p, T=40.0, eps=8.0, K=6, v_max=2.0, a_max=0.4)
    assert sol.certificate.holds and sol.backend == "clarabel"
