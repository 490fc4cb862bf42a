"""The Crazyswarm export, loaded exactly as Crazyswarm and Crazyswarm2 load it.

The reader below reproduces ``uav_trajectory.py`` of both projects, as it is (no
forgiving changes), and every check goes through it:

- Crazyswarm, USC-ACTLab/crazyswarm, ``ros_ws/src/crazyswarm/scripts/uav_trajectory.py``
  (commit beb05492), ``Trajectory.loadcsv``::

      data = np.loadtxt(filename, delimiter=",", skiprows=1, usecols=range(33))
      self.polynomials = [Polynomial4D(row[0], row[1:9], row[9:17], row[17:25], row[25:33]) for row in data]
      self.duration = np.sum(data[:,0])

  and ``Trajectory.eval``, which walks the pieces with ``if t < current_t + p.duration:``
  (so it returns None at exactly ``t == duration``).
- Crazyswarm2, IMRCLab/crazyswarm2, ``crazyflie_py/crazyflie_py/uav_trajectory.py``
  (commit f6154e2d): the same ``np.loadtxt(filename, delimiter=',', skiprows=1,
  usecols=range(33))`` (no ``ndmin``), and ``if t <= current_t + p.duration:``.
- Both: ``Polynomial.eval`` is Horner's rule from the highest coefficient
  (``x = x * t + self.p[len(self.p) - 1 - i]``, ``assert t >= 0``),
  ``Polynomial.derivative`` is ``[(i+1) * self.p[i+1] for i in range(0, len(self.p) - 1)]``,
  and ``Polynomial4D.eval`` gives pos, vel, acc (first and second derivatives), yaw
  and omega (from the jerk and the thrust direction, ``normalize`` asserting a
  non-zero norm).

With one data row, ``np.loadtxt`` returns a 1-D array, iterating over it gives
scalars and ``row[0]`` raises ``IndexError``: frpqp never writes fewer than two rows.

The memory is counted with cflib's own packing (``cflib.crazyflie.mem.trajectory_memory``:
``TrajectoryMemory.write_data`` over ``Poly4D.pack``, ``struct.pack('<ffffffff', ...)``
four times and ``struct.pack('<f', duration)``), the path Crazyswarm2's cflib server
uploads through.
"""

from __future__ import annotations

import json
import struct
import sys

import numpy as np
import pytest
from _standin import paper_solution

import frpqp.paper as paper
from frpqp.cli import main
from frpqp.errors import InputError
from frpqp.hybrid.library import build_library
from frpqp.io import ExportError, export_crazyswarm, export_crazyswarm_sequence, read_crazyswarm_csv
from frpqp.io.memory import pack_trajectory
from frpqp.io.pieces import CRAZYSWARM_HEADER, MAX_PIECES, POLY4D_BYTES, TRAJECTORY_MEMORY_SIZE
from frpqp.io.sequence import crazyswarm_sequence_pieces
from frpqp.paper.run import paper_library

# --------------------------------------------------------------------------- the real loader, as it is


class Polynomial:
    """``uav_trajectory.Polynomial``: ascending coefficients ``p``."""

    def __init__(self, p):
        self.p = p

    def eval(self, t):  # noqa: A003 - the loader's name
        assert t >= 0
        x = 0.0
        for i in range(0, len(self.p)):
            x = x * t + self.p[len(self.p) - 1 - i]
        return x

    def derivative(self):
        return Polynomial([(i + 1) * self.p[i + 1] for i in range(0, len(self.p) - 1)])


def normalize(v):
    norm = np.linalg.norm(v)
    assert norm > 0
    return v / norm


class Output:
    """``uav_trajectory.TrajectoryOutput``."""

    pos = vel = acc = omega = yaw = None


