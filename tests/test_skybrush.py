"""The Skybrush export, read, played and encoded by Skybrush's own show code.

Every check goes through skybrush-io/skybrush-server's code as it is, quoted in
``tests/_skybrush_server.py`` (commit 254ccc05, ``src/flockwave/server/show/``):

- ``trajectory.py`` ``TrajectorySpecification`` reads a drone's trajectory from
  ``show.json`` (version 1 only; ``iter_segments`` rounds every duration to the
  millisecond and refuses time that stands still or goes back);
- ``player.py`` ``TrajectoryPlayer.position_at`` gives the drone's position at a time
  (de Casteljau on the segment's Bezier control points);
- ``formats.py`` ``SkybrushBinaryShowFile.add_trajectory`` encodes it for the drones
  (``SegmentEncoder``: millimetre coordinates, ``floor(duration * 1000)`` ms a
  segment, Bezier curves of 1, 2, 3 or 7 points past the start only).

Every drone's position from that code is within the error the file states of
frpqp's own position, and every trajectory encodes, each segment to the
millisecond it lasts.
"""

from __future__ import annotations

import asyncio
import json
import os
import stat
import struct
import zipfile

import numpy as np
import pytest
from _skybrush_server import (
    SegmentEncoder,
    SkybrushBinaryFormatBlockType,
    SkybrushBinaryShowFile,
    TrajectoryPlayer,
    TrajectorySpecification,
)
from _standin import paper_solution
from hypothesis import given
from hypothesis import strategies as st

import frpqp
import frpqp.io.skybrush as skybrush
from frpqp.cli import main
from frpqp.errors import InputError
from frpqp.io import dump_library, dump_solution
from frpqp.io.skybrush import export_skybrush
from frpqp.paper.run import paper_library
from frpqp.swarm import random_transition


def read_show(path):
    with zipfile.ZipFile(path) as zf:
        assert zf.namelist() == ["show.json"]
        return json.loads(zf.read("show.json"))


def play(show, times):
    """Positions (N, M, 3) from Skybrush's player, drone by drone."""
    out = []
    for drone in show["swarm"]["drones"]:
        player = TrajectoryPlayer(TrajectorySpecification(drone["settings"]["trajectory"]))
        out.append([player.position_at(float(t)) for t in times])
    return np.array(out)


def show_times(show, n=400):
    """A dense grid over the show, every keypoint, and a time past the end."""
    points = show["swarm"]["drones"][0]["settings"]["trajectory"]["points"]
    end = points[-1][0]
    keys = [p[0] for p in points]
    return np.unique(np.concatenate([np.linspace(0.0, end, n), keys, [end + 1.0]]))


def encode_all(show):
    """Encode every trajectory as the server does for the drones; check every segment keeps its milliseconds."""
    specs = [TrajectorySpecification(d["settings"]["trajectory"]) for d in show["swarm"]["drones"]]

    async def build():
        f = SkybrushBinaryShowFile.create_in_memory()
        for spec in specs:
            await f.add_trajectory(spec)
        await f.finalize()
        return f, await f.read_all_blocks()

    _, blocks = asyncio.run(build())
    assert [b.type for b in blocks] == [SkybrushBinaryFormatBlockType.TRAJECTORY] * len(specs)
    for spec in specs:
        encoder = SegmentEncoder(spec.propose_scaling_factor())
        total_ms = 0
        for seg in spec.iter_segments(max_length=65, absolute=True):
            _, ms = struct.unpack_from("<BH", encoder.encode_segment(seg))
            assert ms == round(seg.duration * 1000)  # floor(duration * 1000) loses none
            total_ms += ms
        assert total_ms == round(spec.duration * 1000)
    return blocks


# --------------------------------------------------------------------------- a solution


@pytest.fixture(scope="module")
def swarm_solution():
    start, goal = random_transition(24, density=5.0, seed=3)
    return frpqp.solve(start, goal, T=10.0, eps=0.35, K=6, assign=True)


