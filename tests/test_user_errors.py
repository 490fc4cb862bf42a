"""Every user error on the command line is exit 2 and one line (issue 15, items 4, 6 and 8).

The ids are rows of docs/bad-inputs.md ("Command line"); a test holds the two together.
"""

import warnings
from pathlib import Path

import numpy as np
import pytest

from frpqp import paper
from frpqp.cli import main
from frpqp.io import dump_formations, dump_problem

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("user-errors")
    dump_problem(paper.problem("line", "diamond"), d / "problem.json")
    dump_formations(paper.formations, d / "formations.json")
    assert main(["solve", str(d / "problem.json"), "-o", str(d / "solution.json"), "-q"]) == 0
    argv = ["--no-progress", "library", "build", str(d / "formations.json"), "-o", str(d / "lib.json")]
    argv += ["--workers", "1", "--pairs", "line:diamond", "diamond:line", "diamond:wedge"]
    assert main(argv + ["--center", *map(str, paper.center)]) == 0
    return d


CASES = [
    (
        "cli-max-iter-negative",
        ["solve", "{problem}", "--max-iter", "-1"],
        "argument --max-iter: expected an integer >= 1, got -1",
    ),
    (
        "cli-max-iter-zero",
        ["solve", "{problem}", "--max-iter", "0"],
        "argument --max-iter: expected an integer >= 1, got 0",
    ),
    ("cli-tol-text", ["solve", "{problem}", "--tol", "x"], "argument --tol: expected a number, got 'x'"),
    (
        "cli-scheduler-garbage",
        ["library", "build", "{formations}", "-o", "{tmp}/l.json", "--scheduler", "garbage"],
        "scheduler: 'garbage' is not a scheduler address",
    ),
    (
        "cli-library-eps-zero",
        ["library", "build", "{formations}", "-o", "{tmp}/l.json", "--eps", "0"],
        "argument --eps: must be positive and finite, got 0",
    ),
    (
        "cli-seeds-negative",
        ["simulate", "{lib}", "--sequence", "line", "diamond", "--seeds", "-1"],
        "argument --seeds: expected an integer >= 0, got -1",
    ),
    (
        "cli-simulate-v-max-zero",
        ["simulate", "{lib}", "--sequence", "line", "diamond", "--v-max", "0"],
        "argument --v-max: must be positive and finite, got 0",
    ),
    (
        "cli-simulate-v-max-negative",
        ["simulate", "{lib}", "--sequence", "line", "diamond", "--v-max", "-3"],
        "argument --v-max: must be positive and finite, got -3",
    ),
    (
        "cli-simulate-gust-nan",
        ["simulate", "{lib}", "--sequence", "line", "diamond", "--wind", "0.1", "0", "--gust", "nan"],
        "argument --gust: must be finite and >= 0, got nan",
    ),
    (
        "cli-simulate-noise-negative",
        ["simulate", "{lib}", "--sequence", "line", "diamond", "--noise", "-1"],
        "argument --noise: must be finite and >= 0, got -1",
    ),
    (
        "cli-simulate-noise-nan",
        ["simulate", "{lib}", "--sequence", "line", "diamond", "--noise", "nan"],
        "argument --noise: must be finite and >= 0, got nan",
    ),
    (
        "cli-simulate-hold-negative",
        ["simulate", "{lib}", "--sequence", "line", "diamond", "--hold", "-1"],
        "argument --hold: must be finite and >= 0, got -1",
    ),
    (
        "cli-simulate-loss",
        ["simulate", "{lib}", "--sequence", "line", "diamond", "--loss", "1.5"],
        "argument --loss: must be a probability in [0, 1], got 1.5",
    ),
    (
        "cli-plot-unknown-formation",
        ["plot", "{lib}", "-o", "{tmp}/figs", "--kind", "html", "--sequence", "line", "hexagon"],
        "sequence[1]: unknown formation 'hexagon'",
    ),
    (
        "cli-plot-frames",
        ["plot", "{solution}", "-o", "{tmp}/figs", "--kind", "animation", "--frames", "100000000"],
        "argument --frames: expected an integer in [2, 10000], got 100000000",
    ),
    (
        "cli-export-tau-huge",
        ["export", "crazyswarm", "{solution}", "-o", "{tmp}/flight", "--tau", "1e9"],
        "tau: 1e+09 flies the solution (30 s) in 3e-08 s",
    ),
    (
        "cli-export-samples-tau-huge",
        ["export", "samples", "{solution}", "-o", "{tmp}/s.csv", "--tau", "1e9"],
        "tau: 1e+09 flies the solution (30 s) in 3e-08 s",
    ),
    (
        "cli-export-sequence-tau-huge",
        ["export", "crazyswarm", "{lib}", "--sequence", "line", "diamond", "-o", "{tmp}/flight", "--tau", "1e9"],
        "tau: 1e+09 flies edge line -> diamond (30 s) in 3e-08 s",
    ),
]


