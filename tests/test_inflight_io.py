"""Events in documents, on the command line and in the paper's experiment; library legs."""

import json

import numpy as np
import pytest

import frpqp
from frpqp.cli import main
from frpqp.hybrid.events import FormationCommanded, OffPlan, VehicleLeaves, ZoneAppears
from frpqp.hybrid.legs import library_legs
from frpqp.io import DocumentError, dump_events, dump_library, events_from_dict, events_to_dict, load_events
from frpqp.paper.run import paper_library


@pytest.fixture(scope="module")
def library():
    return paper_library()


@pytest.fixture(scope="module")
def legs(library):
    return library_legs(
        library, frpqp.paper.sequence, center=frpqp.paper.center, v_max=frpqp.paper.v_max, a_max=frpqp.paper.a_max
    )


def test_library_legs_are_the_scaled_edges_in_absolute_coordinates(library, legs):
    sols, modes = legs
    assert modes == [
        "reconf:line->diamond",
        "reconf:diamond->wedge",
        "reconf:wedge->rectangle",
        "reconf:rectangle->line",
    ]
    edge = library.entries[("line", "diamond")]
    tau = frpqp.time_scale(edge, frpqp.paper.v_max, frpqp.paper.a_max)
    leg = sols[0]
    assert leg.T == pytest.approx(edge.T / tau)
    s = np.linspace(0.0, 1.0, 41)
    assert np.allclose(leg.position(s * leg.T), edge.position(s * edge.T) + np.asarray(frpqp.paper.center), atol=1e-9)
    assert all(sol.certificate.holds for sol in sols)
    for a, b in zip(sols[:-1], sols[1:], strict=True):  # each leg starts where the one before ends
        assert np.allclose(a.position(a.T), b.position(0.0), atol=1e-9)
    assert np.allclose(sols[0].problem.regions[0].lower, frpqp.paper.region.lower)  # absolute again


def test_events_document_round_trip(tmp_path):
    events = [
        ZoneAppears(3.0, frpqp.Cylinder([1.0, 2.0], 3.0)),
        VehicleLeaves(2.0, 1),
        FormationCommanded(4.0, np.arange(8.0).reshape(4, 2), 12.0, "wedge"),
        OffPlan(0.5, 1.0),
    ]
    path = dump_events(events, 2, tmp_path / "events.json")
    back = load_events(path)
    assert events_to_dict(back, 2) == events_to_dict(events, 2)
    assert isinstance(back[0].obstacle, frpqp.Cylinder) and back[2].name == "wedge"


@pytest.mark.parametrize(
    "mutate, match",
    [
        (lambda d: d["events"][0].update(kind="storm"), r"\$\.events\[0\]\.kind: expected one of"),
        (lambda d: d["events"][0].update(time=-1), r"\$\.events\[0\]\.time: expected seconds >= 0"),
        (lambda d: d["events"][1].pop("vehicle"), r"\$\.events\[1\]\.vehicle: missing required field"),
        (lambda d: d["events"][0]["obstacle"].update(radius=0), r"\$\.events\[0\]\.obstacles\[0\]\.radius"),
        (lambda d: d.update(format="frpqp.problem"), r"\$\.format: expected 'frpqp.events'"),
    ],
)
def test_bad_events_documents_name_the_field(mutate, match):
    doc = events_to_dict([ZoneAppears(3.0, frpqp.Cylinder([1.0, 2.0], 3.0)), VehicleLeaves(2.0, 1)], 2)
    doc = json.loads(json.dumps(doc))
    mutate(doc)
    with pytest.raises(DocumentError, match=match):
        events_from_dict(doc)


def _zone_on_the_first_leg(sols):
    """A vehicle's path at mid-leg, known from 30 % of the leg, clear of every formation's positions."""
    leg = sols[0]
    ends = np.concatenate([s.problem.final.p for s in sols] + [leg.problem.initial.p])
    for f in (0.6, 0.4, 0.5):
        for center in leg.position(f * leg.T)[::-1]:  # the virtual vehicles first
            if np.min(np.linalg.norm(ends - center, axis=1)) > 5.0:
                return center, 0.3 * leg.T
    raise AssertionError("no vehicle's mid-leg point is clear of the formations")


@pytest.mark.slow
def test_paper_experiment_with_a_pop_up_zone(legs):
    center, t_zone = _zone_on_the_first_leg(legs[0])
    events = [ZoneAppears(t_zone, frpqp.Cylinder(center, 2.0))]
    flown = frpqp.paper.experiment(events=events, replan_hz=10, replan_from="reference", deadline=float("inf"))
    blind = frpqp.paper.experiment(events=events, replan=False)
    assert flown.incursions == 0 and flown.min_clearance >= 0
    assert blind.incursions >= 1
    assert set(flown.statuses()) <= {"kept", "replanned", "fallback"}
    assert flown.min_separation >= flown.eps - flown.tracking_bound
    switches = [e.message for e in flown.log if e.kind == "switch"]
    assert "-> reconf:rectangle->line" in switches and switches[-1] == "reconf:rectangle->line -> keep:line"


def test_cli_simulate_with_events(library, legs, tmp_path, capsys):
    lib_path = dump_library(library, tmp_path / "lib.json")
    sols, _ = legs
    # the CLI's legs are the library's (no limits stored: tau = 1), the zone on vehicle 3's mid-path
    leg, _ = library_legs(library, ["line", "diamond"])
    center = leg[0].position(0.5 * leg[0].T)[3]
    zone = f"cylinder:{0.3 * leg[0].T:g}:{center[0]:.6f},{center[1]:.6f}:2"
    out = tmp_path / "replans.json"
    argv = ["simulate", str(lib_path), "--sequence", "line", "diamond", "--event", zone, "--hold", "1"]
    code = main(argv + ["--replan-hz", "5", "--deadline", "inf", "--dt", "0.05", "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 0, err
    assert "0 incursions" in err and "replans (" in err
    doc = json.loads(out.read_text())
    assert doc["format"] == "frpqp.inflight"
    (run,) = doc["runs"]
    assert run["incursions"] == 0 and any(r["status"] == "replanned" for r in run["replans"])
    assert main(argv + ["--no-replan", "--dt", "0.05"]) == 1  # straight through the zone
    assert "1 incursions" in capsys.readouterr().err


@pytest.mark.parametrize(
    "extra, match",
    [
        (["--event", "storm:1"], "--event: 'storm:1' is not"),
        (["--event", "leave:1:9"], r"events\[0\]: vehicle: expected an index in 0..3"),
        (["--event", "formation:1:hexagon"], "unknown formation 'hexagon'"),
        (["--event", "zone:x:1,2:3"], "--event 'zone:x:1,2:3'"),
        (["--replan-hz", "0"], "--replan-hz: expected a positive rate"),
        (["--event", "leave:1:2", "--communication", "async"], "--communication: a flight that replans"),
    ],
)
def test_cli_bad_events_exit_2_one_line(library, tmp_path, capsys, extra, match):
    lib_path = dump_library(library, tmp_path / "lib.json")
    assert main(["simulate", str(lib_path), "--sequence", "line", "diamond"] + extra) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert pytest.importorskip("re").search(match, err), err
