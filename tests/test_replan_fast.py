"""Fast replans (issue 17's latency): sampled screens, the warm start's one-QP repair, stalled solves, brakes."""

import time

import numpy as np
import pytest

import frpqp
from frpqp.errors import InfeasibleError
from frpqp.hybrid import budget
from frpqp.hybrid.margin import MARGIN, loosened, tightened
from frpqp.hybrid.rest import rest_problem
from frpqp.hybrid.sampled import closest, sampled_breach
from frpqp.plan.certificate import separation_series
from frpqp.plan.culling import near_pairs_of
from tests.test_replan import _check_certified

T_REPLAN = 10.0


@pytest.fixture(scope="module")
def plan():
    return frpqp.solve_problem(frpqp.paper.problem("line", "diamond"))


@pytest.fixture
def virtual_clock(monkeypatch):
    """replan's, brake's and budget's perf_counter on a clock that advances 1 ms at every reading (deterministic)."""
    from frpqp.hybrid import brake as brake_module
    from frpqp.hybrid import budget as budget_module
    from frpqp.hybrid import replan as replan_module

    class Clock:
        now = 0.0

        def perf_counter(self):
            self.now += 1e-3
            return self.now

    clock = Clock()
    monkeypatch.setattr(replan_module, "time", clock)
    monkeypatch.setattr(brake_module, "time", clock)
    monkeypatch.setattr(budget_module, "time", clock)
    return clock


def _measured(plan, t, shift):
    return frpqp.Configuration(plan.position(t) + shift, plan.velocity(t), plan.acceleration(t))


def test_closest_pair_matches_brute_force():
    rng = np.random.default_rng(0)
    for n in (5, 80):  # dense and k-d tree
        q = rng.uniform(0, 10, size=(7, n, 3))
        d, i, j, m = closest(q)
        dist = np.linalg.norm(q[:, :, None] - q[:, None], axis=-1)
        dist[:, np.arange(n), np.arange(n)] = np.inf
        assert d == pytest.approx(dist.min(), rel=1e-12)
        assert i < j and dist[m, i, j] == pytest.approx(d, rel=1e-12)


def test_the_sampled_screen_of_a_large_group_finds_the_closest_pair_among_its_culled_pairs():
    from frpqp.hybrid import sampled
    from frpqp.instances import protocol_problem
    from frpqp.plan.variables import Variables

    problem = protocol_problem(100, 5.0, 0)  # N > 64: culled before the samples' distances
    var = Variables(problem)
    traj = frpqp.trajectory.Trajectory(problem, var.coef(np.zeros(var.col.shape)))
    series = traj.series[0]
    q = np.einsum("mk,ndk->mnd", sampled._vander(series.shape[-1]), series)
    d, i, j, m = closest(q)  # every pair at every sample (k-d trees)
    near = lambda r: near_pairs_of(separation_series(traj), r)  # noqa: E731
    got = sampled._closest_among(q, near(1.5 * d))
    assert got[1:] == (i, j, m) and got[0] == pytest.approx(d, rel=1e-12)
    assert sampled._closest_among(q, near(0.999 * d))[0] > 0.999 * d  # none closer than the closest
    assert sampled._closest_among(q, np.zeros((0, 2), dtype=int))[0] == np.inf


def test_the_screen_of_a_large_group_hands_the_certificate_its_first_culling(plan):
    """N > 64: the screen's pairs are those certify culls first; timed_certify over them is certify's answer."""
    from frpqp.hybrid import budget, sampled
    from frpqp.instances import protocol_problem
    from frpqp.plan import certificate

    swarm = frpqp.solve_problem(protocol_problem(100, 5.0, 0))
    breach, pairs = sampled.sampled_screen(swarm)
    assert breach is None and pairs is not None
    np.testing.assert_array_equal(
        pairs, near_pairs_of(separation_series(swarm), swarm.problem.eps * certificate.FIRST_RADIUS)
    )
    assert budget.timed_certify(swarm, pairs) == frpqp.certify(swarm)
    # A least separation beyond the first radius: the pairs left out are not proved that far; every pair then.
    wide = frpqp.trajectory.Trajectory(swarm.problem.replace(eps=0.5 * swarm.certificate.min_separation), swarm.coef)
    _, few = sampled.sampled_screen(wide)
    assert len(few) < len(pairs) and certificate.certify(wide, few) != certificate.certify(wide)
    assert budget.timed_certify(wide, few) == frpqp.certify(wide)
    assert sampled.sampled_screen(plan)[1] is None  # a small group: every pair screened, none culled


