import copy
import dataclasses
import json
import math
import os
import pickle

import numpy as np
import pytest
from _standin import paper_solution, standin_solution
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import frpqp
import frpqp.paper as paper
from frpqp.errors import FrpqpError, InputError
from frpqp.hybrid.formations import Formation, grid
from frpqp.io import (
    CERTIFICATE_SCHEMA,
    VERSION,
    DocumentError,
    DocumentNotFoundError,
    dump_formations,
    dump_problem,
    dump_solution,
    formations_to_dict,
    load_formations,
    load_problem,
    load_solution,
    problem_to_dict,
    solution_to_dict,
)
from frpqp.problem import Configuration, Problem, Region
from frpqp.solution import Certificate, Solution


@pytest.fixture(scope="module")
def solution():
    return standin_solution(n=4, dim=2, K=4, T=20.0, seed=1)


@pytest.fixture(scope="module")
def solution_doc(solution):
    return solution_to_dict(solution)


def rich_problem():
    rng = np.random.default_rng(3)
    p0 = np.array([[0.0, 0.0, 0.0], [12.0, 0.0, 1.0], [0.0, 13.0, -1.0]])
    p1 = p0 + np.array([30.0, 5.0, 2.0])
    return Problem(
        Configuration(p0, rng.normal(size=(3, 3)), rng.normal(size=(3, 3))),
        Configuration(p1, v=rng.normal(size=(3, 3))),
        T=12.5,
        eps=2.0,
        K=6,
        W=[1.0, 2.0, 0.5],
        a_max=3.0,
        v_max=4.0,
        regions=[Region(1, [-5.0, -5.0, -5.0], [50.0, 50.0, 50.0])],
        samples=33,
    )


def problem_doc():
    return problem_to_dict(paper.problem("line", "diamond"))


# ------------------------------------------------------------------------- round trips


@pytest.mark.parametrize("make", [rich_problem, lambda: paper.problem("wedge", "rectangle")])
def test_problem_round_trip(tmp_path, make):
    problem = make()
    path = dump_problem(problem, tmp_path / "p.json")
    loaded = load_problem(path)
    assert problem_to_dict(loaded) == problem_to_dict(problem)
    for name in ("initial", "final"):
        assert getattr(loaded, name) == getattr(problem, name)
    np.testing.assert_array_equal(loaded.W, problem.W)
    assert (loaded.T, loaded.eps, loaded.K, loaded.a_max, loaded.v_max, loaded.samples) == (
        problem.T,
        problem.eps,
        problem.K,
        problem.a_max,
        problem.v_max,
        problem.samples,
    )
    assert len(loaded.regions) == len(problem.regions)
    for a, b in zip(loaded.regions, problem.regions, strict=True):
        assert a.vehicle == b.vehicle
        np.testing.assert_array_equal(a.lower, b.lower)
        np.testing.assert_array_equal(a.upper, b.upper)
    assert load_problem(json.loads(path.read_text())) is not None


def test_problem_defaults_are_optional():
    doc = {
        "format": "frpqp.problem",
        "version": VERSION,
        "initial": {"p": [[0, 0], [20, 0]]},
        "final": {"p": [[0, 20], [20, 20]]},
        "T": 10,
        "eps": 5,
    }
    problem = load_problem(doc)
    assert problem.K == 4 and problem.regions == () and problem.a_max is None
    np.testing.assert_array_equal(problem.initial.v, 0.0)


def test_formations_round_trip(tmp_path):
    forms = {"line": paper.formations["line"], "grid": grid(4, 10.0).offsets}
    loaded = load_formations(dump_formations(forms, tmp_path / "f.json"))
    assert list(loaded) == ["line", "grid"]
    assert all(isinstance(f, Formation) for f in loaded.values())
    for name in forms:
        np.testing.assert_array_equal(loaded[name].offsets, forms[name])
    objects = [Formation("a", paper.formations["wedge"]), Formation("b", paper.formations["diamond"])]
    again = load_formations(dump_formations(objects, tmp_path / "g.json"))
    assert list(again.values()) == objects