class Polynomial4D:
    """``uav_trajectory.Polynomial4D``: one piece of x, y, z, yaw and its duration."""

    def __init__(self, duration, px, py, pz, pyaw):
        self.duration = duration
        self.px = Polynomial(px)
        self.py = Polynomial(py)
        self.pz = Polynomial(pz)
        self.pyaw = Polynomial(pyaw)

    def derivative(self):
        return Polynomial4D(
            self.duration,
            self.px.derivative().p,
            self.py.derivative().p,
            self.pz.derivative().p,
            self.pyaw.derivative().p,
        )

    def eval(self, t):  # noqa: A003 - the loader's name
        result = Output()
        result.pos = np.array([self.px.eval(t), self.py.eval(t), self.pz.eval(t)])
        result.yaw = self.pyaw.eval(t)
        derivative = self.derivative()
        result.vel = np.array([derivative.px.eval(t), derivative.py.eval(t), derivative.pz.eval(t)])
        dyaw = derivative.pyaw.eval(t)
        derivative2 = derivative.derivative()
        result.acc = np.array([derivative2.px.eval(t), derivative2.py.eval(t), derivative2.pz.eval(t)])
        derivative3 = derivative2.derivative()
        jerk = np.array([derivative3.px.eval(t), derivative3.py.eval(t), derivative3.pz.eval(t)])
        thrust = result.acc + np.array([0, 0, 9.81])
        z_body = normalize(thrust)
        x_world = np.array([np.cos(result.yaw), np.sin(result.yaw), 0])
        y_body = normalize(np.cross(z_body, x_world))
        x_body = np.cross(y_body, z_body)
        jerk_orth_zbody = jerk - (np.dot(jerk, z_body) * z_body)
        h_w = jerk_orth_zbody / np.linalg.norm(thrust)
        result.omega = np.array([-np.dot(h_w, y_body), np.dot(h_w, x_body), z_body[2] * dyaw])
        return result


class Trajectory:
    """``uav_trajectory.Trajectory`` of Crazyswarm (``inclusive=False``) or Crazyswarm2 (``True``)."""

    def __init__(self, inclusive):
        self.polynomials = None
        self.duration = None
        self.inclusive = inclusive

    def loadcsv(self, filename):
        data = np.loadtxt(filename, delimiter=",", skiprows=1, usecols=range(33))
        self.polynomials = [Polynomial4D(row[0], row[1:9], row[9:17], row[17:25], row[25:33]) for row in data]
        self.duration = np.sum(data[:, 0])

    def eval(self, t):  # noqa: A003 - the loader's name
        assert t >= 0
        assert t <= self.duration
        current_t = 0.0
        for p in self.polynomials:
            inside = t <= current_t + p.duration if self.inclusive else t < current_t + p.duration
            if inside:
                return p.eval(t - current_t)
            current_t = current_t + p.duration


def load(path, inclusive):
    traj = Trajectory(inclusive)
    traj.loadcsv(path)
    return traj


LOADERS = {"crazyswarm": False, "crazyswarm2": True}


def dense_times(traj, n, seed=0):
    """Random times, every breakpoint and, for Crazyswarm2, the end itself."""
    starts = np.cumsum([0.0] + [p.duration for p in traj.polynomials])
    s = np.concatenate([np.random.default_rng(seed).uniform(0.0, traj.duration, n), starts[:-1]])
    return np.append(s, traj.duration) if traj.inclusive else s


def check_loaded(path, want_position, bound, inclusive, n=400, seed=0):
    """Load ``path`` with the real loader, compare its positions with ``want_position(s)``."""
    traj = load(path, inclusive)
    assert len(traj.polynomials) >= 2
    s = dense_times(traj, n, seed)
    got = np.array([traj.eval(t).pos for t in s])
    err = np.linalg.norm(got - want_position(s), axis=1)
    assert err.max() <= bound, (path, err.max(), bound)
    if not inclusive:
        assert traj.eval(traj.duration) is None  # Crazyswarm's eval: '<' misses the very end
    return traj


def flown(sol, s, tau, scale=1.0, offset=None, altitude=1.0):
    """offset + scale * p(tau s), with z = altitude for 2-D."""
    p = sol.position(np.clip(tau * np.asarray(s), 0.0, sol.T)) * scale
    if offset is not None:
        p = p + offset
    if sol.dim == 2:
        p = np.concatenate([p, np.full(p.shape[:-1] + (1,), altitude)], axis=-1)
    return p


# --------------------------------------------------------------------------- fixtures


@pytest.fixture(scope="module")
def lib():
    return paper_library(workers=1)


@pytest.fixture(scope="module")
def lib8():
    return build_library(
        paper.formation_set(),
        paper.reconfigurations(),
        T=paper.T,
        eps=paper.eps,
        K=8,
        center=paper.center,
        regions=[paper.region],
        workers=1,
    )


# --------------------------------------------------------------------------- the loader itself


