"""benchmarks/bench_corpus.py: long-lived workers give the answers fresh forks give, and a killed one is replaced.

The corpus harness solves in long-lived forked workers by default (``--fresh``: one fork per
solve). Both modes must record the same statuses, costs and iterations on the same instances,
and a worker killed at its time limit must not take the rest of the run with it.
"""

from __future__ import annotations

from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


@pytest.fixture
def bench(monkeypatch):
    monkeypatch.syspath_prepend(str(BENCH))
    import bench_corpus
    import corpus

    return bench_corpus, corpus


def _answers(data):
    return sorted((r["name"], r["status"], r.get("cost"), r.get("iterations")) for r in data["records"])


def test_long_lived_workers_agree_with_fresh_forks(bench):
    bench_corpus, corpus = bench
    insts = [corpus.get(n) for n in ("antipodal2d-02", "collinear-01", "oned-12", "limits-00")]
    fresh = bench_corpus.run_corpus(insts, ["auto"], path=None, progress=False, fresh=True)
    kept = bench_corpus.run_corpus(insts, ["auto"], path=None, progress=False)
    assert fresh["meta"]["worker_mode"] == "fresh" and kept["meta"]["worker_mode"] == "long-lived"
    assert _answers(kept) == _answers(fresh)
    status = {r["name"]: (r["status"], "dense" in r) for r in kept["records"]}
    assert status == {
        "antipodal2d-02": ("certified", True),
        "collinear-01": ("certified", True),
        "oned-12": ("infeasible", False),  # every backend proves it infeasible: no dense check follows
        "limits-00": ("certified", True),
    }


def test_a_killed_worker_is_replaced(bench):
    bench_corpus, corpus = bench
    insts = [corpus.get(n) for n in ("antipodal2d-02", "collinear-01", "limits-00")]
    data = bench_corpus.run_corpus(insts, ["auto"], workers=1, limit=1e-4, path=None, progress=False)
    assert [r["status"] for r in data["records"]] == ["timeout"] * 3
    data = bench_corpus.run_corpus(insts, ["auto"], workers=1, path=None, progress=False)
    assert [r["status"] for r in data["records"]] == ["certified"] * 3
