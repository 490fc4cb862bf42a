"""The bad-input table: every row of docs/bad-inputs.md's tables that is not a geometry row, in one place.

Each row is (id, call, error class, message regex); ``call(tmp_path)`` makes the call that must
fail. ``tests/test_bad_inputs.py`` runs every row and holds the table and docs/bad-inputs.md
together; the geometry rows (ellipsoids, obstacles) are ``tests/test_geometry.py::BAD``.
"""

from __future__ import annotations

import copy
import functools
import json
from pathlib import Path

import numpy as np

import frpqp
from frpqp import paper
from frpqp.errors import (
    BackendError,
    InfeasibleError,
    InputError,
    SeparationError,
    ShapeError,
)
from frpqp.hybrid.batch import fly
from frpqp.hybrid.library import LibraryError, build_library
from frpqp.io import (
    DocumentError,
    DocumentNotFoundError,
    library_from_dict,
    library_to_dict,
    load_formations,
    load_library,
    load_problem,
    load_solution,
    problem_to_dict,
)
from frpqp.problem import (
    Configuration,
)
from frpqp.units import UnitsError, check_units

ROOT = Path(__file__).resolve().parents[1]
S = paper.center + paper.formations["line"]
G = paper.center + paper.formations["diamond"]
SWAP = np.array([[0.0, 0.0], [20.0, 0.0]])  # two vehicles swap along a line, eps = 10
BOX = ([-100.0, -100.0], [200.0, 200.0])  # a region that holds every position of S and G


def solve(**kw):
    args = {"initial": S, "final": G, "T": 30.0, "eps": 10.0}
    args.update(kw)
    return frpqp.solve(**args)


def swap(scale=1.0, **kw):
    args = {"initial": SWAP * scale, "final": SWAP[::-1] * scale, "T": 30.0, "eps": 10.0 * scale}
    args.update(kw)
    return frpqp.solve(**args)


def circle(scale=1.0, **kw):
    ang = np.pi / 2 * np.arange(4)
    p = 20.0 * scale * np.c_[np.cos(ang), np.sin(ang)]
    args = {"initial": p, "final": -p, "T": 30.0, "eps": 10.0 * scale}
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