def test_sampled_breach_finds_a_zone_on_the_path_and_nothing_on_a_certified_plan(plan):
    assert sampled_breach(plan) is None  # certified: no sample can break a bound
    zone = frpqp.Cylinder(plan.position(0.5 * plan.T)[3], 2.0)
    problem = frpqp.Problem(**{**plan.problem.__dict__, "obstacles": (zone,)})
    hit = sampled_breach(frpqp.trajectory.Trajectory(problem, plan.coef))
    assert hit is not None and "vehicle 3 would enter zone 0" in hit[0] and hit[1]  # through its center: deep
    # and the exact certificate agrees that it breaks
    assert not frpqp.certify(frpqp.trajectory.Trajectory(problem, plan.coef)).holds


def test_sampled_breach_screens_the_positions_at_k_T_over_samples(plan, monkeypatch):
    from frpqp.hybrid import sampled

    seen = []
    monkeypatch.setattr(sampled, "closest", lambda q: seen.append(q) or closest(q))
    assert sampled_breach(plan) is None
    ts = plan.T * np.arange(1, sampled.SAMPLES + 1) / sampled.SAMPLES
    np.testing.assert_allclose(seen[0], plan.position(ts), rtol=0, atol=1e-12 * np.abs(plan.position(ts)).max())


def test_a_measured_state_off_plan_is_repaired_by_one_qp(plan):
    # UAV1 pushed 0.1 m towards vehicle 1: the rest of the plan (which keeps eps with no margin) breaks
    shift = np.zeros((4, 2))
    d = plan.position(T_REPLAN)[1] - plan.position(T_REPLAN)[0]
    shift[0] = 0.1 * d / np.linalg.norm(d)
    state = _measured(plan, T_REPLAN, shift)
    r = frpqp.replan(plan, T_REPLAN, state)
    assert r.status == "replanned"
    assert r.solution.iterations == 1  # the warm start's first QP, certified, is the answer
    assert r.solution.certificate.holds and r.solution.certificate.eps == plan.problem.eps
    _check_certified(r.solution, state, plan.problem.final)
    # solved with the margin (eps and the zones grown, the ends' room allowing): within the solve's
    # tolerance of the fully converged answer of that problem from the same start, and clear of eps
    tight = tightened(r.solution.problem)
    assert tight.eps == pytest.approx(plan.problem.eps * (1 + MARGIN))
    full = frpqp.solve_problem(tight, warm_start=r.solution, tol=1e-9)
    assert r.cost <= full.cost * (1 + 1e-2)
    assert r.min_separation > plan.problem.eps + 0.5 * MARGIN * plan.problem.eps


def test_a_solve_that_stops_moving_is_given_up(plan):
    # vehicles 0 and 1 a hair over eps apart and closing: with K = 4 over the time left no plan turns
    # them apart in time, and the QPs return the same iterate as the penalty rises; the replan gives
    # the solve up there (not at the deadline, not after max_iter QPs) and says so. The gentler
    # brakes' rest points are closer than eps; the hard stop (1/16 of the reference braking time)
    # certifies, and it is the answer.
    t = T_REPLAN
    p, v, a = plan.position(t), plan.velocity(t), plan.acceleration(t)
    u = (p[1] - p[0]) / np.linalg.norm(p[1] - p[0])
    p, v = p.copy(), v.copy()
    p[0] = p[1] - (plan.problem.eps + 0.05) * u
    v[0] = v[1] + 0.1 * u
    state = frpqp.Configuration(p, v, np.zeros_like(a))
    seen = []
    r = frpqp.replan(plan, t, state, deadline=60.0)
    assert r.status == "fallback" and "stalled" in r.reason
    assert r.solve_time < 30.0  # given up when it stalled, long before the deadline
    stop = r.solution
    assert stop.certificate.holds and stop.certificate.min_separation >= plan.problem.eps
    scale = float(np.max(np.abs(p)))
    for f, want in ((stop.position, p), (stop.velocity, v)):
        assert np.max(np.abs(f(0.0) - want)) <= 1e-9 * scale
    assert np.max(np.abs(stop.velocity(stop.T))) <= 1e-9 * scale  # at rest at the end
    # the same problem without the replan's watch: max_iter QPs, no certified plan either
    problem = frpqp.Problem(**{**plan.problem.__dict__, "initial": state, "T": plan.T - t})
    with pytest.raises(InfeasibleError):
        frpqp.solve_problem(problem, max_iter=12, callback=lambda i, traj: seen.append(i))
    assert len(seen) >= 12


