import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from concurrent.futures import Executor, Future

import numpy as np
import pytest

import frpqp
from frpqp import paper
from frpqp.hybrid.library import LibraryError, Reconfiguration, build_library
from frpqp.io import LibraryFile, library_to_dict, load_library

PAIRS = paper.reconfigurations()  # four edges the solver certifies quickly
KW = dict(T=paper.T, eps=paper.eps, K=paper.K, center=paper.center, regions=[paper.region])


def _strip(doc):
    """The library document without wall-clock times (which differ between builds)."""
    doc = json.loads(json.dumps(doc))
    for e in doc["edges"]:
        e.pop("solve_time", None)
    return doc


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    path = tmp_path_factory.mktemp("lib") / "paper.json"
    lib = build_library(paper.formation_set(), PAIRS, store=LibraryFile(path), workers=1, **KW)
    return lib, path


def test_build_and_evaluate_like_a_solution(reference):
    lib, _ = reference
    assert lib.pairs == PAIRS
    sol = frpqp.solve_problem(paper.problem("line", "diamond"))
    rec = lib[("line", "diamond")]
    t = np.linspace(0, paper.T, 41)
    np.testing.assert_allclose(rec.position(t) + paper.center, sol.position(t), atol=1e-8)
    np.testing.assert_allclose(rec.velocity(t), sol.velocity(t), atol=1e-9)
    np.testing.assert_allclose(rec.acceleration(t), sol.acceleration(t), atol=1e-9)
    assert rec.position(0.0).shape == (4, 2)
    assert rec.cost == pytest.approx(sol.cost, rel=1e-9)
    assert rec.accel_coeffs.shape == (4, 2, paper.K + 1) and rec.pos_coeffs.shape == (4, 2, paper.K + 3)
    assert rec.certificate.holds and rec.certificate.min_separation >= paper.eps * (1 - 1e-9)
    assert rec.certificate.max_speed == pytest.approx(sol.certificate.max_speed)


def test_file_is_versioned_json_and_round_trips(reference):
    lib, path = reference
    with open(path, encoding="utf-8") as fh:
        doc = json.load(fh)
    assert doc["format"] == "frpqp.library" and doc["version"] == 1
    assert doc["params"]["center"] == paper.center.tolist()
    back = load_library(path)
    assert library_to_dict(back) == library_to_dict(lib)
    rec = back[("wedge", "rectangle")]
    assert isinstance(rec, Reconfiguration) and not rec.pos_coeffs.flags.writeable


@pytest.mark.parametrize(
    "edit, match",
    [
        (lambda d: d.update(version=2), r"\$\.version"),
        (lambda d: d.update(format="x"), r"\$\.format"),
        (lambda d: d["edges"][0].update(pos_coeffs=[[[0.0]]]), r"\$\.edges\[0\]\.pos_coeffs: expected shape"),
        (lambda d: d["edges"][1].update(cost="cheap"), r"\$\.edges\[1\]\.cost"),
        (lambda d: d["edges"][0]["certificate"].pop("max_speed"), r"\$\.edges\[0\]\.certificate\.max_speed"),
        (lambda d: d["edges"][2].update(to="hexagon"), r"\$\.edges\[2\]\.to"),
        (lambda d: d["params"].update(T="long"), r"\$\.params\.T"),
        (lambda d: d.update(extra=1), r"\$\.extra: unknown"),
        (lambda d: d["edges"].append(dict(d["edges"][0])), r"duplicate edge"),
    ],
)
def test_load_validation_names_the_field(reference, tmp_path, edit, match):
    _, path = reference
    doc = json.loads(path.read_text())
    edit(doc)
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    with pytest.raises(LibraryError, match=match):
        load_library(bad)
    assert issubclass(LibraryError, frpqp.FrpqpError)