def test_solution_round_trip(tmp_path, solution):
    path = dump_solution(solution, tmp_path / "s.json")
    loaded = load_solution(path)
    assert isinstance(loaded, Solution)
    np.testing.assert_array_equal(loaded.coef, solution.coef)
    np.testing.assert_array_equal(loaded.accel_coeffs, solution.accel_coeffs)
    np.testing.assert_array_equal(loaded.pos_coeffs, solution.pos_coeffs)
    assert loaded.cost == solution.cost
    assert loaded.certificate == solution.certificate
    assert (loaded.status, loaded.iterations, loaded.solve_time) == (
        solution.status,
        solution.iterations,
        solution.solve_time,
    )
    assert loaded.history == solution.history and loaded.backend == "standin"
    # the record evaluates without re-solving, as the original does
    t = np.linspace(0, solution.T, 17)
    for name in ("position", "velocity", "acceleration"):
        np.testing.assert_allclose(getattr(loaded, name)(t), getattr(solution, name)(t), atol=1e-12)
    assert loaded.position(3.0).shape == (4, 2)
    # a loaded solution saves to the same document
    assert solution_to_dict(load_solution(dump_solution(loaded, tmp_path / "again.json"))) == solution_to_dict(solution)


def test_solution_without_legendre_coefficients(solution_doc):
    doc = copy.deepcopy(solution_doc)
    del doc["legendre_coeffs"]
    loaded = load_solution(doc)
    t = np.linspace(0, loaded.T, 9)
    reference = load_solution(solution_doc)
    np.testing.assert_allclose(loaded.position(t), reference.position(t), rtol=1e-12, atol=1e-9)
    assert loaded.cost == pytest.approx(reference.cost, rel=1e-9)


@pytest.mark.parametrize("start, goal", paper.reconfigurations())
def test_real_solution_round_trip(tmp_path, start, goal):
    sol = paper_solution(start, goal)
    loaded = load_solution(dump_solution(sol, tmp_path / "s.json"))
    np.testing.assert_array_equal(loaded.pos_coeffs, sol.pos_coeffs)
    np.testing.assert_array_equal(loaded.accel_coeffs, sol.accel_coeffs)
    assert loaded.certificate == sol.certificate
    assert loaded.cost == sol.cost and loaded.status == sol.status
    assert loaded.history == sol.history
    assert loaded.backend == sol.backend
    np.testing.assert_array_equal(loaded.coef, sol.coef)
    t = np.linspace(0.0, sol.T, 61)
    np.testing.assert_allclose(loaded.position(t), sol.position(t), atol=1e-9)
    np.testing.assert_allclose(loaded.velocity(t), sol.velocity(t), atol=1e-9)
    np.testing.assert_allclose(loaded.acceleration(t), sol.acceleration(t), atol=1e-9)


def test_infinite_certificate_values_round_trip(tmp_path):
    # one vehicle: no pair, infinite separation; no region: -inf excess
    sol = standin_solution(n=1, dim=3, seed=2)
    cert = dataclasses.replace(sol.certificate, min_separation=math.inf, pair=(-1, -1))
    sol = dataclasses.replace(sol, certificate=cert)
    doc = solution_to_dict(sol)
    assert doc["certificate"]["min_separation"] == "inf"
    assert doc["certificate"]["region_violation"] == "-inf"
    assert load_solution(dump_solution(sol, tmp_path / "one.json")).certificate == cert


def test_certificate_schema_matches_the_class():
    assert set(CERTIFICATE_SCHEMA) == {f.name for f in dataclasses.fields(Certificate)}


def test_documents_are_readable_json(tmp_path, solution):
    text = dump_solution(solution, tmp_path / "s.json").read_text()
    assert text.startswith('{\n  "format": "frpqp.solution",\n  "version": 1,')
    assert "NaN" not in text and "Infinity" not in text


# ------------------------------------------------------------------------- atomic writes