def test_a_braking_group_waits_for_rest_before_its_rate_replans(plan):
    # a brake and hold is certified for good: the rate replans wait until it has ended (from a state
    # still braking, a pair closing at eps often admits no plan but the brake itself)
    from frpqp.hybrid import inflight
    from frpqp.hybrid.brake import brake

    stop = brake(plan.tail(T_REPLAN).problem, a_ref=0.5)
    assert stop is not None and stop.T > 0.2
    flight = inflight._Flight([plan], (), True, None, 2.0, None, ["leg 0"], {}, "measured")
    flight.ref, flight.t0, flight.braking, flight.on_mission = stop, 0.0, True, False
    p, v, _ = flight.reference(0.1 * stop.T, 4, plan.position(0.0))
    flight.step(0, 0.1 * stop.T, p, v, True)
    assert flight.replans == []
    p, v, _ = flight.reference(stop.T + 0.1, 4, p)
    flight.step(1, stop.T + 0.1, p, v, True)
    assert [r.trigger for r in flight.replans] == ["rate"]


def test_a_held_group_resumes_from_the_plan_its_brake_interrupted(plan, monkeypatch):
    # after a brake, the replan to the goal is warm-started from the plan the brake interrupted (at the
    # time it did), not from the brake's end at rest, which knows nothing of who passes whom
    from frpqp.hybrid import inflight
    from frpqp.hybrid.brake import brake

    stop = brake(plan.tail(T_REPLAN).problem, a_ref=0.5)
    flight = inflight._Flight([plan], (), True, None, 2.0, None, ["leg 0"], {}, "measured")
    flight.ref, flight.t0, flight.braking, flight.on_mission = stop, 0.0, True, False
    flight.resume = (plan, T_REPLAN, flight.rows)
    seen = []
    real = inflight._replan

    def spy(base, at, state, **kw):
        seen.append((base, at))
        return real(base, at, state, **kw)

    monkeypatch.setattr(inflight, "_replan", spy)
    t = stop.T + 0.1
    p, v, a = flight.reference(t, 4, plan.position(0.0))
    flight.step(1, t, p, v, True)
    assert seen == [(plan, T_REPLAN)]
    assert flight.replans[-1].status == "replanned" and flight.resume is None and not flight.braking
    _check_certified(flight.ref, frpqp.Configuration(p, v, a), plan.problem.final)


def test_dense_traffic_brakes_hard_when_gentler_rest_points_collide():
    # rho = 5, N = 100 (the replanning benchmark's swarm): a zone appears on the longest path at 3 s
    # and the deadline leaves no time to solve. Every brake of 1/8 to 8 reference times brings two
    # vehicles to rest closer than eps; the replan used to raise there. A hard stop certifies.
    from frpqp.swarm import random_transition

    start, goal = random_transition(100, density=5.0, seed=0)
    plan = frpqp.solve(start, goal, T=10.0, eps=0.35, K=6)
    who = int(np.argmax(np.linalg.norm(goal - start, axis=1)))
    center = plan.position(5.0)[who]
    others = np.delete(np.concatenate([start, goal]), [who, 100 + who], axis=0)
    zone = frpqp.Sphere(center, float(min(0.3, 0.5 * np.min(np.linalg.norm(others - center, axis=1)))))
    r = frpqp.replan(plan, 3.0, obstacles=[zone], deadline=0.0)
    assert r.status == "fallback"
    stop = r.solution
    assert stop.certificate.holds and stop.certificate.obstacle_clearance >= 0
    sep = min(
        float(np.min(np.linalg.norm(x[:, None] - x[None], axis=-1)[np.triu_indices(100, 1)]))
        for x in stop.position(np.linspace(0.0, stop.T, 201))
    )
    assert sep >= stop.certificate.min_separation - 1e-9 and sep >= 0.35 * (1 - 1e-9)
    assert np.max(np.abs(stop.position(0.0) - plan.position(3.0))) <= 1e-9 * 10
    assert np.max(np.abs(stop.velocity(stop.T))) <= 1e-9


