"""Hardening: the bad-input catalogue, fuzzing, backend faults, no unpickling, determinism.

Every row of CATALOGUE is a row of docs/bad-inputs.md (a test holds the two together).
"""

import copy
import functools
import json
import os
import pickle
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import frpqp
from frpqp import paper
from frpqp.errors import (
    BackendError,
    FrpqpError,
    InfeasibleError,
    InputError,
    SeparationError,
    ShapeError,
    SolverError,
)
from frpqp.hybrid.batch import fly
from frpqp.hybrid.library import LibraryError, build_library
from frpqp.io import (
    DocumentError,
    DocumentNotFoundError,
    dump_formations,
    dump_library,
    dump_problem,
    dump_solution,
    export_crazyswarm,
    formations_to_dict,
    library_from_dict,
    library_to_dict,
    load_formations,
    load_library,
    load_problem,
    load_solution,
    problem_to_dict,
    read_crazyswarm_csv,
)
from frpqp.qp import QPBackend, QPResult, make_backend
from frpqp.qp.select import BackendFallbackWarning
from frpqp.units import UnitsError, check_units

ROOT = Path(__file__).resolve().parents[1]
S = paper.center + paper.formations["line"]
G = paper.center + paper.formations["diamond"]
# Derandomised: the same examples every run, so a red suite means a change, not luck. Raise
# max_examples (or drop derandomize) locally to hunt for new escapes.
FUZZ = settings(
    max_examples=60,
    derandomize=True,
    database=None,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)


def solve(**kw):
    args = {"initial": S, "final": G, "T": 30.0, "eps": 10.0}
    args.update(kw)
    return frpqp.solve(**args)


def units(**kw):
    args = {"initial": S, "final": G, "T": 30.0, "eps": 10.0}
    args.update(kw)
    check_units(frpqp.Problem(**args))


def write(tmp, text, name="doc.json"):
    path = Path(tmp) / name
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    return path


def problem_text(**changes):
    doc = problem_to_dict(paper.problem("line", "diamond"))
    doc.update(changes)
    return json.dumps(doc)


@functools.cache
def library_doc():
    lib = build_library(paper.formation_set(), [("line", "diamond")], T=paper.T, eps=paper.eps, workers=1)
    return library_to_dict(lib)


def library_text(**changes):
    doc = copy.deepcopy(library_doc())
    doc.update(changes)
    return json.dumps(doc)


