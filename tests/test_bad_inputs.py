"""Bad input that used to escape (issue 10, item 4): magnitudes, complex numbers, bools and strings.

Every row of CASES is a row of docs/bad-inputs.md ("Magnitudes" and "Types"; a test holds the
two together). One rule for numbers everywhere (``frpqp.problem._number`` / ``_integer``):
Python and numpy ints and floats, and 0-d numpy arrays of them, are numbers; bools, strings
and complex numbers are not.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import frpqp
from frpqp import paper
from frpqp.errors import FrpqpError, InfeasibleError, InputError
from frpqp.io import DocumentError, load_problem, problem_to_dict
from frpqp.problem import (
    MAX_COORDINATE,
    MAX_MEAN_ACCEL,
    MAX_MEAN_SPEED,
    MIN_EPS,
    MIN_EPS_RATIO,
    Configuration,
    Problem,
    Region,
    check_magnitudes,
)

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


# id, call, error class, message (regex)
CASES = [
    # magnitudes
    (
        "position-1e200",
        lambda: swap(1e200),
        InputError,
        r"initial: p: a coordinate of 2e\+201 m \(at index \(1, 0\)\) is beyond what frpqp accepts "
        r"\(\|coordinate\| <= 1e\+12 m\); give positions in metres",
    ),
    (
        "position-1e-300",
        lambda: swap(1e-300),
        InputError,
        r"eps: 1e-299 m is below the smallest separation frpqp certifies here, 1e-06 m "
        r"\(eps >= 1e-06 m, and >= 1e-09 of the largest \|coordinate\|, 2e-299 m\)",
    ),
    (
        "eps-1e-300",
        lambda: swap(eps=1e-300),
        InputError,
        r"eps: 1e-300 m is below the smallest separation frpqp certifies here, 1e-06 m",
    ),
    (
        "eps-below-precision",
        lambda: swap(initial=SWAP + 1e11, final=SWAP[::-1] + 1e11, eps=1.0),
        InputError,
        r"eps: 1 m is below the smallest separation frpqp certifies here, 100 m "
        r"\(eps >= 1e-06 m, and >= 1e-09 of the largest \|coordinate\|, 1e\+11 m\)",
    ),
    (
        "motion-too-fast",
        lambda: swap(1e10),
        InputError,
        r"T: vehicle 0 covers 2e\+11 m in T = 30 s \(the largest of its move, \|v\| T and \|a\| T\^2\), "
        r"a mean speed d / T of 6.67e\+09 m/s and a mean acceleration d / T\^2 of 2.22e\+08 m/s\^2; "
        r"frpqp certifies up to 100000 m/s and 100000 m/s\^2",
    ),
    (
        "T-milliseconds",
        lambda: swap(T=1e-3),
        InputError,
        r"T: vehicle 0 covers 20 m in T = 0.001 s .* mean acceleration d / T\^2 of 2e\+07 m/s\^2",
    ),
    (
        "boundary-speed-too-fast",
        lambda: swap(initial=Configuration(SWAP, v=[[1e6, 0.0], [0.0, 0.0]]), T=1.0),
        InputError,
        r"T: vehicle 0 covers 1e\+06 m in T = 1 s",
    ),
    # regions
    (
        "regions-int",
        lambda: solve(regions=5),
        InputError,
        r"regions: expected a sequence of regions \(each a Region, a dict with 'vehicle', 'lower' and "
        r"'upper', or a \(vehicle, lower, upper\) tuple\), got 5",
    ),
    (
        "regions-string",
        lambda: solve(regions="abc"),
        InputError,
        r"regions: expected a sequence of regions .*, got 'abc' \(a string\)",
    ),
    (
        "region-int",
        lambda: solve(regions=[5]),
        InputError,
        r"regions: each region is a Region, a dict or a \(vehicle, lower, upper\) tuple, got 5",
    ),
    (
        "region-vehicle-half",
        lambda: solve(regions=[(0.5, *BOX)]),
        InputError,
        r"regions.vehicle: expected an integer index, got 0.5",
    ),
    (
        "region-vehicle-bool",
        lambda: solve(regions=[(True, *BOX)]),
        InputError,
        r"regions.vehicle: expected an integer index, got True \(a bool\)",
    ),
    (
        "region-vehicle-string",
        lambda: solve(regions=[{"vehicle": "0", "lower": BOX[0], "upper": BOX[1]}]),
        InputError,
        r"regions.vehicle: expected an integer index, got '0' \(a string\)",
    ),
    # complex numbers
    (
        "complex-position",
        lambda: solve(initial=S + 0j),
        InputError,
        r"initial: p: expected real numbers, got complex",
    ),
    (
        "complex-position-list",
        lambda: solve(initial=[[0.0, 0.0], [20.0, 1j], [40.0, 0.0], [60.0, 0.0]]),
        InputError,
        r"initial: p: expected real numbers, got complex \(at index \(1, 1\)\)",
    ),
    (
        "complex-velocity",
        lambda: solve(initial=Configuration(S, v=np.zeros((4, 2), complex))),
        InputError,
        r"v: expected real numbers, got complex",
    ),
    (
        "complex-acceleration",
        lambda: solve(final=Configuration(G, a=np.zeros((4, 2), complex))),
        InputError,
        r"a: expected real numbers, got complex",
    ),
    ("complex-weights", lambda: solve(W=[1.0, 1.0, 1.0, 1j]), InputError, r"W: expected real numbers, got complex"),
    (
        "complex-region-bound",
        lambda: solve(regions=[(0, np.array(BOX[0]) + 0j, BOX[1])]),
        InputError,
        r"regions.lower: expected real numbers, got complex",
    ),
    ("complex-T", lambda: solve(T=30 + 0j), InputError, r"T: expected a real number, got complex \(30\+0j\)"),
    # bools and strings, one rule for every number
    ("string-T", lambda: solve(T="30"), InputError, r"T: expected a number, got '30' \(a string\)"),
    ("bool-eps", lambda: solve(eps=True), InputError, r"eps: expected a number, got True \(a bool\)"),
    ("bool-K", lambda: solve(K=True), InputError, r"K: expected an integer, got True \(a bool\)"),
    ("string-K", lambda: solve(K="4"), InputError, r"K: expected an integer, got '4' \(a string\)"),
    ("string-a_max", lambda: solve(a_max="1"), InputError, r"a_max: expected a number, got '1' \(a string\)"),
    ("bool-v_max", lambda: solve(v_max=True), InputError, r"v_max: expected a number, got True \(a bool\)"),
    (
        "bool-samples",
        lambda: solve(samples=True),
        InputError,
        r"samples: expected an integer >= 2, got True \(a bool\)",
    ),
    ("float-samples", lambda: solve(samples=20.0), InputError, r"samples: expected an integer >= 2, got 20.0"),
    ("bool-weights", lambda: solve(W=True), InputError, r"W: expected an array of numbers, got bools"),
    (
        "bool-in-weights",
        lambda: solve(W=[1.0, True, 1.0, 1.0]),
        InputError,
        r"W: expected an array of numbers, got True \(a bool\) at index \(1,\)",
    ),
    (
        "string-positions",
        lambda: solve(initial=[["0", "0"], ["20", "0"], ["40", "0"], ["60", "0"]]),
        InputError,
        r"initial: p: expected an array of numbers, got strings",
    ),
    (
        "string-region-bound",
        lambda: solve(regions=[(0, ["-100", "-100"], BOX[1])]),
        InputError,
        r"regions.lower: expected an array of numbers, got strings",
    ),
    ("string-tol", lambda: solve(tol="1e-4"), InputError, r"tol: expected a number, got '1e-4' \(a string\)"),
    ("bool-tol", lambda: solve(tol=True), InputError, r"tol: expected a number, got True \(a bool\)"),
    (
        "bool-max_iter",
        lambda: solve(max_iter=True),
        InputError,
        r"max_iter: expected a positive integer, got True \(a bool\)",
    ),
    (
        "float-max_iter",
        lambda: solve(max_iter=10.0),
        InputError,
        r"max_iter: expected a positive integer, got 10.0",
    ),
    ("int-assign", lambda: solve(assign=1), InputError, r"assign: expected True or False, got 1"),
]


@pytest.mark.parametrize("name, call, error, match", CASES, ids=[c[0] for c in CASES])
def test_bad_input(name, call, error, match):
    with pytest.raises(error, match=match) as info:
        call()
    assert isinstance(info.value, FrpqpError)
    assert str(info.value).split(":")[0].replace("_", "").replace(".", "").isalpha()  # names the argument


def test_cases_are_documented():
    doc = (ROOT / "docs" / "bad-inputs.md").read_text()
    missing = [name for name, *_ in CASES if f"`{name}`" not in doc]
    assert not missing, f"docs/bad-inputs.md lacks {missing}"


def test_complex_time_is_refused():
    sol = solve()
    with pytest.raises(InputError, match=r"t: expected real numbers, got complex"):
        sol.position(np.array([1.0 + 1.0j]))


# --------------------------------------------------------------------------- magnitudes


@pytest.mark.parametrize("k", range(-300, 301, 20))
@pytest.mark.parametrize("problem", [swap, circle], ids=["swap2", "circle4"])
def test_scaled_swaps_certify_or_are_refused(problem, k):
    """Positions and eps scaled by 10**k, T = 30 s: a certified answer or an InputError, nothing else."""
    try:
        sol = problem(10.0**k)
    except InputError:
        assert not -6 <= k <= 3  # the scales that work must not be refused
        return
    assert sol.certificate.holds


@pytest.mark.parametrize("k", range(-6, 10))
def test_scaled_in_space_and_time_certify_or_are_refused(k):
    """Positions and eps scaled by 10**k and T by 10**(k/2) (the same accelerations): all accepted, all certify."""
    assert swap(10.0**k, T=30.0 * 10.0 ** (k / 2)).certificate.holds


EVERYDAY = [
    pytest.param({"eps": 1e-3}, id="eps-1e-3"),
    pytest.param({"eps": 100.0, "initial": SWAP * 20, "final": SWAP[::-1] * 20}, id="eps-100"),
    pytest.param({"T": 1.0}, id="T-1"),
    pytest.param({"T": 1000.0}, id="T-1000"),
    pytest.param({"initial": SWAP + 1e6, "final": SWAP[::-1] + 1e6}, id="positions-1e6"),
    pytest.param({"initial": SWAP - 1e6, "final": SWAP[::-1] - 1e6, "eps": 1e-3}, id="positions-1e6-eps-1e-3"),
    pytest.param({"initial": SWAP * 5e4, "final": SWAP[::-1] * 5e4, "T": 1000.0, "eps": 1e3}, id="move-1e6-m"),
    pytest.param({"initial": SWAP * 1e-3, "final": SWAP[::-1] * 1e-3, "T": 1.0, "eps": 1e-3}, id="millimetres"),
]


@pytest.mark.parametrize("kw", EVERYDAY)
def test_everyday_inputs_still_solve(kw):
    assert swap(**kw).certificate.holds


def test_bounds_are_the_documented_ones():
    assert (MAX_COORDINATE, MIN_EPS, MIN_EPS_RATIO, MAX_MEAN_SPEED, MAX_MEAN_ACCEL) == (1e12, 1e-6, 1e-9, 1e5, 1e5)
    doc = (ROOT / "docs" / "bad-inputs.md").read_text()
    for text in ("1e12 m", "1e-6 m", "1e-9", "1e5 m/s", "1e5 m/s^2"):
        assert text in doc


def test_a_problem_takes_what_solve_refuses():
    """Problem keeps eps = 1e-9 and a millisecond T (certify, check_units, files); solve refuses them."""
    tiny = Problem(SWAP, SWAP[::-1], T=30.0, eps=1e-9)
    fast = Problem(SWAP, SWAP[::-1], T=1e-3, eps=10.0)
    for problem, match in ((tiny, r"^eps: "), (fast, r"^T: ")):
        with pytest.raises(InputError, match=match):
            check_magnitudes(problem)
        with pytest.raises(InputError, match=match):
            frpqp.solve_problem(problem)


def test_one_vehicle_has_no_separation_to_check():
    check_magnitudes(Problem(SWAP[:1], SWAP[1:], T=30.0, eps=1e-300))


def test_the_bounds_themselves_are_accepted():
    top = MAX_COORDINATE
    Problem([[top, -top]], [[-top, top]], T=1e9, eps=1.0)
    with pytest.raises(InputError, match=r"final: p: a coordinate of -1e\+12 m \(at index \(0, 1\)\)"):
        Problem([[0.0, 0.0]], [[0.0, -top * (1 + 1e-15)]], T=1e9, eps=1.0)
    check_magnitudes(Problem(SWAP, SWAP[::-1], T=30.0, eps=MIN_EPS))
    check_magnitudes(Problem(SWAP + 1e10, SWAP[::-1] + 1e10, T=30.0, eps=MIN_EPS_RATIO * (1e10 + 20)))
    check_magnitudes(Problem(SWAP, SWAP[::-1], T=np.sqrt(20.0 / MAX_MEAN_ACCEL) * (1 + 1e-12), eps=10.0))
    check_magnitudes(Problem(SWAP * 5e6, SWAP[::-1] * 5e6, T=1e8 / MAX_MEAN_SPEED * (1 + 1e-12), eps=10.0))


def test_a_file_with_a_far_coordinate_names_its_path(tmp_path):
    doc = problem_to_dict(paper.problem("line", "diamond"))
    doc["initial"]["p"][0][0] = 1e13
    path = tmp_path / "p.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(DocumentError, match=r"\$\.initial: p: a coordinate of 1e\+13 m"):
        load_problem(path)


def test_raw_errors_no_longer_escape_at_extreme_scales():
    """The escapes of the issue: a LinAlgError from eigvals (1e200), an infeasibility (1e-300)."""
    for scale in (1e200, 1e-300):
        with pytest.raises(InputError):
            swap(scale)
    with pytest.raises(InputError):
        swap(1e20)  # was InfeasibleError: "the speed, acceleration or region bounds cannot all hold"
    assert not issubclass(InputError, InfeasibleError)


# --------------------------------------------------------------------------- what passes


@pytest.mark.parametrize(
    "kw",
    [
        pytest.param({"K": np.int64(5)}, id="numpy-int-K"),
        pytest.param({"K": np.array(5)}, id="0d-array-K"),
        pytest.param({"T": np.array(30.0), "eps": np.float32(10.0)}, id="0d-array-T-float32-eps"),
        pytest.param({"T": 30, "eps": 10}, id="python-ints"),
        pytest.param({"W": np.float64(2.0), "a_max": np.int32(5), "v_max": np.array(20.0)}, id="numpy-W-limits"),
        pytest.param({"samples": np.uint8(20)}, id="numpy-samples"),
        pytest.param({"tol": np.float64(1e-3), "max_iter": np.int32(50), "assign": np.True_}, id="numpy-solve-args"),
        pytest.param({"regions": [(np.int64(1), *BOX)]}, id="numpy-int-vehicle"),
        pytest.param({"regions": [Region(2, *BOX)]}, id="region-object"),
        pytest.param({"regions": [{"vehicle": 3, "lower": BOX[0], "upper": BOX[1]}]}, id="region-dict"),
        pytest.param({"initial": S.tolist(), "final": [tuple(g) for g in G]}, id="nested-lists"),
        pytest.param({"initial": S.astype(np.float32), "W": np.arange(1, 5)}, id="float32-positions-int-weights"),
    ],
)
def test_numbers_of_every_accepted_kind_pass(kw):
    assert solve(**kw).certificate.holds


def test_integers_are_taken_as_integers():
    problem = Problem(S, G, T=30, eps=10, K=np.int16(6), samples=np.int64(30), regions=[(np.uint8(2), *BOX)])
    assert type(problem.K) is int and type(problem.samples) is int and type(problem.regions[0].vehicle) is int
    assert type(problem.T) is float and type(problem.eps) is float