def test_the_real_loader_cannot_read_one_row(tmp_path):
    one = tmp_path / "one.csv"
    one.write_text(CRAZYSWARM_HEADER + "\n" + ",".join(["1.5"] + ["0.0"] * 32) + "\n")
    for inclusive in LOADERS.values():
        with pytest.raises(IndexError):
            load(one, inclusive)
    with pytest.raises(InputError, match="1 data row; Crazyswarm.s uav_trajectory loader cannot read one"):
        read_crazyswarm_csv(one)
    two = tmp_path / "two.csv"
    two.write_text(one.read_text() + ",".join(["2.0"] + ["1.0"] * 32) + "\n")
    assert len(load(two, True).polynomials) == 2


@pytest.mark.parametrize("K", [4, 5, 6, 8])
@pytest.mark.parametrize("loader", list(LOADERS))
def test_solution_export_loads_and_flies_the_solution(tmp_path, K, loader):
    sol = paper_solution("line", "diamond", K=K)
    tau, scale, offset = 0.7, 0.05, np.array([-1.0, 0.5])
    out = export_crazyswarm(sol, tmp_path, tau=tau, scale=scale, offset=offset, altitude=1.2)
    summary = json.loads(out.summary.read_text())
    assert summary["pieces"] >= 2 and summary["degree"] == K + 2
    for i, path in enumerate(out.paths):
        bound = summary["max_position_error_by_vehicle"][i] * 1.05 + 1e-12
        traj = check_loaded(
            path, lambda s, i=i: flown(sol, s, tau, scale, offset, 1.2)[:, i], bound, LOADERS[loader], seed=i
        )
        assert traj.duration == summary["duration"]  # the loader's sum: exact, whatever the order
        assert traj.duration == pytest.approx(sol.T / tau, abs=1e-9)
        end = traj.polynomials[-1].eval(traj.polynomials[-1].duration)
        np.testing.assert_allclose(end.pos, flown(sol, [traj.duration], tau, scale, offset, 1.2)[0, i], atol=1e-9)
        np.testing.assert_allclose(end.vel[:2], scale * tau * sol.velocity(sol.T)[i], atol=1e-9)
    assert summary["max_position_error"] <= 1e-3


@pytest.mark.parametrize("pair", paper.reconfigurations())
def test_paper_solutions_load_in_crazyswarm2(tmp_path, pair):
    sol = paper_solution(*pair)
    out = export_crazyswarm(sol, tmp_path, names=paper.vehicles, tau=0.5, scale=0.05)
    summary = json.loads(out.summary.read_text())
    assert summary["pieces"] == 2 and summary["memory"]["bytes"] == 2 * POLY4D_BYTES
    for i, path in enumerate(out.paths):
        traj = check_loaded(
            path,
            lambda s, i=i: flown(sol, s, 0.5, 0.05)[:, i],
            summary["max_position_error_by_vehicle"][i] * 1.05 + 1e-12,
            True,
            n=200,
        )
        s = np.linspace(0.0, traj.duration, 41)
        vel = np.array([traj.eval(t).vel[:2] for t in s])
        np.testing.assert_allclose(vel, 0.05 * 0.5 * sol.velocity(0.5 * s)[:, i], atol=1e-9)


def test_the_loaders_sum_of_durations_is_exact(tmp_path):
    # m equal float durations miss the end about one time in three (np.sum, pairwise from 8
    # terms on, against the running sum): 9 pieces of (30 / 0.9) / 9 s did.
    sol = paper_solution("diamond", "wedge", K=8)
    for tau in (0.7, 0.9, 1.3):
        out = export_crazyswarm(sol, tmp_path / str(tau), tau=tau, tol=1e-7)
        assert out.pieces.n_pieces >= 8
        traj = load(out.paths[0], True)
        running = 0.0
        for p in traj.polynomials:
            running = running + p.duration
        assert running == traj.duration == out.pieces.duration
        assert traj.eval(traj.duration) is not None


def test_read_crazyswarm_csv_is_as_strict_as_the_loader(tmp_path, lib):
    out = export_crazyswarm_sequence(lib, ["line", "diamond"], tmp_path / "cf", hold=0)
    coeffs, durations = read_crazyswarm_csv(out.paths[0])
    assert coeffs.shape == (2, 4, 8)
    np.testing.assert_array_equal(coeffs, out.pieces.coeffs[0])
    empty = tmp_path / "empty.csv"
    empty.write_text(CRAZYSWARM_HEADER + "\n")
    with pytest.raises(InputError, match="0 data rows"):
        read_crazyswarm_csv(empty)
    short = tmp_path / "short.csv"
    short.write_text(CRAZYSWARM_HEADER + "\n" + "\n".join([",".join(["1.0"] * 32)] * 2) + "\n")
    with pytest.raises(InputError, match="expected 33 numbers a row"):
        read_crazyswarm_csv(short)