# id, call (given a temporary directory), error class, message (regex)
CATALOGUE = [
    # shapes
    (
        "positions-1d",
        lambda t: solve(initial=[0.0, 1.0, 2.0]),
        ShapeError,
        r"initial: p: expected shape \(N, D\)",
    ),
    ("positions-3d", lambda t: solve(initial=np.zeros((2, 2, 2))), ShapeError, r"got \(2, 2, 2\)"),
    (
        "no-vehicles",
        lambda t: solve(initial=np.zeros((0, 2)), final=np.zeros((0, 2))),
        ShapeError,
        r"initial: p: expected shape \(N, D\), got \(0, 2\)",
    ),
    (
        "final-shape",
        lambda t: solve(final=G[:3]),
        ShapeError,
        r"final: expected shape \(4, 2\) \(as initial\)",
    ),
    (
        "velocity-shape",
        lambda t: solve(initial=frpqp.Configuration(S, v=np.zeros(3))),
        ShapeError,
        r"v: expected shape \(4, 2\) \(as p\), got \(3,\)",
    ),
    (
        "weights-shape",
        lambda t: solve(W=np.ones(3)),
        ShapeError,
        r"W: expected a scalar, shape \(4,\) or \(4, 2\)",
    ),
    (
        "region-shape",
        lambda t: solve(regions=[(0, [0, 0, 0], [1, 1, 1])]),
        ShapeError,
        r"regions: expected lower/upper of shape \(2,\)",
    ),
    # NaN / inf / not numbers
    (
        "nan-position",
        lambda t: solve(initial=np.where(np.eye(4, 2) > 0, np.nan, S)),
        InputError,
        r"initial: p: contains NaN or inf \(first at index \(0, 0\)\)",
    ),
    (
        "inf-position",
        lambda t: solve(final=np.where(np.eye(4, 2) > 0, np.inf, G)),
        InputError,
        r"final: p: contains NaN or inf",
    ),
    (
        "text-position",
        lambda t: solve(initial="abc"),
        InputError,
        r"initial: p: expected an array of numbers",
    ),
    ("nan-T", lambda t: solve(T=float("nan")), InputError, r"T: must be finite, got nan"),
    ("inf-eps", lambda t: solve(eps=float("inf")), InputError, r"eps: must be finite"),
    (
        "nan-in-file",
        lambda t: load_problem(write(t, problem_text().replace('"T": 30.0', '"T": NaN'))),
        DocumentError,
        r"NaN is not valid JSON",
    ),
    # values
    ("T-zero", lambda t: solve(T=0), InputError, r"T: the duration must be positive, got 0"),
    (
        "T-not-seconds",
        lambda t: solve(T=1e-200),
        InputError,
        r"T: 1e-200 s cannot be right \(a reconfiguration lasts between 1e-6 s and 1e9 s\)",
    ),
    ("eps-negative", lambda t: solve(eps=-1), InputError, r"eps: the minimum separation must be positive"),
    ("K-below-4", lambda t: solve(K=3), InputError, r"K: must be >= 4, got 3: each axis has 4 boundary"),
    ("K-not-integer", lambda t: solve(K=4.5), InputError, r"K: expected an integer, got 4.5"),
    ("K-above-16", lambda t: solve(K=17), InputError, r"K: must be <= 16"),
    ("weights-negative", lambda t: solve(W=-1), InputError, r"W: weights must be positive"),
    ("a_max-zero", lambda t: solve(a_max=0), InputError, r"a_max: must be positive"),
    ("samples-1", lambda t: solve(samples=1), InputError, r"samples: expected an integer >= 2"),
    (
        "region-vehicle",
        lambda t: solve(regions=[(7, [0, 0], [1, 1])]),
        InputError,
        r"regions: vehicle 7 out of range for 4 vehicles",
    ),
    (
        "region-inverted",
        lambda t: solve(regions=[(0, [1, 1], [0, 0])]),
        InputError,
        r"regions: every lower bound must be below its upper bound",
    ),
    (
        "region-excludes-start",
        lambda t: solve(regions=[(0, [0, 0], [1, 1])]),
        InputError,
        r"regions: vehicle 0 starts or ends outside its region",
    ),
    ("max_iter-zero", lambda t: solve(max_iter=0), InputError, r"max_iter: expected a positive integer"),
    ("tol-above-1", lambda t: solve(tol=2), InputError, r"tol: expected a relative tolerance in \(0, 1\)"),
    (
        "backend-unknown",
        lambda t: solve(backend="nosuch"),
        BackendError,
        r"backend: unknown QP solver 'nosuch'",
    ),
    (
        "backend-wrong-type",
        lambda t: solve(backend=3),
        BackendError,
        r"backend: expected a solver name, a QPBackend or a sequence of them, got 3",
    ),
    # vehicles and eps
    (
        "duplicate-vehicles",
        lambda t: solve(initial=np.array([S[0], S[0], S[2], S[3]])),
        SeparationError,
        r"initial: vehicles 0 and 1 are 0 apart, less than eps = 10",
    ),
    (
        "violates-eps",
        lambda t: solve(final=np.array([G[0], G[0] + [3.0, 4.0], G[2], G[3]])),
        SeparationError,
        r"final: vehicles 0 and 1 are 5 apart, less than eps = 10",
    ),
    (
        "eps-larger-than-group",
        lambda t: solve(eps=1000),
        SeparationError,
        r"initial: vehicles 0 and 1 are 15 apart, less than eps = 1000",
    ),
    # units that cannot be right (frpqp.units.check_units; the CLI runs it before solving)
    ("T-absurdly-small", lambda t: units(T=1e-6), UnitsError, r"T: vehicle 0 moves 27.04.* \(over 1000 g\)"),
    (
        "T-too-short-for-v_max",
        lambda t: units(v_max=0.1),
        InfeasibleError,
        r"v_max: vehicle 0 moves .* mean speed .* use T >= 270.4",
    ),
    (
        "T-too-short-for-a_max",
        lambda t: units(T=5, a_max=0.5),
        InfeasibleError,
        r"a_max: vehicle 0 moves .* 4 d / T\^2 = 4.32.* use T >= 14.7",
    ),
    # unknown formation names
    (
        "unknown-formation-paper",
        lambda t: paper.problem("line", "hexagon"),
        InputError,
        r"unknown formation 'hexagon'; the paper has",
    ),
    (
        "unknown-formation-library",
        lambda t: build_library(paper.formation_set(), [("line", "hexagon")]),
        InputError,
        r"pairs: unknown formation 'hexagon'",
    ),
    (
        "unknown-formation-sequence",
        lambda t: fly(library_from_dict(library_doc()), ["line", "hexagon"]),
        InputError,
        r"sequence: unknown formation 'hexagon'",
    ),
    # malformed, truncated, wrong kind, wrong version
    (
        "missing-file",
        lambda t: load_problem(Path(t) / "nope.json"),
        DocumentNotFoundError,
        r"\$: no such file",
    ),
    (
        "truncated-file",
        lambda t: load_problem(write(t, problem_text()[:80])),
        DocumentError,
        r"\$: truncated JSON \(the document ends early\)",
    ),
    (
        "malformed-file",
        lambda t: load_formations(write(t, "{'line': [[0, 0]]}")),
        DocumentError,
        r"\$: malformed JSON",
    ),
    ("not-utf8", lambda t: load_solution(write(t, b"\xff\xfe{}")), DocumentError, r"\$: not UTF-8 text"),
    (
        "not-an-object",
        lambda t: load_problem(write(t, "[1, 2, 3]")),
        DocumentError,
        r"\$: expected a JSON object, got an array",
    ),
    (
        "wrong-kind",
        lambda t: load_solution(write(t, problem_text())),
        DocumentError,
        r"\$\.format: expected 'frpqp.solution', got 'frpqp.problem'",
    ),
    (
        "wrong-version",
        lambda t: load_problem(write(t, problem_text(version=2))),
        DocumentError,
        r"\$\.version: unsupported version 2; this frpqp reads version 1",
    ),
    (
        "field-path",
        lambda t: load_problem(write(t, problem_text(T="30"))),
        DocumentError,
        r"\$\.T: expected a number, got a string",
    ),
    (
        "unknown-field",
        lambda t: load_problem(write(t, problem_text(colour="red"))),
        DocumentError,
        r"\$\.colour: unknown field",
    ),
    (
        "library-truncated",
        lambda t: load_library(write(t, library_text()[:200])),
        LibraryError,
        r"\$: .* is not valid JSON",
    ),
    (
        "library-wrong-version",
        lambda t: load_library(write(t, library_text(version=7))),
        LibraryError,
        r"\$\.version: unsupported version 7; this frpqp reads version 1, got 7",
    ),
    (
        "formations-ragged",
        lambda t: load_formations(
            {
                "format": "frpqp.formations",
                "version": 1,
                "dimension": 2,
                "formations": {"a": [[0, 0], [20, 0]], "b": [[0, 0]]},
            }
        ),
        DocumentError,
        r"\$\.formations\.b: expected 2 entries, got 1",
    ),
    (
        "library-edge-name-type",
        lambda t: library_from_dict({**library_doc(), "edges": [{**library_doc()["edges"][0], "from": []}]}),
        LibraryError,
        r"\$\.edges\[0\]\.from: expected one of \['line', 'diamond', 'wedge', 'rectangle'\], got \[\]",
    ),
]