def test_the_margin_s_certificate_is_that_of_the_problem_itself(plan):
    # solved with eps and the zones grown by the margin, the answer's certificate is restated for the
    # problem's own eps and zones: the same minimum separation, the clearance to the zones themselves
    zone = frpqp.Cylinder(plan.position(T_REPLAN + 6.0)[3] + np.array([5.0, 0.0]), 2.0)
    problem = frpqp.Problem(
        **{
            **plan.problem.__dict__,
            "initial": plan.tail(T_REPLAN).problem.initial,
            "T": plan.T - T_REPLAN,
            "obstacles": (zone,),
        }
    )
    tight = tightened(problem)
    room = tight.eps - problem.eps
    assert room > 0 and tight.obstacles[0].radius == pytest.approx(zone.radius + room)
    sol = loosened(frpqp.solve_problem(tight), problem)
    own = frpqp.certify(frpqp.trajectory.Trajectory(problem, sol.coef))
    assert sol.problem is problem and sol.certificate.holds and own.holds
    assert sol.certificate.eps == problem.eps
    assert sol.certificate.min_separation == pytest.approx(own.min_separation, rel=1e-9)
    assert sol.certificate.obstacle_clearance == pytest.approx(own.obstacle_clearance, rel=1e-9, abs=1e-9)
    assert own.min_separation >= problem.eps + room * (1 - 1e-6)


def test_a_resumable_solve_goes_on_over_slices_to_the_same_answer(plan, monkeypatch):
    # a zone on vehicle 1's path: the solve, paused after every QP (each said to need forever), goes on
    # one QP per resume and ends with the answer the replan without a deadline gives, bit for bit
    import math

    from frpqp.hybrid import replan as replan_module
    from frpqp.hybrid.sliced import Sliced

    zone = frpqp.Cylinder(plan.position(18.0)[1], 1.5)
    whole = frpqp.replan(plan, 8.0, obstacles=[zone])
    assert whole.status == "replanned" and whole.solution.iterations > 2
    slices = []
    monkeypatch.setattr(
        replan_module, "Sliced", lambda solve: Sliced(lambda pause: solve(lambda step: pause(math.inf)))
    )
    r = frpqp.replan(plan, 8.0, obstacles=[zone], deadline=60.0, resumable=True)
    assert r.status == "fallback" and r.pending is not None and not r.pending.done
    assert r.solution.certificate.holds  # the brake flown meanwhile
    while (done := r.pending.resume(60.0)) is None:
        slices.append(1)
    assert r.pending.done and done.status == "replanned" and done.t == 8.0
    assert len(slices) == whole.solution.iterations  # one QP per slice (the first one's with the setup)
    np.testing.assert_array_equal(done.solution.coef, whole.solution.coef)
    _check_certified(
        done.solution,
        frpqp.Configuration(plan.position(8.0), plan.velocity(8.0), plan.acceleration(8.0)),
        plan.problem.final,
    )


def test_a_resumable_replan_makes_its_fallback_before_its_first_slice(plan, monkeypatch, virtual_clock):
    # The fallback (the brake) is made before the first slice, which then has the whole deadline less
    # the hand-back (a QP still running at its end goes on in the worker, not beside the brake); a
    # resumed slice has its whole deadline less the hand-back too. Virtual clock: 1 ms per reading.
    from frpqp.hybrid import brake as brake_module
    from frpqp.hybrid import replan as replan_module
    from frpqp.hybrid.sliced import Sliced

    clock = virtual_clock
    zone = frpqp.Cylinder(plan.position(18.0)[1], 1.5)
    problem = rest_problem(plan, 8.0, np.arange(4), None, None, None, [zone])[0]
    brake_module.brake(problem)  # measured: the replan's checks reserve it
    ends, starts, brakes = [], [], []

    class Recorded(Sliced):
        def run_until(self, t_end):
            # (a slice returns by its end, the worker's QP going on; here it waits for the worker's pause,
            # so that only one thread reads the virtual clock at a time)
            ends.append(t_end)
            starts.append(clock.now)
            done = super().run_until(t_end)
            while self._state.worker_runs and not self._state.done:
                time.sleep(1e-4)
            return done or self._state.done

    original = replan_module.brake
    monkeypatch.setattr(replan_module, "brake", lambda *a, **k: brakes.append(clock.now) or original(*a, **k))
    monkeypatch.setattr(replan_module, "Sliced", Recorded)
    t0 = clock.now
    deadline = 1e-3 * 40  # (at this clock the whole solve needs more than its first slice)
    r = frpqp.replan(plan, 8.0, obstacles=[zone], deadline=deadline, resumable=True)
    assert r.solution.certificate.holds
    assert r.status == "fallback" and r.pending is not None
    assert len(brakes) == 1 and brakes[0] < starts[0]  # the brake first
    handback = replan_module._handback()
    assert ends[0] == pytest.approx(t0 + 1e-3 + deadline - handback)  # (the replan's first reading: t0 + 1 ms)
    t1 = clock.now
    r.pending.resume(deadline)
    assert ends[1] == pytest.approx(t1 + 1e-3 + deadline - handback)
    r.pending.cancel()


