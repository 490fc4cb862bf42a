"""Flights that replan: pop-up zones avoided (entered without replanning), vehicles that leave, new goals, off plan."""

import numpy as np
import pytest

import frpqp
from frpqp.errors import InputError
from frpqp.hybrid.events import FormationCommanded, OffPlan, VehicleLeaves, ZoneAppears, check_events
from frpqp.hybrid.inflight import simulate_inflight
from frpqp.hybrid.tracking import Wind

NO_DEADLINE = float("inf")  # tests do not depend on the machine's speed: no replan is cut short


@pytest.fixture(scope="module")
def plan():
    return frpqp.solve_problem(frpqp.paper.problem("line", "diamond"))


@pytest.fixture(scope="module")
def zone(plan):
    return frpqp.Cylinder(plan.position(18.0)[1], 1.5)


def test_pop_up_zone_avoided_with_replanning_entered_without(plan, zone):
    events = [ZoneAppears(8.0, zone)]
    flown = simulate_inflight(plan, events, deadline=NO_DEADLINE, dt=0.05, replan_hz=5)
    blind = simulate_inflight(plan, events, replan=False, dt=0.05)
    assert flown.incursions == 0
    assert flown.min_clearance >= 0
    assert blind.incursions >= 1
    assert blind.min_clearance < -1.0  # straight through it
    statuses = flown.statuses()
    assert set(statuses) <= {"kept", "replanned", "fallback"}
    assert statuses.get("replanned", 0) >= 1  # the zone was answered
    first = next(r for r in flown.replans if r.time >= 8.0)
    assert first.trigger == "event" and first.status == "replanned" and first.clearance >= 0
    assert flown.min_separation >= flown.eps - flown.tracking_bound
    # the flight ends where the plan does
    assert np.max(np.abs(flown.actual[-1] - plan.problem.final.p)) < 0.05
    kinds = {e.kind for e in flown.log}
    assert {"event", "replan", "switch"} <= kinds
    assert any(e.kind == "incursion" for e in blind.log)


def test_replans_at_the_rate_from_the_tracked_states(plan):
    run = simulate_inflight(plan, [], deadline=NO_DEADLINE, dt=0.02, replan_hz=10, hold=0.0)
    times = np.array([r.time for r in run.replans])
    assert np.allclose(np.diff(times), 0.1)  # every 0.1 s while the plan runs
    assert times[-1] < plan.T and times[-1] > plan.T - 0.2
    # Tracking without wind: the rest of the plan is kept, save where the plan's margin (eps * 1e-5 on
    # a converged plan) is smaller than what correcting it to the tracked state moves it: then a
    # replan, and only for that (nothing else changed).
    statuses = [r.status for r in run.replans]
    assert set(statuses) <= {"kept", "replanned"} and statuses.count("kept") >= 0.95 * len(statuses)
    assert all("apart" in r.reason for r in run.replans if r.status == "replanned")
    assert all(np.isfinite(r.latency) and r.latency > 0 for r in run.replans)
    assert all(r.min_separation >= plan.problem.eps for r in run.replans)


def test_a_vehicle_leaves(plan):
    run = simulate_inflight(plan, [VehicleLeaves(10.0, 2)], deadline=NO_DEADLINE, dt=0.05, replan_hz=5)
    after = run.t > 10.0
    assert np.all(np.isnan(run.actual[after, 2]))
    assert np.all(np.isfinite(run.actual[after][:, [0, 1, 3]]))
    assert np.max(np.abs(run.actual[-1, [0, 1, 3]] - plan.problem.final.p[[0, 1, 3]])) < 0.05
    assert set(run.statuses()) <= {"kept", "replanned"}


def test_new_formation_commanded_mid_reconfiguration(plan):
    wedge = frpqp.paper.formation_set()["wedge"].offsets + np.asarray(frpqp.paper.center)
    run = simulate_inflight(
        plan, [FormationCommanded(12.0, wedge, T=20.0, name="wedge")], deadline=NO_DEADLINE, dt=0.05, replan_hz=5
    )
    assert np.max(np.abs(run.actual[-1] - wedge)) < 0.05
    assert run.t[-1] >= 12.0 + 20.0
    first = next(r for r in run.replans if r.time >= 12.0)
    assert first.status == "replanned" and first.trigger == "event"
    assert run.min_separation >= run.eps - run.tracking_bound


def test_off_plan_vehicle_triggers_a_replan_from_its_state(plan):
    gust = [Wind((0,), np.array([0.3, -0.2]), start=5.0, stop=9.0)]
    omega = np.full(4, 10 * np.pi)
    omega[0] = 1.0  # the real helicopter's slow loop
    run = simulate_inflight(
        plan,
        [OffPlan(0.3)],
        replan_from="reference",
        wind=gust,
        omega_n=omega,
        deadline=NO_DEADLINE,
        dt=0.05,
        replan_hz=5,
    )
    off = [r for r in run.replans if r.trigger == "off-plan"]
    assert off and all(r.status in ("replanned", "kept", "fallback") for r in off)
    assert off[0].time > 5.0
    assert run.min_separation >= run.eps - run.tracking_bound


def test_bad_input(plan, zone):
    with pytest.raises(InputError, match="replan_hz"):
        simulate_inflight(plan, replan_hz=0)
    with pytest.raises(InputError, match="replan_from"):
        simulate_inflight(plan, replan_from="guess")
    with pytest.raises(InputError, match=r"events\[0\]: expected a ZoneAppears"):
        check_events(["zone"], 4, 2)
    with pytest.raises(InputError, match=r"events\[0\]: vehicle: expected an index"):
        check_events([VehicleLeaves(1.0, 7)], 4, 2)
    with pytest.raises(InputError, match=r"events\[0\]: final: expected shape"):
        check_events([FormationCommanded(1.0, np.zeros((3, 2)))], 4, 2)
    with pytest.raises(InputError, match="time: expected seconds"):
        ZoneAppears(-1.0, zone)
    with pytest.raises(InputError, match="tolerance"):
        OffPlan(0.0)
    assert [e.time for e in check_events([ZoneAppears(5.0, zone), VehicleLeaves(1.0, 0)], 4, 2)] == [1.0, 5.0]


