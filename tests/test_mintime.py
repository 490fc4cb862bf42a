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


@pytest.mark.parametrize(
    "limits, match",
    [
        ({"v_max": 0}, r"^v_max: must be positive and finite, got 0$"),
        ({"a_max": 0}, r"^a_max: must be positive and finite, got 0$"),
        ({"a_max": -1}, r"^a_max: must be positive and finite, got -1$"),
        ({"v_max": -1}, r"^v_max: must be positive and finite, got -1$"),
        ({"v_max": float("inf")}, r"^v_max: must be positive and finite, got inf$"),
        ({"a_max": float("inf")}, r"^a_max: must be positive and finite, got inf$"),
        ({"a_max": float("nan")}, r"^a_max: must be positive and finite, got nan$"),
        ({"v_max": float("nan")}, r"^v_max: must be positive and finite, got nan$"),
        ({"v_max": "2"}, r"^v_max: expected a number, got '2' \(a string\)$"),
    ],
)
def test_min_time_limits_are_named(limits, match):
    """Zero, negative, infinite, NaN and non-number limits: an InputError naming the limit (issue 15, item 5)."""
    with pytest.raises(frpqp.InputError, match=match):
        frpqp.solve_min_time(P, -P, eps=8.0, **limits)


START = np.array([[0.0, 0.0], [30.0, 0.0], [15.0, 20.0]])
GOAL = START[[1, 2, 0]]


def _moving(v0=None, vT=None, a0=None):
    z = np.zeros_like(START)
    return (
        frpqp.Configuration(START, z if v0 is None else v0, z if a0 is None else a0),
        frpqp.Configuration(GOAL, z if vT is None else vT),
    )


def _row(i, v):
    out = np.zeros_like(START)
    out[i] = v
    return out


@pytest.mark.parametrize(
    "ends, limits",
    [
        (_moving(v0=_row(0, (1.0, 0.0))), {"v_max": 2.0}),
        (_moving(v0=_row(0, (1.0, 0.0))), {"a_max": 0.5}),
        (_moving(vT=_row(1, (0.0, -0.5))), {"v_max": 2.0, "a_max": 0.5}),
        (_moving(v0=_row(0, (1.0, 0.0)), vT=_row(2, (0.5, 0.5))), {"v_max": 2.0}),
        (_moving(a0=_row(0, (0.1, 0.0))), {"a_max": 0.5}),
    ],
    ids=["v0-vmax", "v0-amax-alone", "vT-both", "v0-vT", "a0-amax"],
)
def test_min_time_with_boundary_states_not_at_rest(ends, limits):
    """Non-rest boundary states certify (as solve does at a long T), within the limits, and a shorter T fails."""
    start, goal = ends
    at_30 = frpqp.solve(start, goal, T=30.0, eps=10.0, **limits)
    assert at_30.certificate.holds
    sol = frpqp.solve_min_time(start, goal, 10.0, rtol=0.02, **limits)
    c = sol.certificate
    assert c.holds and sol.T <= 30.0 * (1 + 1e-12)
    np.testing.assert_allclose(sol.velocity(0.0), start.v, atol=1e-9)
    np.testing.assert_allclose(sol.velocity(sol.T), goal.v, atol=1e-9)
    for name, value in (("v_max", c.max_speed), ("a_max", c.max_accel)):
        if name in limits:
            assert value <= limits[name] * (1 + 1e-12)
    with pytest.raises(frpqp.InfeasibleError):  # the bracket's lower end: 10 % shorter does not certify
        frpqp.solve(start, goal, T=0.9 * sol.T, eps=10.0, **limits)


def test_min_time_refuses_a_boundary_speed_beyond_the_limit():
    start, goal = _moving(v0=_row(0, (3.0, 0.0)))
    with pytest.raises(frpqp.InputError, match=r"^initial: v\[0\] has norm 3, beyond v_max = 2"):
        frpqp.solve_min_time(start, goal, 10.0, v_max=2.0)


def test_cli_min_time_with_a_moving_start(tmp_path, capsys):
    from frpqp.cli import main
    from frpqp.io import dump_problem, load_solution

    start, goal = _moving(v0=_row(0, (1.0, 0.0)))
    doc = dump_problem(frpqp.Problem(start, goal, T=30.0, eps=10.0, v_max=2.0), tmp_path / "p.json")
    assert main(["--no-progress", "solve", str(doc), "-o", str(tmp_path / "s.json"), "--min-time"]) == 0
    sol = load_solution(tmp_path / "s.json")
    assert sol.certificate.holds and sol.T < 30.0