def test_failed_write_leaves_the_old_file(tmp_path, monkeypatch, solution):
    path = dump_problem(paper.problem("line", "diamond"), tmp_path / "p.json")
    before = path.read_bytes()

    def broken_replace(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", broken_replace)
    with pytest.raises(OSError, match="disk full"):
        dump_problem(rich_problem(), path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.json"]


def test_dump_refuses_non_finite_and_wrong_objects(tmp_path, solution):
    bad = dataclasses.replace(solution, coef=np.full_like(solution.coef, np.nan))
    with pytest.raises(InputError, match="must be finite"):
        dump_solution(bad, tmp_path / "s.json")
    with pytest.raises(InputError, match="expected a frpqp solution, missing 'problem'"):
        dump_solution(object(), tmp_path / "s.json")
    with pytest.raises(InputError, match="expected a frpqp.Problem"):
        dump_problem({"T": 1}, tmp_path / "p.json")
    with pytest.raises(InputError, match="same shape"):
        dump_formations({"a": np.zeros((2, 2)), "b": np.zeros((3, 2))}, tmp_path / "f.json")
    assert not list(tmp_path.iterdir())


# ------------------------------------------------------------------------- malformed files


def write(tmp_path, content, name="doc.json"):
    path = tmp_path / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content)
    return path


def test_missing_file_is_a_document_error_and_a_file_not_found(tmp_path):
    with pytest.raises(DocumentNotFoundError, match=r"nope.json: \$: no such file") as info:
        load_problem(tmp_path / "nope.json")
    assert isinstance(info.value, FileNotFoundError)
    assert isinstance(info.value, InputError)


@pytest.mark.parametrize(
    "content, match",
    [
        ("", r"\$: truncated JSON"),
        ('{"format": "frpqp.problem", "version": 1, "initial": {"p": [[0, 0], [2', r"\$: truncated JSON"),
        ("{'format': 'frpqp.problem'}", r"\$: malformed JSON: .* line 1 column 2"),
        ('{"T": 1,}', r"\$: malformed JSON"),
        ('{"T": NaN}', r"\$: NaN is not valid JSON"),
        ('{"T": -Infinity}', r"\$: -Infinity is not valid JSON"),
        ("[1, 2]", r"\$: expected a JSON object, got an array"),
        ('"problem"', r"\$: expected a JSON object, got a string"),
        ("[" * 100_000, r"\$: nested too deeply"),
        (b"\xff\xfe{}", r"\$: not UTF-8 text"),
        (pickle.dumps({"format": "frpqp.problem"}), r"\$: (not UTF-8|malformed JSON)"),
    ],
)
def test_unreadable_files(tmp_path, content, match):
    path = write(tmp_path, content)
    for loader in (load_problem, load_formations, load_solution):
        with pytest.raises(DocumentError, match=match):
            loader(path)


def test_directory_and_wrong_argument_types(tmp_path):
    with pytest.raises(DocumentError, match="cannot read the file"):
        load_problem(tmp_path)
    with pytest.raises(DocumentError, match=r"\$: expected a file path or a dict, got int"):
        load_solution(3)


def test_error_carries_path_and_source(tmp_path):
    doc = problem_doc()
    doc["initial"]["p"][2] = [1.0, 2.0, 3.0]
    path = write(tmp_path, json.dumps(doc))
    with pytest.raises(DocumentError) as info:
        load_problem(path)
    assert info.value.path == "$.initial.p[2]"
    assert info.value.source == str(path)
    assert str(info.value) == f"{path}: $.initial.p[2]: expected 2 numbers, got 3"


def set_at(doc, keys, value):
    target = doc
    for k in keys[:-1]:
        target = target[k]
    if value is DELETE:
        del target[keys[-1]]
    else:
        target[keys[-1]] = value
    return doc


DELETE = object()

PROBLEM_CASES = [
    (("format",), "frpqp.solution", r"\$\.format: expected 'frpqp.problem', got 'frpqp.solution'"),
    (("format",), DELETE, r"\$\.format: missing required field"),
    (("version",), 2, r"\$\.version: unsupported version 2; this frpqp reads version 1"),
    (("version",), "1", r"\$\.version: expected the integer 1, got a string"),
    (("version",), DELETE, r"\$\.version: missing required field"),
    (("T",), DELETE, r"\$\.T: missing required field"),
    (("vmax",), 1.0, r"\$\.vmax: unknown field; allowed fields are"),
    (("T",), "30", r"\$\.T: expected a number, got a string"),
    (("T",), True, r"\$\.T: expected a number, got a boolean"),
    (("T",), -1, r"\$\.T: must be positive, got -1"),
    (("T",), 10**400, r"\$\.T: number too large to be finite"),
    (("T",), float("nan"), r"\$\.T: expected a finite number, got nan"),
    (("eps",), 0, r"\$\.eps: must be positive"),
    (("K",), 3, r"\$\.K: must be >= 4, got 3"),
    (("K",), 4.5, r"\$\.K: expected an integer, got a number 4.5"),
    (("K",), 40, r"\$\.K: must be <= 16"),
    (("initial",), [[0, 0]], r"\$\.initial: expected an object, got an array"),
    (("initial", "p"), DELETE, r"\$\.initial\.p: missing required field"),
    (("initial", "q"), [[0, 0]], r"\$\.initial\.q: unknown field"),
    (("initial", "p"), [], r"\$\.initial\.p: expected a non-empty array"),
    (("initial", "p"), [1, 2], r"\$\.initial\.p\[0\]: expected an array of numbers, got a number"),
    (("initial", "p", 2), [1.0, 2.0, 3.0], r"\$\.initial\.p\[2\]: expected 2 numbers, got 3"),
    (("initial", "p", 2, 1), "x", r"\$\.initial\.p\[2\]\[1\]: expected a number, got a string"),
    (("initial", "p", 3, 0), None, r"\$\.initial\.p\[3\]\[0\]: expected a number, got null"),
    (("initial", "p", 0, 1), float("inf"), r"\$\.initial\.p\[0\]\[1\]: expected a finite number"),
    (("initial", "p", 1), [42.5, 57.5], r"\$\.initial: vehicles 0 and 1 are 0 apart, less than eps"),
    (("initial", "v"), [[0, 0]] * 3, r"\$\.initial\.v: expected 4 entries, got 3"),
    (("final", "p"), [[0, 0, 0]] * 4, r"\$\.final\.p\[0\]: expected 2 numbers, got 3"),
    (
        (
            "final",
            "a",
        ),
        [[0, 0]] * 5,
        r"\$\.final\.a: expected 4 entries, got 5",
    ),
    (("W",), -1.0, r"\$\.W: weights must be positive"),
    (("W",), [1, 1, 1], r"\$\.W: expected 4 numbers, got 3"),
    (("W",), [[1, 1]] * 3, r"\$\.W: expected 4 entries, got 3"),
    (("W",), "identity", r"\$\.W: expected a number, got a string"),
    (("a_max",), -0.5, r"\$\.a_max: must be positive"),
    (("v_max",), [1], r"\$\.v_max: expected a number, got an array"),
    (("samples",), 1, r"\$\.samples: must be >= 2, got 1"),
    (("regions",), {"vehicle": 0}, r"\$\.regions: expected an array, got an object"),
    (("regions", 0, "vehicle"), 7, r"\$\.regions\[0\]\.vehicle: vehicle 7 out of range for 4 vehicles"),
    (("regions", 0, "vehicle"), -1, r"\$\.regions\[0\]\.vehicle: must be >= 0"),
    (("regions", 0, "lower"), DELETE, r"\$\.regions\[0\]\.lower: missing required field"),
    (("regions", 0, "upper"), [70.0, 50.0], r"\$\.regions\[0\]\.upper\[1\]: every upper bound must exceed"),
    (("regions", 0, "upper"), [70.0], r"\$\.regions\[0\]\.upper: expected 2 numbers, got 1"),
    (("regions", 0, "upper"), [41.0, 75.0], r"\$\.regions: vehicle 0 starts or ends outside its region"),
]


@pytest.mark.parametrize("keys, value, match", PROBLEM_CASES)
def test_malformed_problem(tmp_path, keys, value, match):
    doc = set_at(problem_doc(), keys, value)
    with pytest.raises(DocumentError, match=match):
        load_problem(doc)
    if not (isinstance(value, float) and not math.isfinite(value)):
        # the same document from a file gives the same message, prefixed with the file
        path = write(tmp_path, json.dumps(doc))
        with pytest.raises(DocumentError, match=rf"^{path}: {match}"):
            load_problem(path)


def formations_doc():
    return formations_to_dict(paper.formations)


FORMATION_CASES = [
    (("format",), "frpqp.problem", r"\$\.format: expected 'frpqp.formations'"),
    (("version",), 0, r"\$\.version: unsupported version 0"),
    (("dimension",), DELETE, r"\$\.dimension: missing required field"),
    (("dimension",), 0, r"\$\.dimension: must be >= 1"),
    (("dimension",), 3, r"\$\.formations\.line\[0\]: expected 3 numbers, got 2"),
    (("formations",), {}, r"\$\.formations: expected at least one formation"),
    (("formations",), [], r"\$\.formations: expected an object, got an array"),
    (("formations", "diamond"), [[0, 0]] * 3, r"\$\.formations\.diamond: expected 4 entries, got 3"),
    (("formations", "wedge", 1, 0), "1", r"\$\.formations\.wedge\[1\]\[0\]: expected a number"),
    (("formations", "a:b"), [[0, 0]] * 4, r'\$\.formations\["a:b"\]: name: may not contain'),
    (("formations", ""), [[0, 0]] * 4, r'\$\.formations\[""\]: name: expected a non-empty string'),
]


@pytest.mark.parametrize("keys, value, match", FORMATION_CASES)
def test_malformed_formations(keys, value, match):
    with pytest.raises(DocumentError, match=match):
        load_formations(set_at(formations_doc(), keys, value))


def bump(doc, keys, delta):
    target = doc
    for k in keys[:-1]:
        target = target[k]
    target[keys[-1]] += delta
    return doc


SOLUTION_CASES = [
    (("format",), "frpqp.problem", r"\$\.format: expected 'frpqp.solution'"),
    (("version",), 99, r"\$\.version: unsupported version 99"),
    (("problem", "version"), 2, r"\$\.problem\.version: unsupported version 2"),
    (("problem", "T"), DELETE, r"\$\.problem\.T: missing required field"),
    (("problem", "initial", "p", 0, 0), "0", r"\$\.problem\.initial\.p\[0\]\[0\]: expected a number"),
    (("accel_coeffs",), DELETE, r"\$\.accel_coeffs: missing required field"),
    (("accel_coeffs",), [[[0.0] * 5] * 2] * 3, r"\$\.accel_coeffs: expected 4 entries, got 3"),
    (("pos_coeffs", 1, 0), [0.0] * 6, r"\$\.pos_coeffs\[1\]\[0\]: expected 7 numbers, got 6"),
    (("cost",), -1.0, r"\$\.cost: the input energy cannot be negative"),
    (("cost",), 123.0, r"\$\.cost: 123 is not the energy of the coefficients"),
    (("legendre_coeffs", 0, 1), [0.0] * 5, r"\$\.legendre_coeffs\[0\]\[1\]: does not give \$\.accel_coeffs\[0\]\[1\]"),
    (("legendre_coeffs",), "x", r"\$\.legendre_coeffs: expected a 3-D array"),
    (("cost",), None, r"\$\.cost: expected a number, got null"),
    (("status",), 3, r"\$\.status: expected a string, got a number"),
    (("iterations",), -2, r"\$\.iterations: must be >= 0"),
    (("history",), {}, r"\$\.history: expected an array, got an object"),
    (("history", 0, "cost"), [1.0], r"\$\.history\[0\]\.cost: expected a number, string, boolean or null"),
    (("backend",), 1, r"\$\.backend: expected a string, got a number"),
    (("permutation",), [0, 0, 1, 2], r"\$\.permutation: expected a permutation"),
    (("permutation",), [0, 1], r"\$\.permutation: expected null or an array of 4 vehicle indices"),
    (("permutation",), [0, 1, 2, 4], r"\$\.permutation\[3\]: vehicle 4 out of range"),
    (("certificate", "holds"), DELETE, r"\$\.certificate\.holds: missing required field"),
    (("certificate", "holds"), 1, r"\$\.certificate\.holds: expected true or false, got a number"),
    (("certificate", "pair"), [0, 9], r"\$\.certificate\.pair\[1\]: vehicle 9 out of range for 4 vehicles"),
    (("certificate", "pair"), 3, r"\$\.certificate\.pair: expected \[i, j\], got a number"),
    (("certificate", "speed_vehicle"), -3, r"\$\.certificate\.speed_vehicle: must be >= -1"),
    (("certificate", "min_separation"), "lots", r"\$\.certificate\.min_separation: expected a number"),
    (("certificate", "max_speed"), "inf", r"\$\.certificate\.max_speed: expected a number, got a string"),
    (("certificate", "extra"), 1, r"\$\.certificate\.extra: unknown field"),
]


@pytest.mark.parametrize("keys, value, match", SOLUTION_CASES)
def test_malformed_solution(solution_doc, keys, value, match):
    with pytest.raises(DocumentError, match=match):
        load_solution(set_at(copy.deepcopy(solution_doc), keys, value))


@pytest.mark.parametrize(
    "keys, delta, match",
    [
        (("pos_coeffs", 2, 1, 4), 1e-3, r"\$\.pos_coeffs\[2\]\[1\]\[4\]: does not integrate accel_coeffs twice"),
        (
            ("pos_coeffs", 1, 0, 0),
            0.5,
            r"\$\.pos_coeffs\[1\]\[0\]\[0\]: does not match \$\.problem\.initial\.p\[1\]\[0\]",
        ),
        (
            ("pos_coeffs", 3, 1, 1),
            0.5,
            r"\$\.pos_coeffs\[3\]\[1\]\[1\]: does not match \$\.problem\.initial\.v\[3\]\[1\]",
        ),
        (
            ("problem", "final", "p", 2, 0),
            0.5,
            r"\$\.pos_coeffs\[2\]: p\(T\) = .* does not reach \$\.problem\.final\.p\[2\]\[0\]",
        ),
    ],
)
def test_solution_that_does_not_belong_to_its_problem(solution_doc, keys, delta, match):
    with pytest.raises(DocumentError, match=match):
        load_solution(bump(copy.deepcopy(solution_doc), keys, delta))


# ------------------------------------------------------------------------- fuzzing

json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=5),
    lambda kids: st.lists(kids, max_size=4) | st.dictionaries(st.text(max_size=5), kids, max_size=4),
    max_leaves=20,
)

