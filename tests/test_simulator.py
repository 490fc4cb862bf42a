import numpy as np
import pytest
from _hybrid_helpers import quintic
from scipy.integrate import solve_ivp

from frpqp import paper
from frpqp.errors import InputError
from frpqp.hybrid.automaton import HybridAutomaton
from frpqp.hybrid.controller import ReferenceTable, time_scale
from frpqp.hybrid.simulator import simulate
from frpqp.hybrid.tracking import Tracker, Wind, closed_loop_step, track
from frpqp.poly import derivative, polyval

W = 10 * np.pi


def test_exact_step_matches_an_ode_solver():
    """One exact step equals the continuous closed loop with the reference's quadratic expansion."""
    wn, eta, dt = 3.0, 0.7, 0.2
    x0 = np.array([0.3, -0.2])
    u = np.array([1.0, 0.5, -0.4, 0.2, 0.05, -0.03])  # p_d, v_d, a_d, w, n_p, n_v
    phi = closed_loop_step(wn, eta, dt)

    def rhs(s, x):
        pd, vd = u[0] + u[1] * s + 0.5 * u[2] * s * s, u[1] + u[2] * s
        a = u[2] - 2 * eta * wn * (x[1] + u[5] - vd) - wn**2 * (x[0] + u[4] - pd) + u[3]
        return [x[1], a]

    ode = solve_ivp(rhs, (0, dt), x0, rtol=1e-12, atol=1e-12).y[:, -1]
    np.testing.assert_allclose(phi @ np.concatenate([x0, u]), ode, atol=1e-10)


def test_stable_where_euler_is_not():
    dt = 0.05  # explicit Euler diverges above ~44.6 ms at omega_n = 10 pi
    out = track(lambda t: (0.0, 0.0, 0.0), np.ones((1, 2, 2)), dt=dt, steps=200, omega_n=W, eta=0.7)
    assert np.abs(out.p).max() < 1e-12


def _quintic_reference(sol, tau):
    vel, acc = derivative(sol.pos_coeffs), sol.accel_coeffs

    def ref(t):
        te = min(t * tau, sol.T)
        on = t * tau <= sol.T
        return polyval(sol.pos_coeffs, te), polyval(vel, te) * tau * on, polyval(acc, te) * tau**2 * on

    return ref


def test_virtual_vehicles_track_within_1e_3():
    sol = quintic(paper.formations["line"], paper.formations["diamond"], 30.0)
    ref = _quintic_reference(sol, 0.6)
    out = track(ref, sol.pos_coeffs[None, :, :, 0], dt=0.05, steps=1200, omega_n=W, eta=0.7)
    err = np.linalg.norm(out.actual - out.desired, axis=-1)
    assert err.max() < 1e-5


def test_wind_offset_of_the_slow_loop_and_saturation():
    mean = np.array([0.3, -0.2])
    out = track(
        lambda t: (0.0, 0.0, 0.0),
        np.zeros((1, 2, 2)),
        dt=0.05,
        steps=600,
        omega_n=[1.0, W],
        eta=0.7,
        wind=[Wind((0,), mean)],
    )
    np.testing.assert_allclose(out.p[0, 0], mean / 1.0**2, rtol=1e-3)  # steady error w / omega_n^2
    np.testing.assert_allclose(out.p[0, 1], 0.0, atol=1e-12)  # no wind on vehicle 1
    # A far-off start: the actuator limit caps the acceleration.
    tr = Tracker(1, 0.05, W, 0.7, a_max=0.5)
    p, v = np.array([[[100.0, 0.0]]]), np.zeros((1, 1, 2))
    p1, v1 = tr.step(p, v, (0.0, 0.0, 0.0))
    assert np.linalg.norm(v1 - v) / 0.05 == pytest.approx(0.5)


