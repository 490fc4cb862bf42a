"""frpqp.solve: the public contract, the paper's reconfigurations on every backend, SCP properties."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad

import frpqp
from frpqp import paper
from frpqp.plan.scp import SCPOptions, run_scp


@pytest.mark.parametrize("backend", frpqp.available_backends())
def test_paper_reconfigurations_certified_on_every_backend(backend):
    for a, b in paper.reconfigurations():
        sol = frpqp.solve_problem(paper.problem(a, b), backend=backend)
        cert = sol.certificate
        assert cert.holds, (a, b, cert.describe())
        assert cert.min_separation >= paper.eps
        assert cert.region_violation <= 0.0  # UAV1 stays in its safety rectangle for all t
        t = np.linspace(0, paper.T, 3001)
        p0 = sol.position(t)[:, 0]
        assert np.all(p0 >= paper.region.lower - 1e-9) and np.all(p0 <= paper.region.upper + 1e-9)


def test_backends_agree_on_cost(paper_solutions):
    for (a, b), ref in paper_solutions.items():
        other = frpqp.solve_problem(paper.problem(a, b), backend="clarabel")
        assert other.cost == pytest.approx(ref.cost, rel=1e-4)


def test_solution_contract(paper_solutions):
    sol = paper_solutions[("line", "diamond")]
    N, D, K = 4, 2, paper.K
    assert sol.accel_coeffs.shape == (N, D, K + 1)
    assert sol.pos_coeffs.shape == (N, D, K + 3)
    assert sol.position(3.0).shape == (N, D)
    assert sol.position(np.linspace(0, 30, 7)).shape == (7, N, D)
    assert sol.velocity(0.0).shape == sol.acceleration(30.0).shape == (N, D)
    t = np.linspace(0, 30, 11)
    mono = np.einsum("ndk,mk->mnd", sol.pos_coeffs, t[:, None] ** np.arange(K + 3))
    np.testing.assert_allclose(mono, sol.position(t), atol=1e-7)
    amono = np.einsum("ndk,mk->mnd", sol.accel_coeffs, t[:, None] ** np.arange(K + 1))
    np.testing.assert_allclose(amono, sol.acceleration(t), atol=1e-10)
    assert sol.iterations == len(sol.history) >= 1
    assert sol.status == "converged"
    assert sol.solve_time > 0
    assert {"cost", "violation"} <= set(sol.history[0])
    np.testing.assert_allclose(sol.position(0.0), paper.center + paper.formations["line"], atol=1e-9)
    np.testing.assert_allclose(sol.position(30.0), paper.center + paper.formations["diamond"], atol=1e-8)
    np.testing.assert_allclose(sol.velocity(30.0), 0, atol=1e-10)
    np.testing.assert_allclose(sol.acceleration(0.0), 0, atol=1e-10)


def test_cost_is_eq7_by_quadrature(paper_solutions):
    """J = sum_i (1/T) int a_i^T a_i dt, integrated numerically from the paper's coefficients."""
    sol = paper_solutions[("wedge", "rectangle")]
    T = sol.T
    total = 0.0
    for i in range(sol.n_vehicles):
        for d in range(sol.dim):
            c = sol.accel_coeffs[i, d]
            total += quad(lambda t, c=c: np.polynomial.polynomial.polyval(t, c) ** 2, 0, T)[0] / T
    assert sol.cost == pytest.approx(total, rel=1e-9)


def test_cost_never_rises_once_feasible(monkeypatch):
    """Once an iterate is feasible for the QP's rows, the next QP does not raise the cost.

    The rows ask eps (1 + margin) and regions shrunk by the same margin, so "feasible"
    here means the certified minimum separation and region excess clear that margin.
    """
    from frpqp.options import SolverOptions
    from frpqp.plan.rows import MARGIN as _MARGIN

    # A negative tol never counts an iterate settled: all max_iter QPs run, so that many
    # feasible iterates are followed by another QP. SolverOptions refuses tol outside (0, 1):
    # the test runs past that check, on purpose.
    monkeypatch.setattr(SolverOptions, "__post_init__", lambda self: None)
    compared = 0
    for a, b in paper.reconfigurations():
        seen: list[tuple[float, bool]] = []

        def record(it, traj, seen=seen):
            cert = frpqp.certify(traj)
            box = traj.problem.regions[0]
            inside = cert.region_violation <= -_MARGIN * float(np.min(box.upper - box.lower))
            seen.append((traj.cost, cert.min_separation >= paper.eps * (1 + _MARGIN) and inside))

        run_scp(paper.problem(a, b), SCPOptions(tol=-1.0, max_iter=8, callback=record))
        for (before, feasible), (after, _) in zip(seen, seen[1:], strict=False):
            if feasible:  # the previous iterate lies in the next QP's feasible set
                assert after <= before * (1 + 1e-9)
                compared += 1
    assert compared >= 1  # the property was exercised, not vacuous


