"""benchmarks/run.py: a render of RESULTS.md keeps each section's hand-written notes (benchmarks/notes/).

Rendered twice, the second render from the first's output, every note is there once, verbatim,
in its own section; the figures come from benchmarks/results/ alone.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "benchmarks"


@pytest.fixture
def run(monkeypatch):
    monkeypatch.syspath_prepend(str(BENCH))
    import run as module

    return module


def _sections(text):
    """The text of each '## ' section by its title."""
    out, title = {}, "head"
    for line in text.splitlines():
        if line.startswith("## "):
            title = line
        out.setdefault(title, []).append(line)
    return {k: "\n".join(v) for k, v in out.items()}


def test_notes_survive_two_renders(run, tmp_path, monkeypatch):
    notes = tmp_path / "notes"
    notes.mkdir()
    (notes / "paper.md").write_text("A paragraph written by hand,\nover two lines.\n")
    (notes / "corpus.md").write_text("\n\nThe corpus note, | with a table |\n|---|\n\n")
    (notes / "head.md").write_text("- Command: `by hand`\n- Load: quiet\n")
    monkeypatch.setattr(run, "NOTES", notes)
    out = tmp_path / "RESULTS.md"
    first = run.render()
    out.write_text(first)
    second = run.render()
    for text in (first, second):
        assert text.count("A paragraph written by hand,\nover two lines.\n") == 1
        assert text.count("The corpus note, | with a table |\n|---|\n") == 1
        sections = _sections(text)
        head = sections["head"]
        assert head.count("- Command: ") == 1 and "- Command: `by hand`" in head and "- Load: quiet" in head
        paper = next(v for k, v in sections.items() if k.startswith("## The paper's"))
        corpus = next(v for k, v in sections.items() if k.startswith("## The adversarial corpus"))
        assert "written by hand" in paper and "written by hand" not in corpus
        assert "The corpus note" in corpus
    drop = lambda t: [ln for ln in t.splitlines() if "Load average at render" not in ln]  # noqa: E731
    assert drop(first) == drop(second)


def test_the_committed_notes_are_in_a_render(run):
    text = run.render()
    files = sorted(run.NOTES.glob("*.md"))
    assert {p.stem for p in files} >= {"head", "paper", "replan"}
    for path in files:
        for line in path.read_text().strip("\n").splitlines():
            assert line in text.splitlines(), f"{path.name}: {line[:60]!r} is not in the render"


def test_a_note_for_no_section_is_an_error_of_the_notes(run):
    known = {"head", "paper", "swarm", "shows", "hybrid", "textbook", "corpus", "replan"}
    assert {p.stem for p in run.NOTES.glob("*.md")} <= known


def test_the_browser_flags_have_one_home():
    """scripts/browser.py holds Chromium's path and flags; the viewer's test and benchmark load them from it."""
    flag = "--disable-" + "quic"  # split so that this file does not hold it either
    holders = [
        str(p.relative_to(ROOT))
        for folder in ("tests", "benchmarks", "scripts", "frpqp")
        for p in (ROOT / folder).rglob("*.py")
        if flag in p.read_text(encoding="utf-8")
    ]
    assert holders == ["scripts/browser.py"]
    sys.path.insert(0, str(BENCH))
    try:
        import bench_viewer
    finally:
        sys.path.remove(str(BENCH))
    import test_viewer

    assert bench_viewer.ARGS == test_viewer.ARGS and bench_viewer.CHROMIUM == test_viewer.CHROMIUM
