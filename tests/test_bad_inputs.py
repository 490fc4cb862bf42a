"""Bad input: every row of the table (``tests/_bad_inputs.py``), and what lies between the rows.

Every row of TABLE is a row of docs/bad-inputs.md (a test holds the two together). One rule
for numbers everywhere (``frpqp.problem._number`` / ``_integer``):
Python and numpy ints and floats, and 0-d numpy arrays of them, are numbers; bools, strings
and complex numbers are not.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from _bad_inputs import BOX, ROOT, SWAP, TABLE, G, S, circle, solve, swap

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
    Problem,
    Region,
    check_magnitudes,
)


@pytest.mark.parametrize("name, call, error, match", TABLE, ids=[c[0] for c in TABLE])
def test_bad_input(tmp_path, name, call, error, match):
    with pytest.raises(error, match=match) as info:
        call(tmp_path)
    assert isinstance(info.value, FrpqpError)


def test_every_row_is_documented():
    doc = (ROOT / "docs" / "bad-inputs.md").read_text()
    missing = [name for name, *_ in TABLE if f"`{name}`" not in doc]
    assert not missing, f"docs/bad-inputs.md lacks {missing}"


def test_ids_are_unique():
    ids = [name for name, *_ in TABLE]
    assert len(ids) == len(set(ids))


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
