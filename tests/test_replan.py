"""frpqp.replan: kept, replanned and fallback from a measured state, each checked densely against its certificate."""

import numpy as np
import pytest
from numpy.polynomial import legendre as L

import frpqp
from frpqp.errors import InfeasibleError, InputError
from frpqp.hybrid.brake import brake
from frpqp.poly import legendre_affine

T_REPLAN = 10.0


@pytest.fixture(scope="module")
def plan():
    return frpqp.solve_problem(frpqp.paper.problem("line", "diamond"))


def _scale(problem):
    return 1.0 + float(np.max(np.abs(problem.initial.p)))


def _dense(sol, m=6001):
    """Minimum pair distance and obstacle clearance on a dense grid, independent of the certificate."""
    t = np.linspace(0.0, sol.T, m)
    p = sol.position(t)
    d = np.linalg.norm(p[:, :, None, :] - p[:, None, :, :], axis=-1)
    n = p.shape[1]
    sep = float(np.min(d[:, ~np.eye(n, dtype=bool)]))
    clear = np.inf
    for o in sol.problem.obstacles:
        axes = list(o.axes)
        clear = min(clear, float(np.min(np.linalg.norm(p[..., axes] - o.center, axis=-1)) - o.radius))
    return sep, clear


def _check_certified(sol, state, goal):
    """Starts at state and ends at goal (to 1e-9 of the scale); a dense grid agrees with the certificate."""
    cert = sol.certificate
    assert cert.holds
    scale = _scale(sol.problem)
    for f, want in ((sol.position, state.p), (sol.velocity, state.v), (sol.acceleration, state.a)):
        assert np.max(np.abs(f(0.0) - want)) <= 1e-9 * scale
    for f, want in ((sol.position, goal.p), (sol.velocity, goal.v), (sol.acceleration, goal.a)):
        assert np.max(np.abs(f(sol.T) - want)) <= 1e-9 * scale
    sep, clear = _dense(sol)
    assert sep >= cert.min_separation - 1e-9 * scale  # the exact minimum is below every sample
    assert sep <= cert.min_separation + 1e-3 * scale  # and a dense grid comes close to it
    assert sep >= sol.problem.eps * (1 - 1e-9)
    if sol.problem.obstacles:
        assert clear >= cert.obstacle_clearance - 1e-9 * scale
        assert clear >= -1e-9 * scale


def test_legendre_affine_is_the_same_polynomial():
    rng = np.random.default_rng(3)
    c = rng.normal(size=(4, 3, 9))
    a, b = 0.37, 0.63
    x = np.linspace(-1.0, 1.0, 101)
    got = L.legval(x, np.moveaxis(legendre_affine(c, a, b), -1, 0))
    want = L.legval(a * x + b, np.moveaxis(c, -1, 0))
    assert np.max(np.abs(got - want)) <= 1e-13 * np.max(np.abs(want))


def test_tail_is_the_plan_shifted_in_time(plan):
    tail = plan.tail(T_REPLAN)
    assert tail.T == pytest.approx(plan.T - T_REPLAN)
    t = np.linspace(0.0, tail.T, 401)
    scale = _scale(plan.problem)
    for f, g in (
        (tail.position, plan.position),
        (tail.velocity, plan.velocity),
        (tail.acceleration, plan.acceleration),
    ):
        assert np.max(np.abs(f(t) - g(t + T_REPLAN))) <= 1e-12 * scale
    with pytest.raises(InputError, match="t: expected a time in"):
        plan.tail(plan.T)


def test_kept_when_nothing_changed(plan):
    r = frpqp.replan(plan, T_REPLAN)
    assert r.status == "kept"
    own = frpqp.Configuration(plan.position(T_REPLAN), plan.velocity(T_REPLAN), plan.acceleration(T_REPLAN))
    assert r.solution.T == pytest.approx(plan.T - T_REPLAN)
    _check_certified(r.solution, own, plan.problem.final)
    # the rest of the plan itself, not another one
    t = np.linspace(0.0, r.solution.T, 101)
    assert np.max(np.abs(r.solution.position(t) - plan.position(t + T_REPLAN))) <= 1e-9 * _scale(plan.problem)
    assert r.solve_time > 0 and r.t == T_REPLAN
    # on plan, nothing new: the plan's own certificate carries over (its bounds hold on [t, T] of [0, T])
    assert r.reason.startswith("on plan") and r.solution.certificate.min_separation == plan.certificate.min_separation
    # the exact certificate of the rest agrees: it holds and its minimum is no lower
    exact = frpqp.certify(r.solution)
    assert exact.holds and exact.min_separation >= plan.certificate.min_separation - 1e-9


def test_kept_from_a_measured_state_is_certified_anew(plan):
    own = frpqp.Configuration(plan.position(T_REPLAN), plan.velocity(T_REPLAN), plan.acceleration(T_REPLAN))
    nudged = frpqp.Configuration(own.p + np.array([[0.0, 1e-4], [0, 0], [0, 0], [0, 0]]), own.v, own.a)
    r = frpqp.replan(plan, T_REPLAN, nudged)
    assert r.status in ("kept", "replanned")
    if r.status == "kept":
        assert r.reason == "the rest of the plan still certifies"
        assert r.solution.certificate.min_separation == frpqp.certify(r.solution).min_separation
    _check_certified(r.solution, nudged, plan.problem.final)