def test_not_json_is_a_library_error(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_bytes(b"\x80\x04pickle")
    with pytest.raises(LibraryError, match="not valid JSON"):
        load_library(bad)


class FailAfter(Executor):
    """Runs k tasks inline, then every later one fails as if the build were interrupted."""

    def __init__(self, k):
        self.k = k
        self.calls = 0

    def submit(self, fn, /, *args, **kwargs):
        fut = Future()
        self.calls += 1
        if self.calls <= self.k:
            fut.set_result(fn(*args, **kwargs))
        else:
            fut.set_exception(KeyboardInterrupt("interrupted"))
        return fut


def test_interrupted_build_resumes_to_the_same_library(reference, tmp_path):
    lib, _ = reference
    path = tmp_path / "lib.json"
    with pytest.raises(KeyboardInterrupt):
        build_library(paper.formation_set(), PAIRS, store=LibraryFile(path), executor=FailAfter(2), **KW)
    partial = load_library(path)
    assert len(partial) == 2
    ex = FailAfter(10**6)
    resumed = build_library(paper.formation_set(), PAIRS, store=LibraryFile(path), executor=ex, **KW)
    assert ex.calls == 2  # only the missing edges are solved again
    assert _strip(library_to_dict(resumed)) == _strip(library_to_dict(lib))
    assert _strip(library_to_dict(load_library(path))) == _strip(library_to_dict(lib))


SCRIPT = textwrap.dedent(
    """
    import sys, time
    import frpqp
    from frpqp import paper
    from frpqp.hybrid.library import build_library
    from frpqp.io import LibraryFile

    def slow(problem, **kw):
        time.sleep(0.4)
        return frpqp.solve_problem(problem, **kw)

    build_library(paper.formation_set(), paper.reconfigurations(), store=LibraryFile(sys.argv[1]), workers=1,
                  solve=slow,
                  T=paper.T, eps=paper.eps, K=paper.K, center=paper.center, regions=[paper.region])
    """
)


@pytest.mark.slow
def test_sigkilled_build_resumes_to_the_same_library(reference, tmp_path):
    lib, _ = reference
    path = tmp_path / "lib.json"
    proc = subprocess.Popen([sys.executable, "-c", SCRIPT, str(path)])
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            if path.exists() and len(json.loads(path.read_text())["edges"]) >= 1:
                break
            time.sleep(0.02)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    partial = load_library(path)  # atomic writes: never a torn file
    assert 1 <= len(partial) < len(PAIRS)
    resumed = build_library(paper.formation_set(), PAIRS, store=LibraryFile(path), workers=1, **KW)
    assert _strip(library_to_dict(resumed)) == _strip(library_to_dict(lib))


def test_process_pool_gives_the_same_library(reference):
    lib, _ = reference
    pooled = build_library(paper.formation_set(), PAIRS, workers=2, **KW)
    assert _strip(library_to_dict(pooled)) == _strip(library_to_dict(lib))


def test_resume_refuses_other_parameters(reference, tmp_path):
    _, path = reference
    with pytest.raises(LibraryError, match=r"params\.T"):
        build_library(paper.formation_set(), PAIRS, store=LibraryFile(path), workers=1, **{**KW, "T": 40.0})


def test_infeasible_edges_are_recorded_not_raised():
    forms = {"a": [[0.0, 0.0], [20.0, 0.0]], "b": [[20.0, 0.0], [0.0, 0.0]]}
    # A head-on swap in 1 s with eps 15 while both must stay in tight boxes: no certified solution.
    lib = build_library(
        forms,
        [("a", "b")],
        workers=1,
        T=1.0,
        eps=15.0,
        max_iter=5,
        regions=[(0, [-1.0, -1.0], [21.0, 1.0]), (1, [-1.0, -1.0], [21.0, 1.0])],
    )
    assert ("a", "b") in lib.failures and ("a", "b") not in lib
    with pytest.raises(KeyError, match="infeasible"):
        lib[("a", "b")]


def test_bad_arguments():
    with pytest.raises(frpqp.InputError, match="pairs: unknown formation"):
        build_library(paper.formation_set(), [("line", "hexagon")], workers=1, **KW)
    with pytest.raises(frpqp.InputError, match="formations: every formation needs the same"):
        build_library({"a": [[0.0, 0.0]], "b": [[0.0, 0.0], [1.0, 1.0]]}, workers=1)


def test_progress_bar_is_tqdm_on_stderr(capsys):
    # Forced on: tqdm's bar over the edges, on stderr; the default (None) draws only on a terminal.
    build_library(paper.formation_set(), [("line", "wedge")], workers=1, progress=True, **KW)
    err = capsys.readouterr().err
    assert "library: 100%" in err and "1/1" in err
    build_library(paper.formation_set(), [("line", "wedge")], workers=1, **KW)
    assert capsys.readouterr().err == ""


BOTH_WAYS = [("line", "wedge"), ("wedge", "line"), ("diamond", "rectangle"), ("rectangle", "diamond")]


@pytest.fixture(scope="module")
def mirrored():
    return build_library(paper.formation_set(), BOTH_WAYS, workers=1, **KW)


def test_reverse_edges_are_time_reversals_certified_anew(mirrored):
    for a, b in BOTH_WAYS[::2]:
        fwd, rev = mirrored[(a, b)], mirrored[(b, a)]
        assert fwd.iterations >= 1 and rev.solver_status == f"time reversal of {a}->{b}"
        t = np.linspace(0.0, paper.T, 61)
        np.testing.assert_allclose(rev.position(t), fwd.position(paper.T - t), atol=1e-8)
        np.testing.assert_allclose(rev.velocity(t), -fwd.velocity(paper.T - t), atol=1e-9)
        np.testing.assert_allclose(rev.acceleration(t), fwd.acceleration(paper.T - t), atol=1e-9)
        assert rev.cost == pytest.approx(fwd.cost, rel=1e-10)
        # The reverse edge's own certificate, checked against dense sampling of its trajectory.
        assert rev.certificate.holds
        assert rev.certificate.min_separation == pytest.approx(fwd.certificate.min_separation, rel=1e-9)
        assert rev.certificate.time == pytest.approx(paper.T - fwd.certificate.time, abs=1e-6)
        dense = rev.position(np.linspace(0.0, paper.T, 20001))
        gaps = np.linalg.norm(dense[:, :, None] - dense[:, None, :], axis=-1)
        gaps[:, np.arange(4), np.arange(4)] = np.inf
        assert gaps.min() >= rev.certificate.min_separation * (1 - 1e-9)
        np.testing.assert_allclose(rev.position(0.0), paper.formations[b], atol=1e-8)
        np.testing.assert_allclose(rev.position(paper.T), paper.formations[a], atol=1e-8)


def test_mirror_off_solves_every_edge(mirrored):
    solved = build_library(paper.formation_set(), BOTH_WAYS, workers=1, mirror=False, **KW)
    for pair in BOTH_WAYS:
        assert "time reversal" not in solved[pair].solver_status and solved[pair].certificate.holds
    for a, b in BOTH_WAYS[::2]:  # the same edges; the reverse SCP finds a local optimum of its own
        assert solved[(a, b)].cost == pytest.approx(mirrored[(a, b)].cost, rel=1e-12)


def test_interrupted_build_with_mirrors_resumes_to_the_same_library(mirrored, tmp_path):
    path = tmp_path / "lib.json"
    with pytest.raises(KeyboardInterrupt):  # the first forward edge finishes, the second is interrupted
        build_library(paper.formation_set(), BOTH_WAYS, store=LibraryFile(path), executor=FailAfter(1), **KW)
    assert list(load_library(path).entries) == [("line", "wedge")]
    ex = FailAfter(10**6)
    resumed = build_library(paper.formation_set(), BOTH_WAYS, store=LibraryFile(path), executor=ex, **KW)
    assert ex.calls == 1  # diamond -> rectangle; both reverses mirrored
    assert _strip(library_to_dict(resumed)) == _strip(library_to_dict(mirrored))


@pytest.mark.parametrize("K, T", [(8, 60.0), (12, 120.0)])
def test_time_reversal_holds_beyond_the_papers_order(K, T):
    """The reverse edge goes through the paper's coefficients (a_ki in seconds): at higher K and T
    their rounding must still give a trajectory that certifies and runs the forward one backwards."""
    kw = dict(KW, K=K, T=T)
    lib = build_library(paper.formation_set(), [("line", "wedge"), ("wedge", "line")], workers=1, **kw)
    fwd, rev = lib[("line", "wedge")], lib[("wedge", "line")]
    assert rev.solver_status == "time reversal of line->wedge" and rev.certificate.holds
    t = np.linspace(0.0, T, 41)
    np.testing.assert_allclose(rev.position(t), fwd.position(T - t), atol=1e-7)
    assert rev.cost == pytest.approx(fwd.cost, rel=1e-9)


def test_reverse_edge_whose_reversal_fails_is_solved(monkeypatch):
    """Should the reversed trajectory not certify, the build solves that edge by the SCP instead."""
    import frpqp.hybrid.library as library

    monkeypatch.setattr(library, "_mirror_edge", lambda *args: None)
    lib = build_library(paper.formation_set(), [("line", "wedge"), ("wedge", "line")], workers=1, **KW)
    rev = lib[("wedge", "line")]
    assert "time reversal" not in rev.solver_status and rev.certificate.holds


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(tol=2.0), r"tol: expected a relative tolerance in \(0, 1\), got 2.0"),
        (dict(max_iter=0), r"max_iter: expected a positive integer, got 0"),
        (dict(max_iter=10.5), r"max_iter: expected a positive integer, got 10.5"),
    ],
)
def test_solver_options_are_refused_as_solve_refuses_them(kw, match):
    # One SolverOptions checks them for solve and build_library alike (max_iter=10.5 used to become 10).
    with pytest.raises(frpqp.InputError, match=match):
        build_library(paper.formation_set(), [("line", "wedge")], workers=1, T=paper.T, eps=paper.eps, **kw)
    start, goal = paper.formation_set()["line"].offsets, paper.formation_set()["wedge"].offsets
    with pytest.raises(frpqp.InputError, match=match):
        frpqp.solve(start, goal, T=paper.T, eps=paper.eps, **kw)