def test_the_figure_is_written(plan, zone, tmp_path):
    pytest.importorskip("matplotlib")
    from frpqp.viz.inflight import plot_inflight

    events = [ZoneAppears(8.0, zone)]
    flown = simulate_inflight(plan, events, deadline=NO_DEADLINE, dt=0.1, replan_hz=2)
    blind = simulate_inflight(plan, events, replan=False, dt=0.1)
    out = plot_inflight(flown, tmp_path / "flight.png", compare=blind)
    assert out.stat().st_size > 10_000
    with pytest.raises(InputError, match="run: expected an InflightRun"):
        plot_inflight(plan, tmp_path / "x.png")


def test_no_time_to_replan_brakes_and_holds_short_of_the_zone(plan, zone):
    # no time at all: the zone's replan is a brake and hold (certified), and so is every later one
    run = simulate_inflight(plan, [ZoneAppears(8.0, zone)], deadline=0.0, dt=0.05, replan_hz=5)
    statuses = run.statuses()
    assert statuses.get("fallback", 0) >= 1 and set(statuses) <= {"kept", "fallback"}
    assert run.incursions == 0 and run.min_clearance > 0
    assert run.min_separation >= run.eps - run.tracking_bound
    late = run.actual[run.t > 25.0]
    assert np.max(np.ptp(late, axis=0)) < 1e-2  # at rest: holding
    # Two brakes: the first replan that has a check to make (the rest of the plan from the measured
    # state: no time for it), and the zone's, which the first did not know. A held replan that finds
    # no plan keeps the brake it flies.
    fallbacks = [r for r in run.replans if r.status == "fallback"]
    assert len(fallbacks) == 2 and fallbacks[1].trigger == "event" and fallbacks[1].time == pytest.approx(8.0)
    assert all(r.reason.startswith("no time to check") for r in fallbacks)
    assert any(r.reason.startswith("braking already") for r in run.replans)


def test_a_held_group_replans_to_its_goal(plan, zone):
    # an event's replan while braking gets ten periods; held at rest, one period each, a longer solve
    # going on over the next replans
    from frpqp.hybrid import inflight

    flight = inflight._Flight([plan], (), True, 0.0, 0.0, None, ["leg 0"], {}, "measured")
    flight.braking = True
    assert flight._deadline() == 0.0
    flight.deadline = 0.1
    assert flight._deadline() == pytest.approx(1.0)
    assert flight._deadline(held=True) == pytest.approx(0.1)
    flight.braking = False
    assert flight._deadline() == pytest.approx(0.1)


def test_a_held_group_s_solve_goes_on_over_its_replans(plan, zone, monkeypatch):
    # held at rest after a brake, with a zone on the way to the goal: the solve, paused after every QP,
    # goes on one QP per rate replan (each "kept": the brake holds) until its plan is flown
    import math
    from dataclasses import replace

    from frpqp.hybrid import inflight
    from frpqp.hybrid import replan as replan_module
    from frpqp.hybrid.brake import brake
    from frpqp.hybrid.sliced import Sliced

    monkeypatch.setattr(
        replan_module, "Sliced", lambda solve: Sliced(lambda pause: solve(lambda step: pause(math.inf)))
    )
    t_brake = 10.0
    stop = brake(replace(plan.tail(t_brake).problem, obstacles=(zone,)), a_ref=0.5)
    assert stop is not None
    flight = inflight._Flight([plan], (), True, 60.0, 2.0, None, ["leg 0"], {}, "measured")
    flight.ref, flight.t0, flight.braking, flight.on_mission = stop, 0.0, True, False
    flight.resume = (plan, t_brake, flight.rows)
    flight.zones = [(0.0, zone)]
    t = stop.T + 0.1
    for k in range(40):
        p, v, a = flight.reference(t, 4, plan.position(0.0))
        flight.step(k, t, p, v, True)
        if not flight.braking:
            break
        t += 0.2
    statuses = [r.status for r in flight.replans]
    assert statuses[-1] == "replanned" and set(statuses[:-1]) == {"kept"} and len(statuses) > 2
    assert all(r.reason.startswith("braking already") for r in flight.replans[:-1])
    assert flight.pending is None
    sol = flight.ref
    assert sol.certificate.holds and sol.certificate.obstacle_clearance >= 0
    assert (
        np.abs(sol.position(0.0) - p).max() < 1e-9 and np.abs(sol.position(sol.T) - plan.problem.final.p).max() < 1e-9
    )


def test_the_default_deadline_is_half_a_period(plan, monkeypatch):
    # a policy (DEADLINE_SHARE, its cost measured in bench_replan): the flight's replans get half a period
    from frpqp.hybrid import inflight

    class Made(Exception):
        pass

    def flight(*args, **kwargs):
        raise Made(args[3])  # the deadline the flight is made with

    monkeypatch.setattr(inflight, "_Flight", flight)
    for hz, deadline, want in ((10.0, None, 0.05), (4.0, None, 0.125), (10.0, 0.2, 0.2)):
        with pytest.raises(Made) as made:
            simulate_inflight(plan, [], replan_hz=hz, deadline=deadline)
        assert made.value.args[0] == pytest.approx(want)