def test_a_3d_transition_plays_in_skybrush_within_the_stated_error(tmp_path, swarm_solution):
    sol = swarm_solution
    offset = np.array([5.0, -3.0, 10.0])
    res = export_skybrush(sol, tmp_path / "show.skyc", tau=0.8, offset=offset, tol=1e-3)
    show = read_show(res.path)
    assert show == res.show
    meta = show["meta"]["frpqp"]
    (seg,) = res.segments
    assert seg.n_pieces >= 2  # degree 8: refit in several degree-7 segments
    assert seg.duration == 12.5 and seg.tau == pytest.approx(0.8)
    times = show_times(show)
    got = play(show, times)
    want = offset + sol.position(np.clip(times * seg.tau, 0.0, sol.T)).transpose(1, 0, 2)
    err = np.max(np.linalg.norm(got - want, axis=-1), axis=1)
    stated = np.array(meta["max_position_error_by_drone"])
    assert np.all(err <= stated + 1e-12), (err - stated).max()
    assert meta["max_position_error"] <= 1e-3 and meta["tolerance"] == 1e-3
    # the error is real: the player is not exact, and a tenth of the stated bound is exceeded somewhere
    assert err.max() > 0.1 * stated.max() > 0
    # every drone has six control points per segment, keypoints on the millisecond grid
    for drone in show["swarm"]["drones"]:
        pts = drone["settings"]["trajectory"]["points"]
        assert pts[0][2] == [] and all(len(p[2]) == 6 for p in pts[1:])
        assert all(round(p[0] * 1000) == p[0] * 1000 or abs(round(p[0], 3) - p[0]) < 1e-12 for p in pts)
    assert len(encode_all(show)) == sol.n_vehicles


def test_the_metadata_states_separation_and_what_is_not_covered(tmp_path, swarm_solution):
    sol = swarm_solution
    res = export_skybrush(sol, tmp_path / "show.skyc", offset=[0, 0, 10], title="rho 5")
    show = read_show(res.path)
    meta = show["meta"]
    assert meta["title"] == "rho 5" and meta["segments"] == {"show": [0.0, 10.0]}  # no takeoff, no landing
    sep = meta["frpqp"]["separation"]
    cert = sol.certificate.min_separation
    assert sep["certified_min_separation"] == pytest.approx(cert) and cert >= 0.35
    assert sep["flown_min_separation_at_least"] == pytest.approx(cert - 2 * meta["frpqp"]["max_position_error"])
    enc = meta["frpqp"]["binary_encoding"]
    assert enc["scale_mm"] == [1] * sol.n_vehicles  # within 32.767 m of the origin
    assert sep["onboard_min_separation_at_least"] < sep["flown_min_separation_at_least"]
    assert show["settings"]["validation"]["minDistance"] == pytest.approx(0.35)
    assert any("take-off" in s for s in meta["frpqp"]["not_covered"])
    assert any("landing" in s for s in meta["frpqp"]["not_covered"])
    assert meta["frpqp"]["certified"] is True
    # the flown separation, by Skybrush's player, is at least what the file says
    times = np.linspace(0.0, 10.0, 201)
    p = play(show, times)  # (N, M, 3)
    d = np.linalg.norm(p[:, None] - p[None, :], axis=-1)
    d[np.arange(sol.n_vehicles), np.arange(sol.n_vehicles)] = np.inf
    assert d.min() >= sep["flown_min_separation_at_least"]
    assert meta["frpqp"]["lowest_z"] > 0
    assert stat.S_IMODE(os.stat(res.path).st_mode) == 0o666 & ~_umask()


def _umask():
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def test_a_2d_paper_solution_is_exact_in_one_segment_at_its_altitude(tmp_path):
    sol = paper_solution("line", "diamond")  # K = 4: degree 6, exact in one degree-7 segment
    res = export_skybrush(sol, tmp_path / "paper.skyc", altitude=12.0, scale=0.1, names=frpqp.paper.vehicles)
    show = read_show(res.path)
    assert [d["settings"]["name"] for d in show["swarm"]["drones"]] == list(frpqp.paper.vehicles)
    assert res.segments[0].n_pieces == 1 and res.max_error.max() < 2e-6
    times = show_times(show)
    got = play(show, times)
    xy = 0.1 * sol.position(np.clip(times, 0.0, sol.T)).transpose(1, 0, 2)
    want = np.concatenate([xy, np.full(xy.shape[:-1] + (1,), 12.0)], axis=-1)
    err = np.max(np.linalg.norm(got - want, axis=-1), axis=1)
    assert np.all(err <= res.max_error + 1e-12)
    encode_all(show)


def test_more_drones_than_skybrush_live_loads_warns(tmp_path, swarm_solution, monkeypatch):
    monkeypatch.setattr(skybrush, "MAX_LIVE_DRONES", 10)
    with pytest.warns(UserWarning, match="Skybrush Live loads at most 10"):
        export_skybrush(swarm_solution, tmp_path / "big.skyc", offset=[0, 0, 10])


# --------------------------------------------------------------------------- a library sequence


@pytest.fixture(scope="module")
def lib():
    return paper_library(workers=1)