@pytest.mark.parametrize("name, call, error, match", CATALOGUE, ids=[c[0] for c in CATALOGUE])
def test_bad_input_catalogue(tmp_path, name, call, error, match):
    with pytest.raises(error, match=match) as info:
        call(tmp_path)
    assert isinstance(info.value, FrpqpError)


def test_catalogue_is_documented():
    doc = (ROOT / "docs" / "bad-inputs.md").read_text()
    missing = [name for name, *_ in CATALOGUE if f"`{name}`" not in doc]
    assert not missing, f"docs/bad-inputs.md lacks {missing}"


def test_backend_of_a_wrong_type_is_a_backend_error():
    with pytest.raises(BackendError):
        solve(backend=3)


FAR = np.array([[0.0, 0.0], [100.0, 0.0]])


# A regression guard: with lazily constrained pairs, a group none of whose pairs comes near
# (one vehicle, vehicles far apart, a drone show after goal assignment) must still solve.
@pytest.mark.parametrize(
    "start, goal",
    [(S[:1], G[:1]), (FAR, FAR), (FAR, FAR + [[5.0, 0.0], [0.0, 5.0]])],
    ids=["one-vehicle", "far-apart-at-rest", "far-apart-moving"],
)
def test_groups_whose_pairs_never_come_near_solve(start, goal):
    sol = solve(initial=start, final=goal, eps=1.0)
    assert sol.certificate.holds