LOADERS = (load_problem, load_formations, load_solution)
FUZZ = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


def only_frpqp_errors(loader, doc):
    try:
        loader(doc)
    except FrpqpError:
        pass


@FUZZ
@given(
    doc=st.dictionaries(
        st.sampled_from(
            [
                "format",
                "version",
                "initial",
                "final",
                "T",
                "eps",
                "dimension",
                "formations",
                "problem",
                "certificate",
                "cost",
            ]
        ),
        json_values,
        max_size=8,
    )
)
def test_fuzz_random_documents(doc):
    for loader in LOADERS:
        only_frpqp_errors(loader, doc)


@FUZZ
@given(text=st.text(alphabet='{}[]",:0123456789.eE-+ truefalsnNaIiy\n', max_size=60))
def test_fuzz_random_text_files(tmp_path, text):
    path = tmp_path / "fuzz.json"
    path.write_text(text)
    for loader in LOADERS:
        only_frpqp_errors(loader, path)


def all_paths(value, prefix=()):
    yield prefix
    if isinstance(value, dict):
        for k, v in value.items():
            yield from all_paths(v, prefix + (k,))
    elif isinstance(value, list):
        for k, v in enumerate(value):
            yield from all_paths(v, prefix + (k,))


def valid_documents():
    return [
        (load_problem, problem_to_dict(rich_problem())),
        (load_formations, formations_doc()),
        (load_solution, solution_to_dict(standin_solution(n=3, dim=2, K=5, seed=4))),
    ]


