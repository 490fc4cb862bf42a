"""Hardening: fuzzing, backend faults, no unpickling, determinism (the bad-input table is tests/_bad_inputs.py)."""

import copy
import json
import os
import pickle
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from _bad_inputs import G, S, library_doc, solve
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import frpqp
from frpqp import paper
from frpqp.errors import (
    BackendError,
    FrpqpError,
    InputError,
    ShapeError,
    SolverError,
)
from frpqp.hybrid.library import LibraryError
from frpqp.io import (
    dump_formations,
    dump_library,
    dump_problem,
    dump_solution,
    export_crazyswarm,
    formations_to_dict,
    library_from_dict,
    load_formations,
    load_library,
    load_problem,
    load_solution,
    problem_to_dict,
    read_crazyswarm_csv,
)
from frpqp.qp import QPBackend, QPResult, make_backend
from frpqp.qp.select import BackendFallbackWarning

# Derandomised: the same examples every run, so a red suite means a change, not luck. Raise
# max_examples (or drop derandomize) locally to hunt for new escapes.
FUZZ = settings(
    max_examples=60,
    derandomize=True,
    database=None,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)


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