def test_head_on_swap_breaks_the_tie_deterministically():
    """Exactly symmetric swaps (n = 0/0 at the crossing) are solved, and the same way every time."""
    start = np.array([[0.0, 0.0], [30.0, 0.0]])
    sols = [frpqp.solve(start, start[::-1], T=20, eps=5) for _ in range(2)]
    for sol in sols:
        assert sol.certificate.holds and sol.certificate.min_separation >= 5
    np.testing.assert_array_equal(sols[0].accel_coeffs, sols[1].accel_coeffs)
    # Four-way swap through the center in 3-D.
    square = np.array([[10.0, 0, 0], [0, 10, 0], [-10, 0, 0], [0, -10, 0]])
    sol = frpqp.solve(square, -square, T=20, eps=4, K=5)
    assert sol.certificate.holds


def test_velocity_and_acceleration_limits_hold_in_continuous_time():
    start = np.array([[0.0, 0.0], [20.0, 0.0], [10.0, 15.0]])
    goal = start[[1, 2, 0]]
    sol = frpqp.solve(start, goal, T=30, eps=6, K=6, v_max=1.4, a_max=0.3)
    cert = sol.certificate
    assert cert.holds and cert.max_speed <= 1.4 and cert.max_accel <= 0.3
    t = np.linspace(0, 30, 6001)
    assert np.linalg.norm(sol.velocity(t), axis=-1).max() <= 1.4 + 1e-9
    assert np.linalg.norm(sol.acceleration(t), axis=-1).max() <= 0.3 + 1e-9


def test_weights_change_who_moves():
    start = np.array([[0.0, 0.0], [20.0, 0.0]])
    heavy = frpqp.solve(start, start[::-1], T=20, eps=8, W=[100.0, 1.0])
    t = np.linspace(0, 20, 401)
    lateral = np.abs(heavy.position(t)[:, :, 1]).max(axis=0)
    assert lateral[0] < lateral[1]  # the expensive vehicle deviates less


def test_configuration_with_velocities():
    init = frpqp.Configuration([[0.0, 0.0], [10.0, 0.0]], v=[[1.0, 0.0], [0.0, 0.5]])
    fin = frpqp.Configuration([[30.0, 5.0], [40.0, 10.0]], a=[[0.01, 0.0], [0.0, 0.0]])
    sol = frpqp.solve(init, fin, T=25, eps=3)
    np.testing.assert_allclose(sol.velocity(0.0), init.v, atol=1e-10)
    np.testing.assert_allclose(sol.acceleration(25.0), fin.a, atol=1e-9)
    assert sol.certificate.boundary_error <= 1e-8


def test_deterministic_to_1e12():
    a = frpqp.solve_problem(paper.problem("rectangle", "line"))
    b = frpqp.solve_problem(paper.problem("rectangle", "line"))
    np.testing.assert_allclose(a.accel_coeffs, b.accel_coeffs, rtol=0, atol=1e-12)


def test_infeasible_names_pair_time_and_violation():
    # On a line (D = 1) two vehicles cannot pass each other.
    with pytest.raises(frpqp.InfeasibleError, match=r"vehicles 0 and 1 .* short of eps") as info:
        frpqp.solve([[0.0], [10.0]], [[10.0], [0.0]], T=10, eps=2, max_iter=30)
    err = info.value
    assert err.pair == (0, 1) and 0 < err.time < 10 and err.violation > 0
    assert err.kind == "separation"