def test_denormal_T_is_an_input_error():
    with pytest.raises(InputError, match="T: 1e-200 s cannot be right"):
        solve(T=1e-200)


def test_four_dimensions_are_refused_or_solved():
    p0 = np.array([[0.0, 0, 0, 0], [20.0, 0, 0, 0]])
    try:
        sol = solve(initial=p0, final=p0[::-1], eps=1.0)
    except ShapeError:
        return
    assert sol.certificate.holds


# --------------------------------------------------------------------------- fuzzing

_anything = st.floats(allow_nan=True, allow_infinity=True, width=64)
_plausible = st.floats(-100, 100, allow_nan=False)


KNOWN_ESCAPES: tuple[tuple[type[Exception], str], ...] = ()  # none left: both fuzz finds are fixed


@FUZZ
@given(data=st.data())
def test_fuzz_random_arrays_into_solve(data):
    shape = data.draw(
        st.sampled_from([(4, 2), (3, 2), (2, 3), (5, 1)]) | hnp.array_shapes(min_dims=0, max_dims=3, max_side=4)
    )
    elements = data.draw(st.sampled_from([_anything, _plausible]))
    p0 = data.draw(hnp.arrays(np.float64, shape, elements=elements))
    p1 = data.draw(hnp.arrays(np.float64, data.draw(st.sampled_from([shape, (4, 2)])), elements=elements))
    kw = {
        "T": data.draw(_anything | st.floats(1, 60)),
        "eps": data.draw(_anything | st.floats(0.1, 5)),
        "K": data.draw(st.integers(-2, 18)),
        "W": data.draw(st.none() | _anything),
        "v_max": data.draw(st.none() | _anything),
    }
    try:
        sol = frpqp.solve(p0, p1, max_iter=3, **kw)
    except FrpqpError:
        return
    except (ValueError, ArithmeticError) as exc:
        # The escapes tracked by the strict xfails above; any other one fails here.
        if any(isinstance(exc, kind) and text in str(exc) for kind, text in KNOWN_ESCAPES):
            return
        raise
    assert sol.certificate.holds


def _paths(value, prefix=()):
    yield prefix
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(value, list):
        for k, v in enumerate(value[:3]):
            yield from _paths(v, prefix + (k,))