TABLE = [
    # ---- magnitudes and types (what used to escape)
    # magnitudes
    (
        "position-1e200",
        lambda _t: swap(1e200),
        InputError,
        r"initial: p: a coordinate of 2e\+201 m \(at index \(1, 0\)\) is beyond what frpqp accepts "
        r"\(\|coordinate\| <= 1e\+12 m\); give positions in metres",
    ),
    (
        "position-1e-300",
        lambda _t: swap(1e-300),
        InputError,
        r"eps: 1e-299 m is below the smallest separation frpqp certifies here, 1e-06 m "
        r"\(eps >= 1e-06 m, and >= 1e-09 of the largest \|coordinate\|, 2e-299 m\)",
    ),
    (
        "eps-1e-300",
        lambda _t: swap(eps=1e-300),
        InputError,
        r"eps: 1e-300 m is below the smallest separation frpqp certifies here, 1e-06 m",
    ),
    (
        "eps-below-precision",
        lambda _t: swap(initial=SWAP + 1e11, final=SWAP[::-1] + 1e11, eps=1.0),
        InputError,
        r"eps: 1 m is below the smallest separation frpqp certifies here, 100 m "
        r"\(eps >= 1e-06 m, and >= 1e-09 of the largest \|coordinate\|, 1e\+11 m\)",
    ),
    (
        "motion-too-fast",
        lambda _t: swap(1e10),
        InputError,
        r"T: vehicle 0 covers 2e\+11 m in T = 30 s \(the largest of its move, \|v\| T and \|a\| T\^2\), "
        r"a mean speed d / T of 6.67e\+09 m/s and a mean acceleration d / T\^2 of 2.22e\+08 m/s\^2; "
        r"frpqp certifies up to 100000 m/s and 100000 m/s\^2",
    ),
    (
        "T-milliseconds",
        lambda _t: swap(T=1e-3),
        InputError,
        r"T: vehicle 0 covers 20 m in T = 0.001 s .* mean acceleration d / T\^2 of 2e\+07 m/s\^2",
    ),
    (
        "boundary-speed-too-fast",
        lambda _t: swap(initial=Configuration(SWAP, v=[[1e6, 0.0], [0.0, 0.0]]), T=1.0),
        InputError,
        r"T: vehicle 0 covers 1e\+06 m in T = 1 s",
    ),
    # regions
    (
        "regions-int",
        lambda _t: solve(regions=5),
        InputError,
        r"regions: expected a sequence of regions \(each a Region, a dict with 'vehicle', 'lower' and "
        r"'upper', or a \(vehicle, lower, upper\) tuple\), got 5",
    ),
    (
        "regions-string",
        lambda _t: solve(regions="abc"),
        InputError,
        r"regions: expected a sequence of regions .*, got 'abc' \(a string\)",
    ),
    (
        "region-int",
        lambda _t: solve(regions=[5]),
        InputError,
        r"regions: each region is a Region, a dict or a \(vehicle, lower, upper\) tuple, got 5",
    ),
    (
        "region-vehicle-half",
        lambda _t: solve(regions=[(0.5, *BOX)]),
        InputError,
        r"regions.vehicle: expected an integer index, got 0.5",
    ),
    (
        "region-vehicle-bool",
        lambda _t: solve(regions=[(True, *BOX)]),
        InputError,
        r"regions.vehicle: expected an integer index, got True \(a bool\)",
    ),
    (
        "region-vehicle-string",
        lambda _t: solve(regions=[{"vehicle": "0", "lower": BOX[0], "upper": BOX[1]}]),
        InputError,
        r"regions.vehicle: expected an integer index, got '0' \(a string\)",
    ),
    # complex numbers
    (
        "complex-position",
        lambda _t: solve(initial=S + 0j),
        InputError,
        r"initial: p: expected real numbers, got complex",
    ),
    (
        "complex-position-list",
        lambda _t: solve(initial=[[0.0, 0.0], [20.0, 1j], [40.0, 0.0], [60.0, 0.0]]),
        InputError,
        r"initial: p: expected real numbers, got complex \(at index \(1, 1\)\)",
    ),
    (
        "complex-velocity",
        lambda _t: solve(initial=Configuration(S, v=np.zeros((4, 2), complex))),
        InputError,
        r"v: expected real numbers, got complex",
    ),
    (
        "complex-acceleration",
        lambda _t: solve(final=Configuration(G, a=np.zeros((4, 2), complex))),
        InputError,
        r"a: expected real numbers, got complex",
    ),
    ("complex-weights", lambda _t: solve(W=[1.0, 1.0, 1.0, 1j]), InputError, r"W: expected real numbers, got complex"),
    (
        "complex-region-bound",
        lambda _t: solve(regions=[(0, np.array(BOX[0]) + 0j, BOX[1])]),
        InputError,
        r"regions.lower: expected real numbers, got complex",
    ),
    ("complex-T", lambda _t: solve(T=30 + 0j), InputError, r"T: expected a real number, got complex \(30\+0j\)"),
    # bools and strings, one rule for every number
    ("string-T", lambda _t: solve(T="30"), InputError, r"T: expected a number, got '30' \(a string\)"),
    ("bool-eps", lambda _t: solve(eps=True), InputError, r"eps: expected a number, got True \(a bool\)"),
    ("bool-K", lambda _t: solve(K=True), InputError, r"K: expected an integer, got True \(a bool\)"),
    ("string-K", lambda _t: solve(K="4"), InputError, r"K: expected an integer, got '4' \(a string\)"),
    ("string-a_max", lambda _t: solve(a_max="1"), InputError, r"a_max: expected a number, got '1' \(a string\)"),
    ("bool-v_max", lambda _t: solve(v_max=True), InputError, r"v_max: expected a number, got True \(a bool\)"),
    (
        "bool-samples",
        lambda _t: solve(samples=True),
        InputError,
        r"samples: expected an integer >= 2, got True \(a bool\)",
    ),
    ("float-samples", lambda _t: solve(samples=20.0), InputError, r"samples: expected an integer >= 2, got 20.0"),
    ("bool-weights", lambda _t: solve(W=True), InputError, r"W: expected an array of numbers, got bools"),
    (
        "bool-in-weights",
        lambda _t: solve(W=[1.0, True, 1.0, 1.0]),
        InputError,
        r"W: expected an array of numbers, got True \(a bool\) at index \(1,\)",
    ),
    (
        "string-positions",
        lambda _t: solve(initial=[["0", "0"], ["20", "0"], ["40", "0"], ["60", "0"]]),
        InputError,
        r"initial: p: expected an array of numbers, got strings",
    ),
    (
        "string-region-bound",
        lambda _t: solve(regions=[(0, ["-100", "-100"], BOX[1])]),
        InputError,
        r"regions.lower: expected an array of numbers, got strings",
    ),
    ("string-tol", lambda _t: solve(tol="1e-4"), InputError, r"tol: expected a number, got '1e-4' \(a string\)"),
    ("bool-tol", lambda _t: solve(tol=True), InputError, r"tol: expected a number, got True \(a bool\)"),
    (
        "bool-max_iter",
        lambda _t: solve(max_iter=True),
        InputError,
        r"max_iter: expected a positive integer, got True \(a bool\)",
    ),
    (
        "float-max_iter",
        lambda _t: solve(max_iter=10.0),
        InputError,
        r"max_iter: expected a positive integer, got 10.0",
    ),
    ("int-assign", lambda _t: solve(assign=1), InputError, r"assign: expected True or False, got 1"),
    # ---- shapes, values, documents, units, libraries, exports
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