def test_replanned_when_a_zone_appears_on_a_path_from_an_off_plan_state(plan):
    t_zone = 18.0
    zone = frpqp.Cylinder(plan.position(t_zone)[1], 1.5)
    # the rest of the plan enters it
    assert np.min(np.linalg.norm(plan.position(np.linspace(T_REPLAN, plan.T, 500))[:, 1] - zone.center, axis=-1)) < 1.5
    rng = np.random.default_rng(0)
    state = frpqp.Configuration(
        plan.position(T_REPLAN) + rng.normal(scale=0.3, size=(4, 2)),
        plan.velocity(T_REPLAN) + rng.normal(scale=0.05, size=(4, 2)),
        plan.acceleration(T_REPLAN),
    )
    r = frpqp.replan(plan, T_REPLAN, state, obstacles=[zone])
    assert r.status == "replanned", r.reason
    assert "zone 0" in r.reason
    assert r.solution.problem.obstacles == (zone,)
    _check_certified(r.solution, state, plan.problem.final)
    assert r.solution.certificate.obstacle_clearance >= 0


def test_replanned_to_a_new_goal(plan):
    goal = frpqp.paper.formation_set()["wedge"].offsets + np.asarray(frpqp.paper.center)
    r = frpqp.replan(plan, T_REPLAN, final=goal, T=25.0)
    assert r.status == "replanned"
    assert r.solution.T == 25.0
    own = frpqp.Configuration(plan.position(T_REPLAN), plan.velocity(T_REPLAN), plan.acceleration(T_REPLAN))
    _check_certified(r.solution, own, frpqp.Configuration(goal))


def test_fallback_when_the_deadline_is_too_short(plan):
    zone = frpqp.Cylinder(plan.position(18.0)[1], 1.5)
    r = frpqp.replan(plan, T_REPLAN, obstacles=[zone], deadline=0.0)
    assert r.status == "fallback"
    assert "brake and hold" in r.reason
    sol = r.solution
    own = frpqp.Configuration(plan.position(T_REPLAN), plan.velocity(T_REPLAN), plan.acceleration(T_REPLAN))
    # it ends at rest (the hold), wherever it stops
    stop = frpqp.Configuration(sol.position(sol.T))
    _check_certified(sol, own, stop)
    assert sol.certificate.obstacle_clearance >= 0
    # without a deadline the same change is replanned
    assert frpqp.replan(plan, T_REPLAN, obstacles=[zone]).status == "replanned"


def test_a_vehicle_leaves(plan):
    r = frpqp.replan(plan, T_REPLAN, vehicles=[0, 2, 3])
    assert r.status == "kept"
    assert r.solution.n_vehicles == 3
    assert r.vehicles.tolist() == [0, 2, 3]
    assert [g.vehicle for g in r.solution.problem.regions] == [0]  # UAV1's region stays with UAV1
    t = np.linspace(0.0, r.solution.T, 51)
    assert np.allclose(r.solution.position(t), plan.position(t + T_REPLAN)[:, [0, 2, 3]], atol=1e-9)
    r = frpqp.replan(plan, T_REPLAN, vehicles=[1, 2, 3])
    assert r.solution.problem.regions == ()


def test_brake_cannot_be_certified_is_an_error():
    # two vehicles 10.5 apart (eps 10), closing at 40 m/s: no stop keeps them apart
    p = np.array([[0.0, 0.0], [10.5, 0.0]])
    plan = frpqp.solve(p, p[::-1] + np.array([[0.0, 30.0], [0.0, 30.0]]), T=30, eps=10)
    state = frpqp.Configuration(p, np.array([[20.0, 0.0], [-20.0, 0.0]]))
    with pytest.raises(InfeasibleError, match="no brake and hold certifies") as info:
        frpqp.replan(plan, 0.0, state, deadline=0.0)
    assert info.value.kind == "fallback"
    assert brake(frpqp.Problem(state, p[::-1], T=5, eps=10)) is None


def test_bad_input(plan):
    with pytest.raises(TypeError, match="unexpected keyword"):
        frpqp.replan(plan, 1.0, assign=True)
    with pytest.raises(InputError, match="t: expected a time of the plan"):
        frpqp.replan(plan, plan.T + 1.0)
    with pytest.raises(InputError, match="T: the plan has ended"):
        frpqp.replan(plan, plan.T)
    with pytest.raises(InputError, match="inside it"):
        frpqp.replan(plan, T_REPLAN, obstacles=[frpqp.Cylinder(plan.position(T_REPLAN)[0], 1.0)])
    with pytest.raises(InputError, match="state: expected shape"):
        frpqp.replan(plan, 1.0, np.zeros((3, 2)))
    with pytest.raises(InputError, match="vehicles: expected distinct"):
        frpqp.replan(plan, 1.0, vehicles=[0, 0])
    with pytest.raises(InputError, match="deadline"):
        frpqp.replan(plan, 1.0, deadline=-1.0)


def test_ended_plan_goes_on_to_a_new_goal(plan):
    goal = frpqp.paper.formation_set()["wedge"].offsets + np.asarray(frpqp.paper.center)
    r = frpqp.replan(plan, plan.T, final=goal, T=30.0)
    assert r.status == "replanned"
    _check_certified(r.solution, plan.problem.final, frpqp.Configuration(goal))


def test_warm_start_of_solve_problem(plan):
    tail = plan.tail(T_REPLAN)
    sol = frpqp.solve_problem(tail.problem, warm_start=tail)
    assert sol.certificate.holds
    assert sol.cost <= tail.cost * (1 + 1e-6)  # the QPs start from a feasible point and do not raise the cost
    with pytest.raises(InputError, match="warm_start: expected trajectories of shape"):
        frpqp.solve_problem(
            tail.problem, warm_start=frpqp.solve([[0.0, 0.0], [20.0, 0.0]], [[20.0, 0.0], [0.0, 0.0]], T=30, eps=10)
        )
    with pytest.raises(InputError, match="warm_start: expected a frpqp Trajectory"):
        frpqp.solve_problem(tail.problem, warm_start=np.zeros((4, 2, 5)))