# --------------------------------------------------------------------------- sequences


def sequence_reference(lib, edges, tau, hold, center, scale=1.0, altitude=1.0):
    """Flown positions (M, N, 3) of center + edge positions with holds, built independently."""
    spans = []
    start = 0.0
    for k, pair in enumerate(edges):
        rec = lib.entries[pair]
        spans.append((start, start + rec.T / tau, rec))
        start += rec.T / tau
        if k < len(edges) - 1:
            spans.append((start, start + hold, lib.formations[pair[1]].offsets))
            start += hold

    def at(s):
        out = []
        for t in np.atleast_1d(s):
            a, _, what = next((span for span in spans if t <= span[1] + 1e-9), spans[-1])
            rel = what.position(min(tau * max(t - a, 0.0), what.T)) if hasattr(what, "position") else what
            p = scale * (center + rel)
            out.append(np.concatenate([p, np.full((p.shape[0], 1), altitude)], axis=1))
        return np.array(out)

    return at, start


@pytest.mark.parametrize("loader", list(LOADERS))
def test_sequence_fits_loads_and_is_c2(tmp_path, lib, loader):
    tau, hold, center = 0.8, 2.0, np.asarray(lib.params["center"])
    out = export_crazyswarm_sequence(
        lib, ["line", "diamond", "wedge"], tmp_path, hold=hold, tau=tau, names=paper.vehicles
    )
    summary = json.loads(out.summary.read_text())
    assert out.formations == ("line", "diamond", "wedge") and summary["formations"] == list(out.formations)
    assert [(s["kind"], s["name"], s["pieces"]) for s in summary["segments"]] == [
        ("edge", "line->diamond", 1),
        ("hold", "diamond", 1),
        ("edge", "diamond->wedge", 1),
    ]
    want, total = sequence_reference(lib, [("line", "diamond"), ("diamond", "wedge")], tau, hold, center)
    assert summary["duration"] == pytest.approx(total, abs=1e-9)
    for i, path in enumerate(out.paths):
        traj = check_loaded(
            path,
            lambda s, i=i: want(s)[:, i],
            summary["max_position_error_by_vehicle"][i] * 1.05 + 1e-12,
            LOADERS[loader],
            seed=i,
        )
        # C2 at the joins: the loader's position, velocity, acceleration at the end of a piece
        # and at the start of the next
        pieces = traj.polynomials
        for a, b in zip(pieces[:-1], pieces[1:], strict=True):
            left, right = a.eval(a.duration), b.eval(0.0)
            np.testing.assert_allclose(left.pos, right.pos, rtol=0, atol=1e-9)
            np.testing.assert_allclose(left.vel, right.vel, rtol=0, atol=1e-9)
            np.testing.assert_allclose(left.acc, right.acc, rtol=0, atol=1e-9)
            np.testing.assert_allclose(right.vel, 0.0, atol=1e-9)  # rest-to-rest edges: hover at every join
        # the hold hovers exactly at center + the diamond's offsets
        np.testing.assert_array_equal(pieces[1].px.p[1:], 0.0)
        assert pieces[1].duration == hold
        np.testing.assert_allclose(
            pieces[1].eval(1.0).pos[:2], center + lib.formations["diamond"].offsets[i], atol=1e-12
        )
        # memory: cflib's own packing of what the loader read
        rows = np.array([[p.px.p, p.py.p, p.pz.p, p.pyaw.p] for p in pieces])
        data = pack_trajectory(rows, [p.duration for p in pieces])
        assert len(data) == out.memory_bytes == 3 * POLY4D_BYTES <= TRAJECTORY_MEMORY_SIZE
        assert struct.unpack_from("<f", data, 128)[0] == pytest.approx(pieces[0].duration)
    assert summary["memory"]["bytes"] == 396 and summary["memory"]["capacity"] == 4096
    assert summary["max_position_error"] <= 1e-3