def test_a_resumable_replan_without_time_starts_no_solve(plan):
    zone = frpqp.Cylinder(plan.position(18.0)[1], 1.5)
    r = frpqp.replan(plan, 8.0, obstacles=[zone], deadline=0.0, resumable=True)
    assert r.status == "fallback" and r.pending is None


def test_a_replan_s_solve_leaves_its_deadline_the_brake_s_measured_time(plan, monkeypatch, virtual_clock):
    # The deadline's accounting, on a virtual clock (deterministic: no wall-clock time decides anything).
    # A QP starts only when, expected to take OVER times the longest of the last few, it ends before
    # the deadline less the fallback's time: nothing before the first brake of a size (the brake comes
    # first, measured), then OVER times the last brake's. The solve stops at the first QP that would
    # not end in time. The clock of replan and brake advances 1 ms at every reading.
    from frpqp.hybrid import replan as replan_module

    clock = virtual_clock
    monkeypatch.setattr(budget, "_TIMES", {})
    zone = frpqp.Cylinder(plan.position(18.0)[1], 1.5)
    problem = rest_problem(plan, 8.0, np.arange(4), None, None, None, [zone])[0]
    decisions = []  # (the time, the next QP's expected time, the reserve, the deadline's end, went on)

    class Watch(replan_module._Watch):
        def start(self):
            went_on = super().start()
            decisions.append((clock.now, self.expected, self.reserve, self.t_end, went_on))
            return went_on

        def __call__(self, iteration, traj):
            try:
                super().__call__(iteration, traj)
            except replan_module._OutOfTime:
                decisions.append((self.time, self.expected, self.reserve, self.t_end, False))
                raise
            decisions.append((self.time, self.expected, self.reserve, self.t_end, True))

    monkeypatch.setattr(replan_module, "_Watch", Watch)
    stopped = 0
    for k, ms in enumerate(range(2, 22, 2)):  # (at this clock the whole solve needs about 16 ms)
        decisions.clear()
        for key in [key for key in budget._TIMES if key[0] in ("warm", "cold")]:
            del budget._TIMES[key]  # no first QP measured: it starts if the reserve fits
        before = budget.measured("brake", problem)
        assert (before is None) == (k == 0)
        t0 = clock.now
        r = frpqp.replan(plan, 8.0, obstacles=[zone], deadline=1e-3 * ms)
        assert r.solution.certificate.holds and r.status in ("replanned", "fallback")
        assert budget.measured("brake", problem) is not None  # measured, once braked (first or as the fallback)
        for m, (now, expected, reserve, t_end, went_on) in enumerate(decisions):  # the start, then every QP
            assert t_end == pytest.approx(t0 + 1e-3 * (ms + 1))  # (the replan's first reading is t0 + 1 ms)
            assert reserve == (0.0 if before is None else budget.OVER * before)
            assert went_on == (now + expected + reserve < t_end if m == 0 else now + expected + reserve <= t_end)
        stopped += len(decisions) >= 2 and decisions[0][-1] and r.status == "fallback" and not decisions[-1][-1]
    assert stopped  # some solve started, then stopped before a QP that would have ended late


def test_the_state_at_t_is_the_plan_s_own_evaluation_bit_for_bit(plan):
    # the replan's state at t and a reference state the simulator evaluates must compare equal
    # (rest_problem's "on plan": the plan's own certificate carries over)
    for t in np.r_[0.0, np.random.default_rng(1).uniform(0.0, plan.T, 50), plan.T]:
        for got, f in zip(plan.state(t), (plan.position, plan.velocity, plan.acceleration), strict=True):
            np.testing.assert_array_equal(got, f(t))