VALID = valid_documents()
PATHS = [list(all_paths(doc))[1:] for _, doc in VALID]


@FUZZ
@given(which=st.integers(0, 2), data=st.data())
def test_fuzz_mutated_documents(which, data):
    loader, doc = VALID[which]
    doc = copy.deepcopy(doc)
    keys = data.draw(st.sampled_from(PATHS[which]))
    value = data.draw(st.just(DELETE) | json_values)
    target = doc
    for k in keys[:-1]:
        target = target[k]
    if value is DELETE:
        if isinstance(target, list):
            target.pop(keys[-1])
        else:
            del target[keys[-1]]
    else:
        target[keys[-1]] = value
    only_frpqp_errors(loader, doc)


@FUZZ
@given(
    field=st.sampled_from([("initial", "p"), ("final", "v"), ("W",), ("regions", 0, "lower")]),
    arr=hnp.arrays(
        np.float64,
        hnp.array_shapes(min_dims=0, max_dims=3, max_side=5),
        elements=st.floats(allow_nan=True, allow_infinity=True, width=64),
    ),
)
def test_fuzz_random_arrays(field, arr):
    doc = problem_to_dict(rich_problem())
    set_at(doc, field, arr.tolist())
    only_frpqp_errors(load_problem, doc)


@FUZZ
@given(
    which=st.sampled_from([("accel_coeffs",), ("pos_coeffs",), ("pos_coeffs", 1), ("certificate", "pair")]),
    arr=hnp.arrays(
        np.float64,
        hnp.array_shapes(min_dims=0, max_dims=4, max_side=4),
        elements=st.floats(allow_nan=True, allow_infinity=True, width=64),
    ),
)
def test_fuzz_random_arrays_in_solutions(which, arr):
    doc = copy.deepcopy(VALID[2][1])
    set_at(doc, which, arr.tolist())
    only_frpqp_errors(load_solution, doc)