def test_sequence_of_a_high_order_library_is_refit_within_tol(tmp_path, lib8):
    tol, tau, center = 1e-4, 0.6, np.asarray(lib8.params["center"])
    out = export_crazyswarm_sequence(lib8, ["line", "diamond", "wedge"], tmp_path, hold=1.5, tau=tau, tol=tol)
    summary = json.loads(out.summary.read_text())
    assert summary["max_position_error"] <= tol and summary["degree"] == 10
    edges = [s for s in summary["segments"] if s["kind"] == "edge"]
    assert all(s["pieces"] > 1 for s in edges)
    want, _ = sequence_reference(lib8, [("line", "diamond"), ("diamond", "wedge")], tau, 1.5, center)
    for i, path in enumerate(out.paths):
        traj = check_loaded(path, lambda s, i=i: want(s)[:, i], tol * 1.05, True, n=300, seed=i)
        for a, b in zip(traj.polynomials[:-1], traj.polynomials[1:], strict=True):
            left, right = a.eval(a.duration), b.eval(0.0)
            np.testing.assert_allclose(left.pos, right.pos, rtol=0, atol=1e-8)
            np.testing.assert_allclose(left.vel, right.vel, rtol=0, atol=1e-8)
            np.testing.assert_allclose(left.acc, right.acc, rtol=0, atol=1e-8)


def test_a_step_that_is_not_an_edge_is_planned_through_the_graph(tmp_path, lib):
    assert ("line", "wedge") not in lib.entries
    pieces, formations = crazyswarm_sequence_pieces(lib, ["line", "wedge"], hold=1.0)
    assert formations == ["line", "diamond", "wedge"]
    assert [s.kind for s in pieces.segments] == ["edge", "hold", "edge"]


def test_a_sequence_too_long_for_the_memory_says_by_how_much(tmp_path, lib):
    loop = ["line", "diamond", "wedge", "rectangle"] * 5 + ["line"]  # 20 edges + 19 holds = 39 pieces
    with pytest.raises(ExportError) as info:
        export_crazyswarm_sequence(lib, loop, tmp_path, hold=2.0)
    msg = str(info.value)
    assert "needs 39 pieces = 5148 bytes" in msg
    assert "the memory holds 4096 bytes (31 pieces of 132 bytes), 1052 bytes (8 pieces) over" in msg
    assert "upload fewer formations per flight" in msg and "hold 0" in msg and "lower K" in msg
    assert info.value.bytes_needed == 5148 and info.value.bytes_available == 4096 and info.value.pieces == 39
    assert isinstance(info.value, InputError)
    assert not tmp_path.exists() or not list(tmp_path.iterdir())
    # without the holds it fits: 20 pieces
    out = export_crazyswarm_sequence(lib, loop, tmp_path, hold=0.0)
    assert out.pieces.n_pieces == 20 and out.memory_bytes == 20 * POLY4D_BYTES


def test_a_small_tol_that_does_not_fit(tmp_path, lib8):
    seq = ["line", "diamond", "wedge", "rectangle", "line"]
    with pytest.raises(ExportError, match=r"pieces = \d+ bytes, the memory holds 4096 bytes") as info:
        export_crazyswarm_sequence(lib8, seq, tmp_path, tol=1e-6)
    over = info.value.pieces - MAX_PIECES
    assert over > 0 and info.value.bytes_needed - 4096 == info.value.pieces * 132 - 4096
    assert f"{info.value.bytes_needed - 4096} bytes ({over} piece" in str(info.value)
    assert "a larger tol" in str(info.value)
    assert export_crazyswarm_sequence(lib8, seq, tmp_path, tol=1e-3).memory_bytes <= 4096


@pytest.mark.parametrize(
    "sequence, kwargs, match",
    [
        (["line"], {}, r"sequence: expected at least two formations"),
        (["line", "hexagon"], {}, r"sequence\[1\]: unknown formation 'hexagon'"),
        (["line", "line"], {}, r"sequence\[1\]: 'line' repeats the formation before it"),
        ("line", {}, r"sequence: expected a list of formation names"),
        (["line", "diamond"], {"hold": -1}, r"hold: expected a number of seconds in \[0"),
        (["line", "diamond"], {"center": [1.0]}, r"center: expected shape \(2,\)"),
        (["line", "diamond"], {"tau": 0}, r"tau: must be positive"),
    ],
)
def test_bad_sequence_arguments(tmp_path, lib, sequence, kwargs, match):
    with pytest.raises(InputError, match=match):
        export_crazyswarm_sequence(lib, sequence, tmp_path / "out", **kwargs)
    assert not (tmp_path / "out").exists()


# --------------------------------------------------------------------------- memory packing


