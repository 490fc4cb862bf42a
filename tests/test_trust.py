"""What is stored is not trusted, what is flown is what is claimed (issue 15, items 1 and 3).

The ids are rows of docs/bad-inputs.md ("Stored and flown"); a test holds the two together.
"""

import json
import os
from pathlib import Path

import numpy as np
import pytest

import frpqp
from frpqp import paper
from frpqp.cli import main
from frpqp.errors import DocumentError, InputError
from frpqp.io import (
    dump_library,
    dump_solution,
    export_crazyswarm,
    export_crazyswarm_sequence,
    load_solution,
)

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    d = tmp_path_factory.mktemp("trust")
    sol = frpqp.solve_problem(paper.problem("line", "diamond"))
    dump_solution(sol, d / "sol.json")
    return sol, d


def _edited(d, name, edit):
    doc = json.loads((d / "sol.json").read_text())
    edit(doc)
    path = d / name
    path.write_text(json.dumps(doc))
    return path


def _raise_eps(doc):
    doc["problem"]["eps"] = 10.5  # the certified minimum is 10.0013


def _raise_eps_and_its_record(doc):
    doc["problem"]["eps"] = 10.5
    doc["certificate"]["eps"] = 10.5


def _sphere_on_a_path(sol):
    def edit(doc):
        center = sol.position(0.5 * sol.T)[0]
        doc["problem"]["obstacles"] = [{"kind": "sphere", "center": center.tolist(), "radius": 3.0}]

    return edit


def _min_separation_99(doc):
    doc["certificate"]["min_separation"] = 99.0


CASES = [
    ("stored-eps-edited", _raise_eps, r"\$\.certificate\.eps: the stored certificate was checked against eps = 10"),
    ("stored-holds-edited", _raise_eps_and_its_record, r"\$\.certificate\.holds: stored true, but re-certified"),
    ("stored-min-separation-edited", _min_separation_99, r"\$\.certificate\.min_separation: stored 99, but the "),
]


@pytest.mark.parametrize("name, edit, match", CASES, ids=[c[0] for c in CASES])
def test_a_stored_certificate_that_disagrees_is_refused(solved, name, edit, match):
    sol, d = solved
    with pytest.raises(DocumentError, match=match):
        load_solution(_edited(d, f"{name}.json", edit))


def test_an_obstacle_added_on_a_path_is_found(solved):
    """stored-obstacle-added: a sphere on a vehicle's path; the stored certificate knows no obstacle."""
    sol, d = solved
    path = _edited(d, "sphere.json", _sphere_on_a_path(sol))
    with pytest.raises(
        DocumentError, match=r"\$\.certificate\.obstacle_clearance: stored inf, but the trajectory's is -3"
    ):
        load_solution(path)


def test_a_loaded_certificate_is_the_fresh_one(solved):
    sol, d = solved
    back = load_solution(d / "sol.json")
    assert back.certificate.holds and back.certificate.separation_error_bound > 0
    assert back.certificate.min_separation == pytest.approx(sol.certificate.min_separation, rel=1e-12)


def test_export_of_an_edited_document_writes_nothing(solved, tmp_path, capsys):
    sol, d = solved
    path = _edited(d, "eps.json", _raise_eps_and_its_record)
    code = main(["export", "crazyswarm", str(path), "-o", str(tmp_path / "flight")])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and "$.certificate.holds" in err
    assert not (tmp_path / "flight").exists()


def test_export_certifies_what_it_flies(solved, tmp_path):
    """A solution object whose certificate was tampered with is certified anew; summary.json says so."""
    from dataclasses import replace

    sol, _ = solved
    fake = replace(sol, certificate=replace(sol.certificate, min_separation=99.0))
    res = export_crazyswarm(fake, tmp_path / "flight", scale=0.5)
    summary = json.loads(res.summary.read_text())["separation"]
    assert summary["certified_min_separation"] == pytest.approx(0.5 * sol.certificate.min_separation, rel=1e-12)
    assert "certified anew" in summary["verified"]
    worse = replace(sol, problem=replace(sol.problem, eps=10.5))
    with pytest.raises(InputError, match="does not hold its bounds when certified anew"):
        export_crazyswarm(worse, tmp_path / "other")
    assert not (tmp_path / "other").exists()


@pytest.fixture(scope="module")
def library(tmp_path_factory):
    from frpqp.hybrid.library import build_library

    d = tmp_path_factory.mktemp("trust-lib")
    forms = {k: paper.formations[k] for k in ("line", "diamond")}
    pole = frpqp.Cylinder([65.0, 87.5], 4.0)  # absolute, 30 m north of the group center: clear of every path
    lib = build_library(forms, T=30.0, eps=10.0, center=paper.center, obstacles=[pole], workers=1, progress=False)
    dump_library(lib, d / "lib.json")
    return lib, d