def test_second_order_cones_where_the_backend_has_them():
    """Clarabel takes ||v|| <= v_max, ||a|| <= a_max as exact cones; others the inner polytope."""
    start = np.array([[0.0, 0, 0], [10, 0, 0], [0, 10, 0]])
    goal = start[[1, 2, 0]] + [0, 0, 3]
    cone = frpqp.solve(start, goal, T=20, eps=4, K=5, a_max=0.3, v_max=1.08, backend="clarabel")
    poly = frpqp.solve(start, goal, T=20, eps=4, K=5, a_max=0.3, v_max=1.08, backend="daqp")
    for sol in (cone, poly):
        assert sol.certificate.holds and sol.certificate.max_speed <= 1.08
    from frpqp.plan.rows import MARGIN

    assert cone.certificate.max_speed == pytest.approx(1.08 * (1 - MARGIN), rel=1e-6)  # the cone (less the margin)
    assert poly.certificate.max_speed < 1.08 * 0.99  # the inner polytope stops short of it
    assert cone.cost < poly.cost
    # A bound only the exact cone can meet: the 3-D polytope (48 directions) is 8 % inside the ball.
    tight = frpqp.solve(start, goal, T=20, eps=4, K=5, a_max=0.215, v_max=1.2, backend="clarabel")
    assert tight.certificate.holds and tight.certificate.max_accel <= 0.215
    with pytest.raises(frpqp.InfeasibleError, match="cannot all hold"):
        frpqp.solve(start, goal, T=20, eps=4, K=5, a_max=0.215, v_max=1.2, backend="daqp")


def test_auto_backend_is_daqp_for_formations_and_clarabel_beyond():
    from frpqp.qp.select import auto_backend as _auto_backend

    sol = frpqp.solve_problem(paper.problem("line", "wedge"), backend="auto")
    assert sol.backend == "daqp" and sol.certificate.holds
    assert _auto_backend((2000, 300), 2000 * 25) == "daqp"
    assert _auto_backend((2000, 320), 2000 * 25) == "clarabel"  # beyond the dense size: sparse interior point
    assert _auto_backend((900, 440), 900 * 43) == "daqp"  # rows of 3-D swaps at K = 10 couple 43 coefficients
    assert _auto_backend((20000, 250), 20000 * 25) == "clarabel"  # A would not stay dense


def test_daqp_too_large_to_stay_dense_falls_back(monkeypatch):
    from frpqp.qp.daqp_ import DAQPBackend
    from frpqp.qp.select import BackendFallbackWarning

    monkeypatch.setattr(DAQPBackend, "max_dense", 10)
    with pytest.warns(BackendFallbackWarning, match="daqp"):
        sol = frpqp.solve_problem(paper.problem("line", "wedge"), backend="daqp")
    assert sol.backend != "daqp" and sol.certificate.holds


@pytest.mark.parametrize("K, T", [(4, 30.0), (12, 1.0)])
def test_monomial_form_states_its_boundary_error(K, T):
    """The monomial coefficients lose accuracy at high K; the solution says by how much, the evaluator does not."""
    a = 2 * np.pi * np.arange(4) / 4
    p = 3.0 * np.c_[np.cos(a), np.sin(a)]
    sol = frpqp.solve(p, -p, T=T, eps=1.0, K=K)
    P = np.polynomial.polynomial
    got = P.polyval(T, np.moveaxis(sol.accel_coeffs, -1, 0))  # independent of frpqp's Horner
    want = sol.problem.final.a
    assert np.max(np.abs(got - want)) / (1 + np.max(np.abs(want))) <= sol.monomial_error * (1 + 1e-9)
    assert np.max(np.abs(sol.acceleration(T) - want)) < 1e-12  # the evaluation itself is exact
    if K == 4:
        assert sol.monomial_error < 1e-11
    else:
        assert sol.monomial_error > 1e-9  # K = 12 in one second: the monomial form is visibly worse


def test_auto_is_a_backend_like_the_others():
    from frpqp.qp import make_backend

    assert "auto" in frpqp.available_backends()
    assert make_backend("auto").name == "auto"  # it names its choice once it has a QP
    pr = paper.problem("line", "diamond")
    default = frpqp.solve_problem(pr)
    for backend in ("auto", ("auto", "osqp"), ("osqp", "auto")):
        sol = frpqp.solve_problem(pr, backend=backend)
        assert sol.certificate.holds and sol.cost == pytest.approx(default.cost, rel=1e-4)
    assert default.backend in ("daqp", "osqp")


@pytest.mark.parametrize("method", ["central", "split"])
def test_method_goes_through_solve(method):
    a = 2 * np.pi * np.arange(6) / 6
    p = 20.0 * np.c_[np.cos(a), np.sin(a)]
    sol = frpqp.solve(p, -p, T=30, eps=5, K=5, method=method)
    assert sol.certificate.holds
    assert (sol.backend == "split+daqp") == (method == "split")
    with pytest.raises(frpqp.InputError, match="method"):
        frpqp.solve(p, -p, T=30, eps=5, method="fast")