def test_a_library_sequence_plays_with_holds(tmp_path, lib):
    center = np.asarray(lib.params["center"])
    res = export_skybrush(
        lib, tmp_path / "seq.skyc", sequence=["line", "diamond", "wedge"], hold=2.5, tau=0.9, altitude=8.0
    )
    show = read_show(res.path)
    kinds = [(s.kind, s.name) for s in res.segments]
    assert kinds == [("edge", "line->diamond"), ("hold", "diamond"), ("edge", "diamond->wedge")]

    def want(t):
        out = []
        for s in res.segments:
            if s.start <= t <= s.start + s.duration:
                if s.kind == "hold":
                    xy = center + lib.formations[s.name].offsets
                else:
                    rec = lib.entries[tuple(s.name.split("->"))]
                    xy = center + rec.position(min((t - s.start) * s.tau, rec.T))
                out = np.concatenate([xy, np.full((xy.shape[0], 1), 8.0)], axis=1)
                break
        return out

    times = show_times(show)
    times = times[times <= res.duration]
    got = play(show, times)
    ref = np.stack([want(t) for t in times], axis=1)
    err = np.max(np.linalg.norm(got - ref, axis=-1), axis=1)
    assert np.all(err <= res.max_error + 1e-12)
    # the hold is one constant segment: no control points, the diamond
    pts = show["swarm"]["drones"][0]["settings"]["trajectory"]["points"]
    holds = [p for p in pts[1:] if p[2] == []]
    assert len(holds) == 1 and holds[0][0] == pytest.approx(res.segments[1].start + 2.5)
    encode_all(show)


def test_cli_exports_a_solution_and_a_library(tmp_path, lib, capsys, swarm_solution):
    sol_path = dump_solution(swarm_solution, tmp_path / "sol.json")
    code = main(["export", "skybrush", str(sol_path), "-o", str(tmp_path / "a.skyc"), "--offset", "0", "0", "10"])
    err = capsys.readouterr().err
    assert code == 0, err
    assert "24 drones, 10 s" in err and "take-off and landing not included" in err
    assert len(read_show(tmp_path / "a.skyc")["swarm"]["drones"]) == 24
    lib_path = dump_library(lib, tmp_path / "lib.json")
    args = ["export", "skybrush", str(lib_path), "--sequence", "line", "diamond", "--altitude", "5"]
    code = main([*args, "-o", str(tmp_path / "b.skyc")])
    err = capsys.readouterr().err
    assert code == 0, err
    assert read_show(tmp_path / "b.skyc")["meta"]["frpqp"]["sequence"] == ["line", "diamond"]
    code = main(["export", "skybrush", str(lib_path), "-o", str(tmp_path / "c.skyc")])
    err = capsys.readouterr().err
    assert code == 2 and "is a library: give --sequence" in err and len(err.strip().splitlines()) == 1
    code = main(["export", "skybrush", str(sol_path), "--hold", "2", "-o", str(tmp_path / "d.skyc")])
    err = capsys.readouterr().err
    assert code == 2 and "only for a library document" in err


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"tol": 0.0}, "tol"),
        ({"tau": -1.0}, "tau"),
        ({"names": ["a"]}, "names: expected 24 names"),
        ({"sequence": ["line", "diamond"]}, "only for a library"),
        ({"altitude": 3.0}, "altitude: only for 2-D"),
    ],
)
def test_bad_arguments(tmp_path, swarm_solution, kwargs, match):
    with pytest.raises(InputError, match=match):
        export_skybrush(swarm_solution, tmp_path / "x.skyc", **kwargs)
    assert not (tmp_path / "x.skyc").exists()


def test_a_library_needs_a_sequence(tmp_path, lib):
    with pytest.raises(InputError, match="sequence: a library needs"):
        export_skybrush(lib, tmp_path / "x.skyc")


NOT_KEPT = {1001, 1003, 4063, 64002}  # durations (ms) Skybrush's encoder floors one short


def test_the_durations_the_encoder_floors():
    assert all(int(np.floor(round(x / 1000.0, 3) * 1000.0)) == x - 1 for x in NOT_KEPT)
    for total in NOT_KEPT:  # one segment would lose a millisecond: two are written
        b = skybrush._breaks_ms(total, 1)
        assert len(b) == 3 and all(skybrush._encodable(y - x) for x, y in zip(b[:-1], b[1:], strict=True))


@given(total=st.integers(1, 200_000), m=st.integers(1, 40))
def test_breakpoints_are_kept_exactly_by_skybrushs_encoder(total, m):
    if total < 3 * m:
        return
    b = skybrush._breaks_ms(total, m)
    kept = skybrush._encodable(total)
    assert b[0] == 0 and b[-1] == total and len(b) == m + 1 + (m == 1 and not kept)
    d = np.diff(b)
    assert np.all(d > 0)
    # the encoder's own arithmetic: floor(round(dt, 3) * 1000)
    assert all(int(np.floor(round(x / 1000.0, 3) * 1000.0)) == x for x in d)