@FUZZ
@given(
    arr=hnp.arrays(
        np.float64,
        hnp.array_shapes(min_dims=0, max_dims=3, max_side=5),
        elements=st.floats(allow_nan=True, allow_infinity=True, width=64),
    )
)
def test_fuzz_random_arrays_in_formations(arr):
    doc = formations_doc()
    doc["formations"]["wedge"] = arr.tolist()
    only_frpqp_errors(load_formations, doc)


def test_dump_creates_missing_directories(tmp_path):
    path = dump_problem(paper.problem("line", "wedge"), tmp_path / "a" / "b" / "p.json")
    assert load_problem(path).K == paper.K


def test_written_files_get_the_umask_mode(tmp_path):
    """Every file frpqp writes is readable by other users under umask 022 (mkstemp alone makes 0600)."""
    import os
    import stat

    from frpqp.io import LibraryFile, dump_problem, dump_solution, export_crazyswarm
    from frpqp.paper.run import paper_library
    from frpqp.viz.html import to_html

    old = os.umask(0o022)
    try:
        sol = frpqp.solve_problem(paper.problem("line", "diamond"))
        lib_file = LibraryFile(tmp_path / "lib.json")
        paper_library([("line", "diamond")], workers=1, store=lib_file)
        paths = [
            dump_problem(sol.problem, tmp_path / "p.json"),
            dump_solution(sol, tmp_path / "s.json"),
            lib_file.path,
            to_html(sol, tmp_path / "v.html"),
            *export_crazyswarm(sol, tmp_path / "cf").paths,
        ]
    finally:
        os.umask(old)
    for p in paths:
        assert stat.S_IMODE(os.stat(p).st_mode) == 0o644, p


def test_a_killed_write_leaves_no_temporaries_after_the_next_build(tmp_path):
    from frpqp.io import LibraryFile

    stale = tmp_path / ".lib.json.abc123.tmp"  # what a SIGKILL between mkstemp and replace leaves
    stale.write_text("{")
    assert LibraryFile(tmp_path / "lib.json").load() is None
    assert not stale.exists()