_json = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-5, 5)
    | _plausible
    | st.text(max_size=4)
    | st.sampled_from(["inf", "nan", "ok", "infeasible", "line", "diamond"]),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=3), inner, max_size=3),
    max_leaves=6,
)


@FUZZ
@given(data=st.data())
def test_fuzz_mutated_library_documents(data):
    doc = copy.deepcopy(library_doc())
    keys = data.draw(st.sampled_from(list(_paths(doc))[1:]))
    target = doc
    for k in keys[:-1]:
        target = target[k]
    if data.draw(st.booleans()):
        del target[keys[-1]]
    else:
        target[keys[-1]] = data.draw(_json)
    try:
        library_from_dict(doc)
    except FrpqpError:
        pass
    except TypeError as exc:  # tracked by test_library_edge_name_of_a_wrong_type
        if "unhashable type" not in str(exc):
            raise


def test_library_edge_name_of_a_wrong_type():
    doc = copy.deepcopy(library_doc())
    doc["edges"][0]["from"] = []
    with pytest.raises(LibraryError, match=r"\$\.edges\[0\]\.from"):
        library_from_dict(doc)


# --------------------------------------------------------------------------- backend faults


class Faulty(QPBackend):
    """DAQP underneath, until solve number ``fail_at``: then raise, return NaN, or random garbage."""

    name = "faulty"
    persistent = True

    def __init__(self, mode, fail_at=2, every=False):
        super().__init__()
        self.inner = make_backend("daqp")
        self.mode, self.fail_at, self.every, self.calls = mode, fail_at, every, 0
        self.rng = np.random.default_rng(0)

    def _setup(self):
        self.inner.setup(self.P, self.q, self.A, self.l, self.u)

    def _update(self, **kw):
        self.inner.update(**{k: v for k, v in kw.items() if v is not None})

    def solve(self, x0=None):
        self.calls += 1
        if self.calls == self.fail_at or (self.every and self.calls > self.fail_at):
            n = self.P.shape[0]
            if self.mode == "raise":
                raise RuntimeError("segfault averted")
            if self.mode == "nan":
                return QPResult(np.full(n, np.nan), True, "solved")
            if self.mode == "none":
                return QPResult(None, False, "max_iter_reached")
            return QPResult(100.0 * self.rng.standard_normal(n), True, "solved")
        return self.inner.solve(x0)


@pytest.mark.parametrize("mode", ["raise", "nan", "none"])
def test_failing_backend_falls_back_with_a_warning(mode):
    faulty = Faulty(mode)
    with pytest.warns(
        BackendFallbackWarning,
        match="'faulty' (raised RuntimeError|returned no usable point).*falling back to 'osqp'",
    ):
        sol = frpqp.solve_problem(paper.problem("line", "diamond"), backend=(faulty, "osqp"))
    assert faulty.calls == 2
    assert sol.certificate.holds and frpqp.certify(sol).holds
    assert sol.backend == "osqp"


@pytest.mark.parametrize("mode", ["raise", "nan"])
def test_failing_backend_without_fallback_is_a_solver_error(mode):
    with pytest.raises(SolverError, match="QP backend 'faulty' .* no other backend is left to try"):
        frpqp.solve_problem(paper.problem("line", "diamond"), backend=Faulty(mode))


@pytest.mark.parametrize("every", [False, True])
@pytest.mark.parametrize("fail_at", [1, 2, 3])
def test_garbage_that_looks_solved_never_leaves_uncertified(fail_at, every):
    try:
        sol = frpqp.solve_problem(
            paper.problem("line", "diamond"), backend=Faulty("garbage", fail_at=fail_at, every=every)
        )
    except FrpqpError:
        return
    assert sol.certificate.holds and frpqp.certify(sol).holds


# --------------------------------------------------------------------------- no unpickling


