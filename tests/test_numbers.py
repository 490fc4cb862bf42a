"""One number rule (frpqp.numbers), the same at every boundary: API, documents, library, CLI (issue 15, item 9)."""

import ast
import json
import math
from pathlib import Path

import numpy as np
import pytest

import frpqp
from frpqp import numbers
from frpqp.cli import main

PACKAGE = Path(frpqp.__file__).resolve().parent
START = np.array([[0.0, 0.0], [30.0, 0.0], [15.0, 20.0]])


@pytest.mark.parametrize(
    "value, ok",
    [
        (2, True),
        (2.5, True),
        (np.float32(2.0), True),
        (np.array(3.0), True),
        (True, False),
        ("2", False),
        (0, False),
        (-1, False),
        (math.inf, False),
        (math.nan, False),
        (1 + 0j, False),
        ([2.0], False),
    ],
)
def test_positive_is_one_rule_for_api_library_and_min_time(value, ok):
    """The same values pass positive_scalar, Problem(v_max=...), build_library(v_max=...) and solve_min_time."""
    from frpqp.hybrid.library import build_library

    calls = [
        lambda: numbers.positive_scalar(value, "v_max"),
        lambda: frpqp.Problem(START, START[[1, 2, 0]], T=30, eps=10, v_max=value),
        lambda: frpqp.time_scale(frpqp.solve(START, START[[1, 2, 0]], T=30, eps=10), value, None),
    ]
    if not ok:
        calls.append(lambda: build_library({"a": START, "b": START[[1, 2, 0]]}, v_max=value, workers=1, progress=False))
        calls.append(lambda: frpqp.solve_min_time(START, START[[1, 2, 0]], 10, v_max=value))
    for call in calls:
        if ok:
            call()
        else:
            with pytest.raises(frpqp.InputError, match=r"^v_max: "):
                call()


@pytest.mark.parametrize("text", ["0", "-1", "nan", "inf", "x", "1e400"])
def test_the_cli_refuses_what_the_api_refuses(tmp_path, capsys, text):
    from frpqp import paper
    from frpqp.io import dump_formations

    dump_formations(paper.formations, tmp_path / "f.json")
    with pytest.raises(frpqp.InputError, match=r"^v_max: "):
        numbers.positive_scalar(float(text) if text != "x" else text, "v_max")
    code = main(["library", "build", str(tmp_path / "f.json"), "-o", str(tmp_path / "l.json"), "--v-max", text])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and "argument --v-max: " in err
    assert not (tmp_path / "l.json").exists()


@pytest.mark.parametrize("value", [True, "30", math.nan, math.inf, None])
def test_documents_refuse_what_the_api_refuses(tmp_path, value):
    from frpqp.io import DocumentError, load_problem, problem_to_dict

    doc = problem_to_dict(frpqp.Problem(START, START[[1, 2, 0]], T=30, eps=10))
    doc["T"] = value
    path = tmp_path / "p.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(DocumentError, match=r"\$(\.T)?: "):  # NaN and inf: not JSON at all
        load_problem(path)
    with pytest.raises(frpqp.InputError, match=r"^T: "):
        frpqp.Problem(START, START[[1, 2, 0]], T=value, eps=10)


#: Modules that still test ``isinstance(x, bool)`` themselves, and why: JSON kinds in messages, another team's code.
ALLOWED = {
    "io/document.py": "JSON kinds (a boolean, null) in the document loader's words; its numbers go through the rule",
    "io/solution.py": "the kinds of history entries (number, string, boolean, null)",
    "io/library.py": "the JSON integers of a library's params",
    "io/skybrush.py": "a hold in whole milliseconds",
    "io/sequence.py": "a hold in seconds with its own range",
    "instances/swarm.py": "vehicle counts of the swarm generator",
    "instances/shapes.py": "vehicle counts of the show shapes",
}


def test_no_other_module_writes_its_own_number_check():
    found = set()
    for path in PACKAGE.rglob("*.py"):
        rel = path.relative_to(PACKAGE).as_posix()
        if rel == "numbers.py":
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "isinstance" and len(node.args) == 2:
                kinds = node.args[1]
                names = [getattr(e, "id", getattr(e, "attr", None)) for e in getattr(kinds, "elts", [kinds])]
                if "bool" in names or "bool_" in names:
                    found.add(rel)
    assert found <= set(ALLOWED), f"number checks outside frpqp.numbers: {sorted(found - set(ALLOWED))}"