def test_library_show_refuses_an_edited_edge(library, capsys):
    lib, d = library
    doc = json.loads((d / "lib.json").read_text())
    doc["edges"][0]["certificate"]["min_separation"] = 99.0
    (d / "edited.json").write_text(json.dumps(doc))
    code = main(["library", "show", str(d / "edited.json")])
    err = capsys.readouterr().err
    assert code == 2 and r"$.edges[0].certificate.min_separation: stored 99" in err
    assert main(["library", "show", str(d / "lib.json")]) == 0
    assert "computed anew on load" in capsys.readouterr().out


def test_sequence_with_another_center_than_the_absolute_obstacle_is_refused(library, tmp_path):
    """export-center-moves-obstacle: around another center the certified clearance is not the flown one."""
    lib, _ = library
    with pytest.raises(InputError, match=r"^center: the library's obstacles are absolute"):
        export_crazyswarm_sequence(lib, ["line", "diamond"], tmp_path / "flight", center=[65.0, 87.5])
    assert not (tmp_path / "flight").exists()
    export_crazyswarm_sequence(lib, ["line", "diamond"], tmp_path / "flight", center=paper.center)


def test_fewer_vehicles_leave_no_unlisted_file(tmp_path):
    start = np.array([[0.0, 0.0], [30.0, 0.0], [15.0, 20.0]])
    three = frpqp.solve(start, start[[1, 2, 0]], T=30, eps=10)
    two = frpqp.solve(start[:2], start[[1, 0]], T=30, eps=10)
    out = tmp_path / "flight"
    (out).mkdir()
    (out / "notes.txt").write_text("mine")
    export_crazyswarm(three, out)
    export_crazyswarm(two, out)
    listed = json.loads((out / "summary.json").read_text())["files"]
    assert sorted(p.name for p in out.iterdir()) == sorted([*listed, "summary.json", "notes.txt"])
    assert listed == ["vehicle0.csv", "vehicle1.csv"]


def test_a_failed_export_leaves_the_earlier_set_and_names_the_users_path(solved, tmp_path, capsys):
    """export-target-is-a-directory: a file name taken by a folder; nothing is written, the message names it."""
    sol, d = solved
    out = tmp_path / "flight"
    export_crazyswarm(sol, out)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    (out / "vehicle1.csv").unlink()
    (out / "vehicle1.csv").mkdir()
    before.pop("vehicle1.csv")
    code = main(["export", "crazyswarm", str(d / "sol.json"), "-o", str(out), "--scale", "0.5"])
    err = capsys.readouterr().err
    assert code == 2 and f"{out / 'vehicle1.csv'}: Is a directory" in err and ".tmp" not in err
    after = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    assert after == before and not [p for p in out.iterdir() if p.name.startswith(".")]


def test_solve_to_a_directory_names_it(solved, tmp_path, capsys):
    """solve-output-is-a-directory: `solve -o DIR` names DIR, never a temporary file."""
    from frpqp.io import dump_problem

    dump_problem(paper.problem("line", "diamond"), tmp_path / "p.json")
    (tmp_path / "out").mkdir()
    code = main(["solve", str(tmp_path / "p.json"), "-o", str(tmp_path / "out"), "-q"])
    err = capsys.readouterr().err
    assert code == 2 and f"{tmp_path / 'out'}: Is a directory" in err and ".tmp" not in err
    assert os.listdir(tmp_path / "out") == []


def test_cases_are_documented():
    doc = (ROOT / "docs" / "bad-inputs.md").read_text()
    names = [c[0] for c in CASES] + [
        "stored-obstacle-added",
        "export-center-moves-obstacle",
        "export-target-is-a-directory",
        "solve-output-is-a-directory",
    ]
    missing = [n for n in names if f"`{n}`" not in doc]
    assert not missing, f"docs/bad-inputs.md lacks {missing}"


def test_skybrush_export_certifies_what_it_flies(solved, tmp_path):
    from dataclasses import replace

    from frpqp.io.skybrush import export_skybrush

    sol, _ = solved
    fake = replace(sol, certificate=replace(sol.certificate, min_separation=99.0))
    res = export_skybrush(fake, tmp_path / "show.skyc", scale=0.5)
    sep = res.show["meta"]["frpqp"]["separation"]
    assert float(sep["certified_min_separation"]) == pytest.approx(0.5 * sol.certificate.min_separation, rel=1e-12)
    with pytest.raises(InputError, match="does not hold its bounds when certified anew"):
        export_skybrush(replace(sol, problem=replace(sol.problem, eps=10.5)), tmp_path / "bad.skyc")
    assert not (tmp_path / "bad.skyc").exists()


def test_cli_export_says_what_was_verified(solved, tmp_path, capsys):
    _, d = solved
    assert main(["export", "crazyswarm", str(d / "sol.json"), "-o", str(tmp_path / "f"), "--scale", "0.05"]) == 0
    import re

    assert re.search(r"flown separation >= 0\.5\d* m \(certified anew\)", capsys.readouterr().err)
