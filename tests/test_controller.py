import numpy as np
import pytest
from _hybrid_helpers import ACCEL, SPEED, quintic

from frpqp.errors import InputError
from frpqp.hybrid.controller import (
    ReferenceTable,
    ScaledTrajectory,
    compose_affine,
    scale_coeffs,
    scaled_limits,
    setpoint_time,
    time_scale,
)
from frpqp.poly import derivative, poly_norm_max, polyval

T = 30.0
P0 = np.array([[0.0, 0.0], [20.0, 0.0]])
P1 = np.array([[27.0, 0.0], [20.0, 10.0]])  # vehicle 0 moves 27 m: max speed 1.6875, max accel 0.1732


def certified(coeffs_pos, t1):
    """Exact (max speed, max accel) of position coefficients over [0, t1]."""
    vel = derivative(coeffs_pos)
    speed = float(np.max(poly_norm_max(vel, 0.0, t1)[0]))
    return speed, float(np.max(poly_norm_max(derivative(vel), 0.0, t1)[0]))


def test_exact_rule_formula():
    sol = quintic(P0, P1, T)
    vmax, amax = 27 * SPEED / T, 27 * ACCEL / T**2
    assert time_scale(sol, 1.0, 0.5) == pytest.approx(min(1 / vmax, np.sqrt(0.5 / amax)))
    assert time_scale(sol, 10.0, 0.05) == pytest.approx(np.sqrt(0.05 / amax))
    assert time_scale(sol, 10.0, 0.05, rule="paper") == pytest.approx(0.05 / amax)


@pytest.mark.parametrize("v_max, a_max", [(1.0, 0.5), (10.0, 0.05), (10.0, 2.0), (0.2, 5.0)])
def test_exact_rule_reaches_but_never_exceeds_the_limits(v_max, a_max):
    sol = quintic(P0, P1, T)
    tau = time_scale(sol, v_max, a_max)
    speed, accel = certified(scale_coeffs(sol.pos_coeffs, tau), T / tau)
    assert speed <= v_max * (1 + 1e-9) and accel <= a_max * (1 + 1e-9)
    # tau is the largest such scale: one of the two limits is active.
    assert max(speed / v_max, accel / a_max) == pytest.approx(1.0, rel=1e-9)
    assert scaled_limits(sol, tau) == pytest.approx((speed, accel), rel=1e-12)


def test_paper_rule_is_too_slow_when_it_slows_down():
    sol = quintic(P0, P1, T)  # max accel 0.173: a_max = 0.05 needs tau < 1
    exact = time_scale(sol, 10.0, 0.05)
    paper = time_scale(sol, 10.0, 0.05, rule="paper")
    assert paper < exact < 1.0
    _, acc_exact = scaled_limits(sol, exact)
    _, acc_paper = scaled_limits(sol, paper)
    assert acc_exact == pytest.approx(0.05, rel=1e-9)
    # The paper's scale leaves acceleration unused (0.05 * 0.05 / 0.173 = 0.0144) and takes longer.
    assert acc_paper < 0.5 * 0.05
    assert T / paper > 1.8 * T / exact


def test_paper_rule_breaks_a_max_when_it_speeds_up():
    sol = quintic(P0, P1, T)  # a_max = 2 allows tau > 1
    exact = time_scale(sol, 100.0, 2.0)
    paper = time_scale(sol, 100.0, 2.0, rule="paper")
    assert 1.0 < exact < paper
    _, acc_paper = certified(scale_coeffs(sol.pos_coeffs, paper), T / paper)  # certified, not sampled
    _, acc_exact = certified(scale_coeffs(sol.pos_coeffs, exact), T / exact)
    assert acc_exact <= 2.0 * (1 + 1e-9)
    assert acc_paper > 2.0 * 10  # the paper's tau_a exceeds a_max by the factor tau_a itself
    assert acc_paper == pytest.approx(2.0 * 2.0 / (27 * ACCEL / T**2), rel=1e-9)


def test_no_motion_and_bad_arguments():
    still = quintic(P0, P0, T)
    assert time_scale(still, 1.0, 1.0) == np.inf
    with pytest.raises(InputError, match="rule"):
        time_scale(quintic(P0, P1, T), 1.0, 1.0, rule="fast")
    with pytest.raises(InputError, match="v_max"):
        time_scale(quintic(P0, P1, T), 0.0, 1.0)