def test_a_replan_s_checks_start_only_when_they_fit_before_its_deadline(plan, monkeypatch, virtual_clock):
    # The sampled screen and the certificate of the rest before any solve start only when, expected
    # to take _OVER times their measured time, they end before the deadline less the fallback's time;
    # otherwise the fallback at once. Virtual clock (1 ms per reading): accounting, not wall time.
    from frpqp.hybrid import replan as replan_module

    clock = virtual_clock
    monkeypatch.setattr(budget, "_TIMES", {})
    state = _measured(plan, 8.0, 1e-4)  # (off the plan's own state: the rest is screened and certified)
    problem = rest_problem(plan, 8.0, np.arange(4), state, None, None, ())[0]
    frpqp.replan(plan, 8.0, state, deadline=1.0)  # (measured once on this clock: brake, screen, certificate)
    started = []  # (the part, when, its estimate)

    def spying(kind, check):
        def spy(traj, *pairs):
            started.append((kind, clock.now, budget.estimate(kind, traj.problem)))
            return check(traj, *pairs)

        return spy

    monkeypatch.setattr(replan_module, "_timed_screen", spying("screen", replan_module._timed_screen))
    monkeypatch.setattr(replan_module, "timed_certify", spying("certify", replan_module.timed_certify))
    outcomes = set()
    for ms in range(1, 30):
        started.clear()
        reserve = budget.OVER * budget.estimate("brake", problem)
        t0 = clock.now
        r = frpqp.replan(plan, 8.0, state, deadline=1e-3 * ms)
        assert r.solution.certificate.holds
        t_end = t0 + 1e-3 * (ms + 1)  # (the replan's first reading is t0 + 1 ms)
        for _, now, expected in started:
            assert now + budget.OVER * expected + reserve <= t_end + 1e-12
        kinds = [k for k, _, _ in started]
        if r.status == "fallback":
            assert r.reason.startswith("no time to check" if not kinds else "no time to certify")
        else:
            assert r.status == "kept" and kinds == ["screen", "certify"]
        outcomes.add((r.status, len(kinds)))
    assert outcomes == {("fallback", 0), ("fallback", 1), ("kept", 2)}  # no time to screen, to certify; kept


def test_the_first_replan_of_a_size_is_budgeted_from_a_size_measured(plan, monkeypatch, virtual_clock):
    # A zone's first replan (a size never measured: zones) reserves the brake measured without zones
    # instead of braking first, and expects its first QP to take as long as one measured without zones.
    from frpqp.hybrid import replan as replan_module

    monkeypatch.setattr(budget, "_TIMES", {})
    state = _measured(plan, 8.0, 1e-4)
    frpqp.replan(plan, 8.0, state, final=plan.problem.final.p + 1e-3)  # a warm solve without a zone
    frpqp.hybrid.brake.brake(rest_problem(plan, 8.0, np.arange(4), state, None, None, ())[0])
    zone = frpqp.Cylinder(plan.position(18.0)[1], 1.5)
    zoned = rest_problem(plan, 8.0, np.arange(4), state, None, None, [zone])[0]
    assert budget.measured("brake", zoned) is None and budget.measured("warm", zoned) is None
    brakes, firsts = [], []
    original = replan_module.brake
    monkeypatch.setattr(replan_module, "brake", lambda *a, **k: brakes.append(1) or original(*a, **k))

    class Watch(replan_module._Watch):
        def start(self):
            firsts.append((self.expected, self.reserve))
            return super().start()

    monkeypatch.setattr(replan_module, "_Watch", Watch)
    r = frpqp.replan(plan, 8.0, state, obstacles=[zone], deadline=10.0)
    assert r.status == "replanned" and r.solution.certificate.holds
    assert not brakes  # no brake first: its time is estimated
    (expected, reserve), *_ = firsts
    assert expected == pytest.approx(budget.OVER * budget.estimate("warm", zoned)) and expected > 0
    assert reserve > 0


def test_calibrate_measures_every_part_of_the_plan_s_size(plan, monkeypatch):
    from frpqp.hybrid.calibrate import calibrate

    monkeypatch.setattr(budget, "_TIMES", {})
    calibrate(plan)
    got = {(kind, s[3:]) for kind, s in budget._TIMES if s[:3] == (4, 2, plan.problem.K)}
    for zones in (False, True):
        for rest in (False, True):
            for kind in ("brake", "certify", "screen", "warm"):
                assert (kind, (zones, rest)) in got
    with pytest.raises(frpqp.InputError, match="t: expected"):
        calibrate(plan, plan.T)