def test_pack_trajectory_is_cflibs_and_the_fallback_agrees(tmp_path, lib, monkeypatch):
    pytest.importorskip("cflib")
    out = export_crazyswarm_sequence(lib, ["line", "diamond", "wedge"], tmp_path, hold=2.0)
    memory = json.loads(out.summary.read_text())["memory"]
    assert memory["packed_by"].startswith("cflib ") and "TrajectoryMemory.write_data" in memory["packed_by"]
    rng = np.random.default_rng(1)
    coeffs, durations = rng.normal(size=(3, 4, 8)), np.array([1.5, 2.0, 0.25])
    data = pack_trajectory(coeffs, durations)
    assert len(data) == 3 * POLY4D_BYTES
    values = struct.unpack("<" + "f" * 33 * 3, data)
    np.testing.assert_allclose(values[:8], coeffs[0, 0], rtol=1e-6)
    assert values[32] == 1.5 and values[65] == 2.0
    for name in ("cflib.crazyflie.mem.trajectory_memory", "cflib.crazyflie.mem.memory_element"):
        monkeypatch.setitem(sys.modules, name, None)  # import now fails
    assert pack_trajectory(coeffs, durations) == data
    with pytest.raises(ExportError, match="does not fit in single precision"):
        pack_trajectory(np.full((1, 4, 8), 1e39), [1.0])


# --------------------------------------------------------------------------- command line


def run(argv, capsys):
    code = main([str(a) for a in argv])
    _, err = capsys.readouterr()
    return code, err


def test_cli_exports_a_library_sequence(tmp_path, lib, capsys):
    from frpqp.io import dump_library

    path = dump_library(lib, tmp_path / "lib.json")
    args = "--sequence line diamond wedge --hold 2 --scale 0.05 --center 0 0".split()
    code, err = run(["export", "crazyswarm", path, *args, "-o", tmp_path / "flight"], capsys)
    assert code == 0, err
    assert "line -> diamond -> wedge (2 reconfigurations, 1 hold), 3 pieces = 396 of 4096 bytes" in err
    summary = json.loads((tmp_path / "flight" / "summary.json").read_text())
    assert summary["center"] == [0.0, 0.0] and summary["hold"] == 2.0 and summary["scale"] == 0.05
    for f in summary["files"]:
        assert len(load(tmp_path / "flight" / f, True).polynomials) == 3
    code, err = run(["export", "crazyswarm", path, "-o", tmp_path / "x"], capsys)
    assert code == 2 and "is a library: give --sequence" in err
    code, err = run(["export", "samples", path, "-o", tmp_path / "s.csv"], capsys)
    assert code == 2 and "export samples takes a solution document" in err
    loop = ["line", "diamond", "wedge", "rectangle"] * 5 + ["line"]
    code, err = run(["export", "crazyswarm", path, "--sequence", *loop, "-o", tmp_path / "y"], capsys)
    assert code == 2 and "1052 bytes (8 pieces) over" in err and len(err.strip().splitlines()) == 1


def test_cli_solution_export_pluralises(tmp_path, capsys):
    from frpqp.io import dump_solution

    path = dump_solution(paper_solution("line", "diamond"), tmp_path / "sol.json")
    code, err = run(["export", "crazyswarm", path, "-o", tmp_path / "cf"], capsys)
    assert code == 0 and "wrote 4 Crazyswarm CSV files" in err and "2 pieces = 264 of 4096 bytes" in err
    assert "1 pieces" not in err
    code, err = run(["export", "crazyswarm", path, "--sequence", "line", "diamond", "-o", tmp_path / "x"], capsys)
    assert code == 2 and "only for a library document" in err


def test_summary_carries_the_separation_norm_and_what_the_files_keep(tmp_path):
    import json

    import frpqp

    p = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 2.6]])
    q = p + np.array([[4.0, 0.0, 0.0], [-4.0, 0.0, 0.0]])
    sol = frpqp.solve(p, q, T=10.0, eps=0.6, K=6, ellipsoid=(1, 1, 2))
    out = export_crazyswarm(sol, tmp_path / "cf", scale=0.5)
    sep = json.loads(out.summary.read_text())["separation"]
    assert sep["ellipsoid"] == [1.0, 1.0, 2.0] and sep["eps"] == pytest.approx(0.3)
    assert sep["certified_min_separation"] == pytest.approx(0.5 * sol.certificate.min_separation)
    assert sep["flown_min_separation_at_least"] <= sep["certified_min_separation"]