def test_no_loader_ever_unpickles(tmp_path, monkeypatch):
    sol = frpqp.solve_problem(paper.problem("line", "diamond"))
    dump_problem(sol.problem, tmp_path / "p.json")
    dump_formations(paper.formation_set(), tmp_path / "f.json")
    dump_solution(sol, tmp_path / "s.json")
    dump_library(library_from_dict(library_doc()), tmp_path / "l.json")
    export_crazyswarm(sol, tmp_path / "cf")

    def refuse(*args, **kwargs):
        raise AssertionError("something unpickled")

    monkeypatch.setattr(pickle, "load", refuse)
    monkeypatch.setattr(pickle, "loads", refuse)
    monkeypatch.setattr(pickle, "Unpickler", refuse)
    monkeypatch.setattr(np, "load", refuse)
    monkeypatch.setattr(np.lib.format, "read_array", refuse)
    assert problem_to_dict(load_problem(tmp_path / "p.json")) == problem_to_dict(sol.problem)
    assert list(load_formations(tmp_path / "f.json")) == list(formations_to_dict(paper.formation_set())["formations"])
    np.testing.assert_array_equal(load_solution(tmp_path / "s.json").pos_coeffs, sol.pos_coeffs)
    assert list(load_library(tmp_path / "l.json").entries) == [("line", "diamond")]
    coeffs, durations = read_crazyswarm_csv(tmp_path / "cf" / "vehicle0.csv")
    assert coeffs.shape == (2, 4, 8)  # never one piece: the real loaders cannot read a one-row file
    from frpqp.cli import main

    assert main(["solve", str(tmp_path / "p.json"), "-o", str(tmp_path / "s2.json"), "-q"]) == 0


# --------------------------------------------------------------------------- determinism

SCRIPT = textwrap.dedent("""
    import json, frpqp
    from frpqp import paper
    out = {}
    for a, b in [("line", "diamond"), ("wedge", "rectangle")]:
        sol = frpqp.solve_problem(paper.problem(a, b))
        out[a + "->" + b] = [sol.pos_coeffs.tolist(), sol.accel_coeffs.tolist(), sol.cost, sol.iterations]
    print(json.dumps(out))
""")


def _solve_here():
    out = {}
    for a, b in [("line", "diamond"), ("wedge", "rectangle")]:
        sol = frpqp.solve_problem(paper.problem(a, b))
        out[a + "->" + b] = [sol.pos_coeffs, sol.accel_coeffs, sol.cost, sol.iterations]
    return out


def _same(a, b):
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_allclose(np.asarray(a[k][0]), np.asarray(b[k][0]), rtol=0, atol=1e-12)
        np.testing.assert_allclose(np.asarray(a[k][1]), np.asarray(b[k][1]), rtol=0, atol=1e-12)
        assert a[k][2] == pytest.approx(b[k][2], rel=1e-12, abs=1e-15)
        assert a[k][3] == b[k][3]


def test_same_input_same_output_run_after_run():
    first = _solve_here()
    for _ in range(2):
        _same(first, _solve_here())


@pytest.mark.slow
def test_same_output_in_two_fresh_processes():
    runs = []
    for seed in ("1", "2"):
        env = {**os.environ, "PYTHONHASHSEED": seed}
        res = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, env=env, timeout=120)
        assert res.returncode == 0, res.stderr
        runs.append(json.loads(res.stdout.strip().splitlines()[-1]))
    _same(runs[0], runs[1])
    _same(runs[0], _solve_here())


@pytest.mark.parametrize("scale", [1e-200, 1.0, 1e200])
def test_pairwise_min_distance_neither_overflows_nor_underflows(scale):
    import warnings

    from frpqp.problem import pairwise_min_distance

    p = scale * np.array([[0.0, 0.0], [3.0, 4.0], [10.0, 0.0]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # an overflow would warn
        d, i, j = pairwise_min_distance(p)
    assert (i, j) == (0, 1) and d == pytest.approx(5.0 * scale, rel=1e-12)
