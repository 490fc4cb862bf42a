import numpy as np
import pytest
from _standin import paper_solution, standin_solution
from PIL import Image

import frpqp.paper as paper
from frpqp.errors import InputError
from frpqp.io import dump_solution, load_solution
from frpqp.viz.animation import animate
from frpqp.viz.figures import plot_limits, plot_paths, plot_separation

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def sols():
    return [paper_solution(a, b) for a, b in paper.reconfigurations()]


@pytest.fixture(scope="module")
def sol3d():
    return standin_solution(n=4, dim=3, K=5, T=10.0, seed=7)


def written(path, magic=PNG):
    assert path.is_file() and path.stat().st_size > 1000
    assert path.read_bytes().startswith(magic)
    return path


def test_paths_of_the_four_reconfigurations(tmp_path, sols):
    titles = [f"{a} → {b}" for a, b in paper.reconfigurations()]
    out = plot_paths(sols, tmp_path / "fig" / "paths.png", names=paper.vehicles, titles=titles)
    assert out == tmp_path / "fig" / "paths.png"
    written(out)


@pytest.mark.parametrize("suffix, magic", [("png", PNG), ("pdf", b"%PDF"), ("svg", b"<?xml")])
def test_paths_formats_and_3d(tmp_path, sol3d, suffix, magic):
    written(plot_paths(sol3d, tmp_path / f"p3.{suffix}"), magic)


def test_separation(tmp_path, sols):
    written(plot_separation(sols[0], tmp_path / "sep.png", names=paper.vehicles))
    many = standin_solution(n=6, dim=2, seed=3)
    written(plot_separation(many, tmp_path / "sep6.png", max_pairs=3))


def test_limits(tmp_path, sols, sol3d):
    written(plot_limits(sols[1], tmp_path / "lim.png", v_max=paper.v_max, a_max=paper.a_max, tau=0.5))
    written(plot_limits(sols[1], tmp_path / "nolim.png"))  # the paper problem itself has no limits
    written(plot_limits(sol3d, tmp_path / "lim3.png"))  # the stand-in's problem has limits


def test_loaded_solutions_plot_too(tmp_path, sols):
    record = load_solution(dump_solution(sols[2], tmp_path / "s.json"))
    written(plot_separation(record, tmp_path / "sep.png"))


@pytest.mark.parametrize("which", ["2d", "3d"])
def test_animation(tmp_path, sols, sol3d, which):
    sol = sols[0] if which == "2d" else sol3d
    out = animate(sol, tmp_path / "a.gif", frames=4, fps=5, dpi=30)
    written(out, b"GIF8")
    with Image.open(out) as im:
        assert im.n_frames == 4


def test_bad_arguments(tmp_path, sols):
    with pytest.raises(InputError, match=r"path: unsupported file type '.xyz'"):
        plot_paths(sols[0], tmp_path / "p.xyz")
    with pytest.raises(InputError, match=r"path: unsupported file type '.png'; use one of \['gif'\]"):
        animate(sols[0], tmp_path / "a.png")
    with pytest.raises(InputError, match=r"names: expected 4 names \(one per vehicle\), got 1"):
        plot_separation(sols[0], tmp_path / "s.png", names=["a"])
    with pytest.raises(InputError, match=r"sol: expected a frpqp solution \(missing 'problem'\)"):
        plot_limits(np.zeros(3), tmp_path / "l.png")
    with pytest.raises(InputError, match="a separation plot needs at least two vehicles"):
        plot_separation(standin_solution(n=1, dim=2), tmp_path / "s.png")
    with pytest.raises(InputError, match=r"titles: expected 4 titles"):
        plot_paths(sols, tmp_path / "p.png", titles=["x"])
    with pytest.raises(InputError, match=r"frames: expected an integer in \[2, 10000\], got 1"):
        animate(sols[0], tmp_path / "a.gif", frames=1)
    with pytest.raises(InputError, match="tau: must be positive"):
        plot_limits(sols[0], tmp_path / "l.png", tau=-1)
    assert not list(tmp_path.iterdir())