@pytest.mark.parametrize("name, argv, match", CASES, ids=[c[0] for c in CASES])
def test_user_error_is_exit_2_and_one_line(files, tmp_path, capsys, name, argv, match):
    subst = {
        "{problem}": files / "problem.json",
        "{formations}": files / "formations.json",
        "{solution}": files / "solution.json",
        "{lib}": files / "lib.json",
    }
    argv = [str(subst.get(a, a)).replace("{tmp}", str(tmp_path)) for a in argv]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no RuntimeWarning on the way (export --tau 1e9 printed three)
        code = main(["--no-progress", *argv])
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert code == 2 and out == "" and len(lines) == 1, err
    assert match in lines[0] and "internal error" not in lines[0]
    assert not (tmp_path / "flight").exists() and not (tmp_path / "s.csv").exists()


def test_cases_are_documented():
    doc = (ROOT / "docs" / "bad-inputs.md").read_text()
    missing = [name for name, *_ in CASES if f"`{name}`" not in doc]
    assert not missing, f"docs/bad-inputs.md lacks {missing}"


def test_plot_sequence_goes_through_the_formation_graph(files, tmp_path, capsys):
    """line -> wedge is no edge of the library: the viewer plays line -> diamond -> wedge, as export flies it."""
    import json
    import re

    code = main(["plot", str(files / "lib.json"), "-o", str(tmp_path), "--kind", "html", "--sequence", "line", "wedge"])
    assert code == 0, capsys.readouterr().err
    page = (tmp_path / "lib.html").read_text()
    data = json.loads(re.search(r'<script type="application/json" id="frpqp-data">(.*?)</script>', page, re.S).group(1))
    labels = [c["label"] for c in data["clips"]]
    assert labels[0] == "sequence: line \u2192 diamond \u2192 wedge", labels


def _flight_time(files, capsys, *extra):
    code = main(["--no-progress", "simulate", str(files / "lib.json"), "--sequence", "line", "diamond", *extra])
    err = capsys.readouterr().err
    assert code == 0, err
    return float(err.split("after ")[1].split(" s")[0])


def test_simulate_takes_a_speed_limit_alone(files, capsys):
    """--v-max without --a-max scales the flight: slower than the planned 40 s, the library having no limits."""
    plain = _flight_time(files, capsys)
    slow = _flight_time(files, capsys, "--v-max", "0.5")
    assert plain == pytest.approx(40.0, abs=0.05) and slow > 1.5 * plain
    accel = _flight_time(files, capsys, "--a-max", "0.05")
    assert accel > plain


def test_time_scale_with_one_limit():
    import frpqp

    sol = frpqp.solve_problem(paper.problem("line", "diamond"))
    c = sol.certificate
    assert frpqp.time_scale(sol, 0.5, None) == pytest.approx(0.5 / c.max_speed)
    assert frpqp.time_scale(sol, None, 0.05) == pytest.approx(np.sqrt(0.05 / c.max_accel))
    with pytest.raises(frpqp.InputError, match="give at least one limit"):
        frpqp.time_scale(sol, None, None)
