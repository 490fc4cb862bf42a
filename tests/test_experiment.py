"""The Checks of issue 4 on the paper's experiment (sync and async, at dt = 0.05 s to keep them quick)."""

import numpy as np
import pytest

from frpqp import paper
from frpqp.hybrid.automaton import keep_mode
from frpqp.hybrid.controller import scaled_limits
from frpqp.paper.run import BALL_RADIUS, paper_library

pytestmark = pytest.mark.slow  # seconds each; make test-fast skips them

VISITED = [
    "keep:line",
    "reconf:line->diamond",
    "keep:diamond",
    "reconf:diamond->wedge",
    "keep:wedge",
    "reconf:wedge->rectangle",
    "keep:rectangle",
    "reconf:rectangle->line",
    "keep:line",
]


@pytest.fixture(scope="module")
def library():
    return paper_library()


@pytest.fixture(scope="module")
def sync(library):
    return paper.experiment(seed=0, library=library, dt=0.05, hold=2.0)


@pytest.fixture(scope="module")
def asyncs(library):
    return [
        paper.experiment(seed=s, communication="async", library=library, dt=0.05, hold=2.0, loss=0.3, delay=(0.05, 0.3))
        for s in (1, 2)
    ]


def _target(mode):
    return mode.split("->")[-1] if mode.startswith("reconf:") else mode.split(":")[1]


def test_visits_the_sequence_and_ends_keeping_line(sync):
    assert sync.status == "completed"
    assert sync.modes == VISITED
    assert sync.modes[-1] == keep_mode("line")
    assert [s[1:] for s in sync.switches] == list(zip(VISITED[:-1], VISITED[1:], strict=True))
    assert sync.desired.shape == sync.actual.shape == (len(sync.t), 4, 2)


def check_switches(log):
    switches = [e for e in log if e.kind in ("switch", "vehicle-switch")]
    assert switches
    for e in switches:
        assert e.command == _target(e.to_mode), e  # the command is present
        assert all(d < r for d, r in zip(e.distance, e.radius, strict=True)), e  # every delta in its ball


def test_every_switch_has_its_command_and_every_delta_in_its_ball(sync):
    check_switches(sync.log)


def test_time_scaled_references_never_exceed_the_limits_certified(sync):
    assert set(sync.taus) == set(paper.reconfigurations())
    for edge, tau in sync.taus.items():
        speed, accel = scaled_limits(sync.library[edge], tau)  # exact maxima, not samples
        assert speed <= paper.v_max * (1 + 1e-9) and accel <= paper.a_max * (1 + 1e-9), edge
        assert max(speed / paper.v_max, accel / paper.a_max) == pytest.approx(1.0, rel=1e-9)


def test_virtual_vehicles_track_within_1e_3(sync):
    err = np.linalg.norm(sync.actual - sync.desired, axis=-1)
    assert err[:, 1:].max() < 1e-3
    assert err[:, 0].max() > 0.05  # the wind shows in UAV1's track


def test_uav1_stays_in_its_rectangle_plus_its_error_bound(sync):
    lo, hi = paper.region.lower - BALL_RADIUS[0], paper.region.upper + BALL_RADIUS[0]
    p = sync.actual[:, 0]
    outside = np.any((p < lo) | (p > hi), axis=1)
    violated = [e for e in sync.log if e.kind == "invariant-violated" and e.vehicle == 0]
    assert not outside.any() or violated
    # The references themselves stay inside the rectangle (certified by the solver's region bound).
    assert np.all(sync.desired[:, 0] >= paper.region.lower - 1e-9)
    assert np.all(sync.desired[:, 0] <= paper.region.upper + 1e-9)


def test_async_runs_complete_or_stop_in_a_keeping_mode_with_a_reason(asyncs):
    for rec in asyncs:
        assert rec.status in ("completed", "stopped")
        if rec.status == "completed":
            assert rec.modes == VISITED
        else:
            assert rec.modes[-1].startswith("keep:")
            assert any(e.kind == "stopped" and e.message for e in rec.log)
        check_switches(rec.log)  # no vehicle ever switches while one is outside its ball
        err = np.linalg.norm(rec.actual - rec.desired, axis=-1)
        assert err[:, 1:].max() < 1e-3


def test_async_with_every_message_lost_stops_in_keep_line(library):
    rec = paper.experiment(communication="async", library=library, dt=0.05, hold=1.0, loss=1.0, timeout=3.0)
    assert rec.status == "stopped"
    assert rec.modes == ["keep:line"]
    stop = [e for e in rec.log if e.kind == "stopped"]
    assert len(stop) == 1 and "keep:line" in stop[0].message and "messages lost or late" in stop[0].message
    assert not [e for e in rec.log if e.kind in ("switch", "vehicle-switch")]


def test_figures_are_written(sync, tmp_path):
    pytest.importorskip("matplotlib")
    from frpqp.paper.figures import all_figures

    paths = all_figures(sync, tmp_path)
    assert [p.name for p in paths] == ["figure5_sync.png", "figure6_sync.png", "automaton_sync.png"]
    assert all(p.stat().st_size > 10_000 for p in paths)


def test_state_diagrams_of_sync_and_async_runs_differ(sync, tmp_path):
    pytest.importorskip("matplotlib")
    from frpqp.paper.figures import state_diagram

    other = paper.experiment(seed=0, communication="async", library=sync.library)
    a = state_diagram(sync, tmp_path / "a.png").read_bytes()
    b = state_diagram(other, tmp_path / "b.png").read_bytes()
    assert a != b


def test_figure6_panels_are_the_same_size(sync):
    pytest.importorskip("matplotlib")
    from frpqp.paper.figures import _figure6

    fig = _figure6(sync)
    fig.canvas.draw()
    boxes = [ax.get_position() for ax in fig.axes if ax.axison]
    assert len(boxes) == 4
    widths, heights = {round(b.width, 6) for b in boxes}, {round(b.height, 6) for b in boxes}
    assert len(widths) == 1 and len(heights) == 1, (widths, heights)


@pytest.mark.slow
def test_paper_without_matplotlib_is_an_install_hint(sync, tmp_path, monkeypatch, capsys):
    import sys

    from frpqp.cli import main
    from frpqp.io import dump_library

    lib = dump_library(sync.library, tmp_path / "lib.json")
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import matplotlib now raises ImportError
    code = main(
        ["--no-progress", "paper", "-o", str(tmp_path / "out"), "--library", str(lib), "--communication", "sync"]
    )
    err = capsys.readouterr().err
    assert code == 2, err
    assert "pip install 'frpqp[plot]'" in err and "internal error" not in err