def test_seeded_and_vectorised_over_runs():
    kw = dict(dt=0.05, steps=100, omega_n=1.0, eta=0.7, wind=[Wind((0, 1), [0.1, 0.0], gust=0.3)], noise=0.05)
    p0 = np.zeros((3, 2, 2))
    a = track(lambda t: (0.0, 0.0, 0.0), p0, seed=1, **kw)
    b = track(lambda t: (0.0, 0.0, 0.0), p0, seed=1, **kw)
    c = track(lambda t: (0.0, 0.0, 0.0), p0, seed=2, **kw)
    np.testing.assert_array_equal(a.actual, b.actual)
    assert not np.array_equal(a.actual, c.actual)
    assert not np.array_equal(a.actual[:, 0], a.actual[:, 1])  # runs see their own gusts
    with pytest.raises(InputError, match="p0"):
        track(lambda t: (0.0, 0.0, 0.0), np.zeros((2, 2)), dt=0.1, steps=1, omega_n=1.0, eta=0.7)


def _paper_table():
    forms = paper.formations
    names = list(forms)
    edges = paper.reconfigurations()
    aut = HybridAutomaton.build(names, edges, 4, radius=[2.5, 0.05, 0.05, 0.05])
    coeffs, durations, taus = [forms[f][:, :, None] for f in names], [0.0] * 4, [1.0] * 4
    for a, b in edges:
        sol = quintic(forms[a], forms[b], 30.0)
        coeffs.append(sol.pos_coeffs)
        durations.append(30.0)
        taus.append(time_scale(sol, 1.0, 0.5))
    return aut, ReferenceTable(coeffs, durations, taus)


GAINS = dict(omega_n=[1.0, W, W, W], eta=0.7, center=paper.center, dt=0.05, initial="line")


def test_synthetic_run_completes_and_logs_every_switch():
    aut, table = _paper_table()
    run = simulate(aut, table, commands=paper.sequence[1:], hold=2.0, **GAINS)
    assert run.status == ["completed"]
    seq = paper.sequence
    reconf = [f"reconf:{a}->{b}" for a, b in zip(seq[:-1], seq[1:], strict=True)]
    keep = [f"keep:{f}" for f in seq]
    assert run.modes() == [m for pair in zip(keep, reconf + [None], strict=True) for m in pair if m]
    assert len(run.switches()) == 8
    assert run.actual.shape == run.desired.shape == (len(run.t), 1, 4, 2)


def test_gust_pushes_uav1_out_and_holds_the_group():
    aut, table = _paper_table()
    gust = Wind((0,), [0.0, 6.0], stop=4.0)  # pushes UAV1 out of its 2.5 m ball
    run = simulate(aut, table, commands=["diamond"], hold=2.0, wind=[gust], **GAINS)
    kinds = [(e.kind, e.vehicle) for e in run.log]
    assert ("invariant-violated", 0) in kinds and ("invariant-restored", 0) in kinds
    out_t = next(e.time for e in run.log if e.kind == "invariant-violated")
    back_t = next(e.time for e in run.log if e.kind == "invariant-restored")
    held = [e for e in run.log if e.kind == "held"]
    assert held and out_t <= held[0].time < back_t and "vehicles [0]" in held[0].message
    first_switch = run.switches()[0][0]
    assert first_switch >= back_t  # commanded at t = 2, held until UAV1 was back
    assert run.status == ["completed"]


def test_a_vehicle_that_never_returns_stops_the_run_in_its_keeping_mode():
    aut, table = _paper_table()
    storm = Wind((0,), [0.0, 6.0])
    run = simulate(aut, table, commands=["diamond"], hold=2.0, wind=[storm], timeout=5.0, **GAINS)
    assert run.status == ["stopped"]
    assert run.modes() == ["keep:line"]
    stop = [e for e in run.log if e.kind == "stopped"]
    assert len(stop) == 1 and "keep:line" in stop[0].message and "vehicles [0] outside" in stop[0].message


def test_commands_must_be_adjacent():
    aut, table = _paper_table()
    with pytest.raises(InputError, match="no reconfiguration 'line' -> 'wedge'"):
        simulate(aut, table, commands=["wedge"], **GAINS)