def test_setpoint_time_eqs_15_16():
    te = setpoint_time(np.array([0.0, 9.9, 10.0, 20.0, 100.0]), t0=10.0, tau=0.5, T=T, dt=0.1)
    np.testing.assert_allclose(te, [0.0, 0.0, 0.05, 5.05, T], atol=1e-12)


def test_scaled_trajectory_derivatives():
    sol = quintic(P0, P1, T)
    tau, t0, dt = 0.6, 4.0, 0.02
    q = ScaledTrajectory(sol, tau)
    end = t0 - dt + q.duration  # when a reference started at t0 (sent dt ahead) reaches T
    t = np.linspace(t0, end - 1e-9, 50)
    te = (t - t0 + dt) * tau
    s = t - t0 + dt  # the scaled trajectory's own time
    np.testing.assert_allclose(q.position(s), polyval(sol.pos_coeffs, te), atol=1e-12)
    np.testing.assert_allclose(q.velocity(s), tau * polyval(derivative(sol.pos_coeffs), te), atol=1e-12)
    np.testing.assert_allclose(q.acceleration(s), tau**2 * polyval(sol.accel_coeffs, te), atol=1e-12)
    np.testing.assert_allclose(q.position(s), polyval(q.pos_coeffs, s), atol=1e-9)
    np.testing.assert_allclose(q.acceleration(s), polyval(q.accel_coeffs, s), atol=1e-12)
    # The set point is clamped at T after the end: held position, no velocity.
    table = ReferenceTable([sol.pos_coeffs], [T], [tau])
    p, v, _ = table(np.array([[0, 0]]), end + 5.0, np.full((1, 2), t0), dt)
    np.testing.assert_allclose(p[0], P1, atol=1e-9)
    np.testing.assert_allclose(v[0], 0.0)
    assert q.duration == pytest.approx(T / tau) and q.T == q.duration


def test_moving_center_keeps_separations_not_limits():
    sol = quintic(P0, P1, T)
    center = np.array([[5.0, 0.3, 0.002], [1.0, -0.1, 0.0]])  # c(t) = c0 + c1 t + c2 t^2
    tau = time_scale(sol, 1.0, 0.5)
    still = ScaledTrajectory(sol, tau)
    moving = ScaledTrajectory(sol, tau, center=center)
    t = np.linspace(0, still.T, 200)
    sep = lambda x: np.linalg.norm(x[:, 0] - x[:, 1], axis=-1)  # noqa: E731
    np.testing.assert_allclose(sep(moving.position(t)), sep(still.position(t)), atol=1e-9)
    speed, accel = moving.limits()
    assert speed > still.limits()[0]
    sampled = np.linalg.norm(moving.velocity(t), axis=-1).max()
    assert sampled <= speed * (1 + 1e-12) and speed - sampled < 1e-3
    assert accel >= np.linalg.norm(moving.acceleration(t), axis=-1).max() * (1 - 1e-12)


def test_compose_affine():
    c = np.array([1.0, -2.0, 0.5, 3.0])
    g = compose_affine(c, 0.7, -1.3)
    x = np.linspace(-2, 2, 9)
    np.testing.assert_allclose(polyval(g, x), polyval(c, 0.7 * x - 1.3), atol=1e-12)


def test_reference_table_matches_scaled_trajectories():
    a, b = quintic(P0, P1, T), quintic(P1, P0, 20.0)
    table = ReferenceTable([P0[:, :, None], a.pos_coeffs, b.pos_coeffs], [0.0, T, 20.0], [1.0, 0.7, 1.3])
    modes = np.array([[1, 2], [0, 1]])
    t0 = np.array([[2.0, 5.0], [0.0, 3.0]])
    t, dt = 12.0, 0.05
    p, v, acc = table(modes, t, t0, dt)
    for r in range(2):
        for i in range(2):
            q = modes[r, i]
            if q == 0:
                np.testing.assert_allclose(p[r, i], P0[i])
                np.testing.assert_allclose(v[r, i], 0.0)
                continue
            sol, tau = (a, 0.7) if q == 1 else (b, 1.3)
            ref = ScaledTrajectory(sol, tau)
            s = t - t0[r, i] + dt  # the reference's own time: moving, so inside [0, T / tau]
            np.testing.assert_allclose(p[r, i], ref.position(s)[i], atol=1e-10)
            np.testing.assert_allclose(v[r, i], ref.velocity(s)[i], atol=1e-12)
            np.testing.assert_allclose(acc[r, i], ref.acceleration(s)[i], atol=1e-12)
    assert table.finished(np.array([[1]]), 60.0, np.array([[0.0]])).all()
