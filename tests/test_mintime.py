import numpy as np
import pytest

import frpqp

A = 2 * np.pi * np.arange(3) / 3
P = 15.0 * np.c_[np.cos(A), np.sin(A)]
KW = dict(eps=8.0, K=6)
LIMITS = dict(v_max=2.0, a_max=0.4)


def _feasible(T):
    try:
        return frpqp.solve(P, -P, T=T, **KW, **LIMITS).certificate.holds
    except frpqp.InfeasibleError:
        return False


def test_min_time_matches_a_bisection_and_beats_time_scaling():
    sol = frpqp.solve_min_time(P, -P, rtol=0.01, **KW, **LIMITS)
    c = sol.certificate
    assert c.holds and c.max_speed <= LIMITS["v_max"] * (1 + 1e-12) and c.max_accel <= LIMITS["a_max"] * (1 + 1e-12)
    assert c.min_separation >= KW["eps"] * (1 - 1e-12)
    # never longer than the time-scaled answer of the same problem
    free = frpqp.solve(P, -P, T=60.0, **KW)
    assert sol.T <= 60.0 / frpqp.time_scale(free, **LIMITS) * (1 + 1e-12)
    # the test's own bisection, over the same solver
    lo, hi = 0.5 * sol.T, 2.0 * sol.T
    assert _feasible(hi) and not _feasible(lo)
    while hi - lo > 0.005 * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if _feasible(mid) else (mid, hi)
    assert sol.T == pytest.approx(hi, rel=0.02)


def test_min_time_needs_a_limit_and_no_T():
    with pytest.raises(frpqp.InputError, match="v_max, a_max"):
        frpqp.solve_min_time(P, -P, eps=8.0)
    with pytest.raises(frpqp.InputError, match="T:"):
        frpqp.solve_min_time(P, -P, eps=8.0, v_max=1.0, T=30)
    with pytest.raises(frpqp.InputError, match="rtol"):
        frpqp.solve_min_time(P, -P, eps=8.0, v_max=1.0, rtol=2.0)
    with pytest.raises(frpqp.InputError, match="no vehicle moves"):
        frpqp.solve_min_time(P, P, eps=8.0, v_max=1.0)


def test_cli_min_time(tmp_path, capsys):
    from frpqp.cli import main
    from frpqp.io import dump_problem, load_solution

    doc = dump_problem(frpqp.Problem(P, -P, T=60.0, **KW, **LIMITS), tmp_path / "p.json")
    assert main(["--no-progress", "solve", str(doc), "-o", str(tmp_path / "s.json"), "--min-time"]) == 0
    sol = load_solution(tmp_path / "s.json")
    assert sol.certificate.holds and sol.T < 60.0 and "minimum time" in capsys.readouterr().err


def test_cli_min_time_needs_limits_in_the_document(tmp_path, capsys):
    from frpqp.cli import main
    from frpqp.io import dump_problem

    doc = dump_problem(frpqp.Problem(P, -P, T=60.0, **KW), tmp_path / "p.json")
    assert main(["--no-progress", "solve", str(doc), "--min-time"]) == 2
    assert "--min-time: the problem document needs v_max or a_max" in capsys.readouterr().err


def test_make_demo_installs_no_development_toolchain():
    """make demo needs the package and matplotlib; the test toolchain is make test's."""
    from pathlib import Path

    make = (Path(__file__).resolve().parent.parent / "Makefile").read_text()
    demo_stamp = make[make.index("$(DEMO): pyproject.toml") :].split("\n\n")[0]
    assert '-e ".[plot]"' in demo_stamp and "dev" not in demo_stamp
    assert "demo: $(DEMO)" in make
