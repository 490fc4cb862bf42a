"""The frpqp command line: every verb, exit codes, one-line errors."""

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import frpqp
from frpqp import paper
from frpqp.cli import build_parser, main
from frpqp.io import dump_formations, dump_problem, load_library, load_solution, problem_to_dict, write_json_atomic

VERBS = [
    [],
    ["solve"],
    ["library"],
    ["library", "build"],
    ["library", "show"],
    ["simulate"],
    ["plot"],
    ["export"],
    ["export", "crazyswarm"],
    ["export", "samples"],
    ["paper"],
]


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("cli")
    dump_problem(paper.problem("line", "diamond"), d / "problem.json")
    dump_formations(paper.formations, d / "formations.json")
    assert main(["solve", str(d / "problem.json"), "-o", str(d / "solution.json"), "-q"]) == 0
    return d


def run(argv, capsys):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def one_line(err):
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


# --------------------------------------------------------------------------- help


@pytest.mark.parametrize("verb", VERBS, ids=lambda v: " ".join(v) or "frpqp")
def test_help_of_every_verb_has_examples(verb, capsys):
    with pytest.raises(SystemExit) as exc:
        build_parser().parse_args([*verb, "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert "examples:" in out and "frpqp " + " ".join(verb) in out


def test_main_returns_0_for_help_and_version(capsys):
    assert main(["--help"]) == 0
    assert main(["--version"]) == 0
    assert "frpqp 0." in capsys.readouterr().out


# --------------------------------------------------------------------------- solve


def test_solve_writes_a_certified_solution(files, capsys):
    code, out, err = run(["solve", files / "problem.json", "-o", files / "s2.json"], capsys)
    assert code == 0 and out == ""
    assert one_line(err).startswith("solved -> ")
    sol = load_solution(files / "s2.json")
    assert sol.certificate.holds and sol.certificate.min_separation >= paper.eps * (1 - 1e-9)


def test_solve_to_stdout_is_only_the_document(files, capsys):
    code, out, err = run(["solve", files / "problem.json", "--backend", "daqp,osqp", "-q"], capsys)
    assert code == 0 and err == ""
    doc = json.loads(out)
    assert doc["format"] == "frpqp.solution" and doc["backend"] == "daqp"


def test_solve_with_goal_assignment(tmp_path, capsys):
    start = paper.center + paper.formations["line"]
    goal = start[::-1]  # every vehicle to the far end: assignment keeps them in place
    path = write_json_atomic(problem_to_dict(frpqp.Problem(start, goal, T=30, eps=10)), tmp_path / "p.json")
    code, _, _ = run(["solve", path, "-o", tmp_path / "s.json", "--assign", "-q"], capsys)
    assert code == 0
    sol = load_solution(tmp_path / "s.json")
    assert sorted(sol.permutation.tolist()) == [0, 1, 2, 3]
    assert sol.permutation.tolist() == [3, 2, 1, 0]
    assert sol.certificate.holds


def _problem_doc(**changes):
    doc = problem_to_dict(paper.problem("line", "diamond"))
    doc.update(changes)
    return doc


def test_infeasible_limits_exit_1_with_diagnosis(tmp_path, capsys):
    path = write_json_atomic(_problem_doc(v_max=0.1), tmp_path / "p.json")
    code, _, err = run(["solve", path], capsys)
    line = one_line(err)
    assert code == 1
    assert "infeasible (speed)" in line and "vehicle" in line and "violation" in line and "T >=" in line


def test_infeasible_from_the_solver_exit_1(tmp_path, capsys):
    path = write_json_atomic(_problem_doc(a_max=0.05), tmp_path / "p.json")
    code, _, err = run(["solve", path, "--no-unit-check"], capsys)
    assert code == 1 and "infeasible" in one_line(err)


@pytest.mark.parametrize(
    "mutate, match",
    [
        (lambda d: d.update(version=2), r"\$\.version: unsupported version 2"),
        (lambda d: d["initial"]["p"][2].append(1.0), r"\$\.initial\.p\[2\]: expected 2 numbers, got 3"),
        (lambda d: d.update(T="30"), r"\$\.T: expected a number"),
        (lambda d: d.update(K=3), r"\$\.K: must be >= 4"),
        (lambda d: d.update(eps=1000.0), r"\$\.initial: vehicles \d and \d are .* less than eps"),
        (lambda d: d.update(colour="red"), r"\$\.colour: unknown field"),
        (lambda d: d.update(T=1e-6), r"T: vehicle \d moves .*\(over 1000 g\)"),
    ],
)
def test_bad_problem_documents_exit_2_one_line(tmp_path, capsys, mutate, match):
    doc = _problem_doc()
    mutate(doc)
    path = tmp_path / "p.json"
    path.write_text(json.dumps(doc))
    code, out, err = run(["solve", path], capsys)
    assert code == 2 and out == ""
    line = one_line(err)
    assert line.startswith("frpqp solve: error: ")
    assert re.search(match, line), line


@pytest.mark.parametrize(
    "text, match",
    [
        ('{"format": "frpqp.problem", "version": 1, "initial": {"p": [[0, 0]', "truncated JSON"),
        ("{not json}", "malformed JSON"),
        ("[1, 2]", "expected a JSON object"),
    ],
)
def test_malformed_files_exit_2(tmp_path, capsys, text, match):
    path = tmp_path / "p.json"
    path.write_text(text)
    code, _, err = run(["solve", path], capsys)
    assert code == 2 and match in one_line(err) and "docs/file-formats.md" in err


@pytest.mark.parametrize(
    "argv, match",
    [
        (["solve", "missing.json"], "no such file (check the path)"),
        (["solve"], "the following arguments are required: PROBLEM.json"),
        (["solve", "{problem}", "--backend", "nosuch"], "unknown QP solver 'nosuch'"),
        (["solve", "{problem}", "--max-iter", "0"], "argument --max-iter: expected an integer >= 1, got 0"),
        (["solve", "{problem}", "--tol", "x"], "argument --tol: expected a number, got 'x'"),
        (["frobnicate"], "invalid choice: 'frobnicate'"),
        (
            ["library", "build", "{formations}", "-o", "{tmp}/l.json", "--pairs", "line-wedge"],
            "--pairs: expected FROM:TO",
        ),
        (
            ["library", "build", "{formations}", "-o", "{tmp}/l.json", "--pairs", "line:hexagon"],
            "unknown formation 'hexagon'",
        ),
        (["library", "show", "missing.json"], "no such file"),
        (["export", "samples", "{solution}", "-o", "{tmp}/s.csv", "--rate", "-1"], "rate"),
        (["simulate", "{solution}", "--sequence", "line", "diamond"], "$.format"),
    ],
)
def test_user_errors_are_one_line_exit_2(files, tmp_path, capsys, argv, match):
    subst = {
        "{problem}": files / "problem.json",
        "{formations}": files / "formations.json",
        "{solution}": files / "solution.json",
    }
    argv = [str(subst.get(a, a)).replace("{tmp}", str(tmp_path)) for a in argv]
    code, out, err = run(argv, capsys)
    assert code == 2 and out == ""
    assert match in one_line(err)


def test_debug_shows_the_exception(files):
    with pytest.raises(FileNotFoundError):
        main(["--debug", "solve", "missing.json"])


# --------------------------------------------------------------------------- the other verbs


@pytest.fixture(scope="module")
def library(files):
    out = files / "lib.json"
    assert (
        main(
            [
                "--no-progress",
                "library",
                "build",
                str(files / "formations.json"),
                "-o",
                str(out),
                "--workers",
                "1",
                "--pairs",
                "line:diamond",
                "diamond:line",
                "--center",
                *map(str, paper.center),
            ]
        )
        == 0
    )
    return out


def test_library_build_and_show(library, capsys):
    lib = load_library(library)
    assert list(lib.entries) == [("line", "diamond"), ("diamond", "line")]
    assert lib[("diamond", "line")].solver_status == "time reversal of line->diamond"
    code, out, _ = run(["library", "show", library], capsys)
    assert code == 0 and "line -> diamond: J = " in out


def test_library_build_no_mirror_solves_both_ways(files, tmp_path, capsys):
    out = tmp_path / "lib.json"
    code, _, err = run(
        [
            "--no-progress",
            "library",
            "build",
            files / "formations.json",
            "-o",
            out,
            "--workers",
            "1",
            "--pairs",
            "line:diamond",
            "diamond:line",
            "--no-mirror",
        ],
        capsys,
    )
    assert code == 0, err
    assert all("time reversal" not in e.solver_status for e in load_library(out).entries.values())


def test_simulate_writes_run_summaries(library, tmp_path, capsys):
    out = tmp_path / "runs.json"
    code, _, err = run(
        [
            "--no-progress",
            "simulate",
            library,
            "--sequence",
            "line",
            "diamond",
            "--runs",
            "2",
            "--dt",
            "0.05",
            "--hold",
            "1",
            "--wind",
            "0.1",
            "0",
            "--gust",
            "0.1",
            "--wind-vehicles",
            "0",
            "-o",
            out,
        ],
        capsys,
    )
    assert code == 0, err
    doc = json.loads(out.read_text())
    assert [r["seed"] for r in doc["runs"]] == [0, 1]
    assert all(r["status"] == "completed" for r in doc["runs"])
    assert doc["runs"][0]["modes"] == ["keep:line", "reconf:line->diamond", "keep:diamond"]


def test_simulate_unknown_formation_exit_2(library, capsys):
    code, _, err = run(["simulate", library, "--sequence", "line", "hexagon"], capsys)
    assert code == 2 and "unknown formation 'hexagon'" in one_line(err)


def test_export_crazyswarm_and_samples(files, tmp_path, capsys):
    code, _, err = run(
        [
            "export",
            "crazyswarm",
            files / "solution.json",
            "-o",
            tmp_path / "cf",
            "--names",
            "a",
            "b",
            "c",
            "d",
            "--scale",
            "0.05",
        ],
        capsys,
    )
    assert code == 0 and "max position error" in err
    assert sorted(p.name for p in (tmp_path / "cf").iterdir()) == ["a.csv", "b.csv", "c.csv", "d.csv", "summary.json"]
    code, _, _ = run(["export", "samples", files / "solution.json", "-o", tmp_path / "s.csv", "--rate", "2"], capsys)
    rows = (tmp_path / "s.csv").read_text().splitlines()
    assert code == 0 and rows[0].startswith("t,vehicle,x,y") and len(rows) == 1 + 4 * 61


def test_plot_writes_files(files, tmp_path, capsys):
    code, _, err = run(["plot", files / "solution.json", "-o", tmp_path, "--kind", "paths", "separation"], capsys)
    assert code == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["solution_paths.png", "solution_separation.png"]


@pytest.mark.slow
def test_paper_end_to_end(files, library, tmp_path, capsys):
    code, _, err = run(["--no-progress", "paper", "-o", tmp_path, "--communication", "sync"], capsys)
    assert code == 0, err
    assert "sync: completed" in err
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["automaton_sync.png", "figure5_sync.png", "figure6_sync.png", "library.json"]
    assert len(load_library(tmp_path / "library.json").entries) == 4


# --------------------------------------------------------------------------- a real process


@pytest.mark.slow
def test_console_script_in_a_subprocess(files, tmp_path):
    exe = shutil.which("frpqp", path=str(Path(sys.executable).parent))
    cmd = [exe] if exe else [sys.executable, "-m", "frpqp.cli"]
    ok = subprocess.run([*cmd, "solve", str(files / "problem.json"), "-q"], capture_output=True, text=True, timeout=120)
    assert ok.returncode == 0, ok.stderr
    doc = json.loads(ok.stdout)
    expected = load_solution(files / "solution.json").pos_coeffs
    np.testing.assert_allclose(doc["pos_coeffs"], expected, rtol=0, atol=1e-12)
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "frpqp.problem", "version": 1, "initial": ')
    res = subprocess.run([*cmd, "solve", str(bad)], capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and res.stdout == ""
    assert "truncated JSON" in one_line(res.stderr)
