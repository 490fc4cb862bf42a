"""The offline HTML viewer (frpqp.viz.html.to_html), in a real headless Chromium driven by playwright.

The browser tests need Debian's chromium (/usr/bin/chromium; ``scripts/install-browser.sh``)
and the pip package playwright; without them they FAIL (never skip) and say what to install.
"""

from __future__ import annotations

import html
import importlib
import importlib.util
import json
import re
import types
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import frpqp
from frpqp.viz.html import _legendre_from_monomial, to_html


def _browser() -> types.ModuleType:
    """scripts/browser.py, loaded by its path: the one home of the browser's path and flags."""
    path = Path(__file__).resolve().parents[1] / "scripts" / "browser.py"
    spec = importlib.util.spec_from_file_location("frpqp_scripts_browser", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


_BROWSER = _browser()
CHROMIUM, INSTALL, ARGS = _BROWSER.CHROMIUM, _BROWSER.INSTALL, _BROWSER.ARGS
NETWORK = re.compile(r"^(https?|wss?|ftp)://", re.IGNORECASE)


# --------------------------------------------------------------------------- problems


@pytest.fixture(scope="module")
def swap3d() -> Any:
    """Six vehicles on the axes swap with their antipodes (head-on, in 3-D)."""
    a = 20.0
    start = np.array([[a, 0, 0], [-a, 0, 0], [0, a, 0], [0, -a, 0], [0, 0, a], [0, 0, -a]])
    return frpqp.solve(start, start[[1, 0, 3, 2, 5, 4]], T=30, eps=10)


@pytest.fixture(scope="module")
def rotate2d() -> Any:
    """Three vehicles rotate a triangle in the plane; vehicle 0 keeps to a box."""
    start = np.array([[0.0, 0.0], [30.0, 0.0], [15.0, 20.0]])
    return frpqp.solve(start, start[[1, 2, 0]], T=30, eps=10, regions=[frpqp.Region(0, [-5, -5], [35, 25])])


def _paper_library() -> Any:
    """The paper's four-edge library, wherever ``paper_library`` lives at the moment."""
    for name in ("frpqp.paper.run", "frpqp.paper.hybrid", "frpqp.paper"):
        try:
            module = importlib.import_module(name)
        except ImportError:
            continue
        if hasattr(module, "paper_library"):
            return module.paper_library(workers=1)
    raise AssertionError("paper_library not found (grep for it in frpqp/paper)")


@pytest.fixture(scope="module")
def library() -> Any:
    return _paper_library()


def separations(p: np.ndarray, ellipsoid: Any = None) -> np.ndarray:
    """(N, N) ||(p_i - p_j) / ellipsoid||, inf on the diagonal."""
    q = p / (1.0 if ellipsoid is None else np.asarray(ellipsoid, dtype=float))
    d = np.linalg.norm(q[:, None, :] - q[None, :, :], axis=-1)
    d[np.diag_indices(len(p))] = np.inf
    return d


def page_data(path: Path) -> dict[str, Any]:
    text = path.read_text(encoding="utf-8")
    m = re.search(r'<script type="application/json" id="frpqp-data">(.*?)</script>', text, re.DOTALL)
    assert m is not None
    data: dict[str, Any] = json.loads(m.group(1))
    return data


# --------------------------------------------------------------------------- without a browser


def test_page_is_self_contained_and_escaped(swap3d: Any, tmp_path: Path) -> None:
    title = 'swap </script><script>alert("x")</script> & <b>3-D</b>'
    path = to_html(swap3d, tmp_path / "page.html", title=title)
    assert path == tmp_path / "page.html"
    text = path.read_text(encoding="utf-8")
    assert text.count("<script") == 2 and text.count("</script>") == 2  # the data block and the code
    assert html.escape(title) in text and "alert(" not in text.replace(html.escape('alert("x")'), "")
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", text)  # nothing external
    assert '<link rel="icon" href="data:,">' in text and "default-src 'none'" in text
    data = page_data(path)
    assert (data["n"], data["dim"]) == (6, 3)
    (seg,) = data["clips"][0]["segments"]
    np.testing.assert_array_equal(np.array(seg["coef"]), swap3d.series[0])  # exact: repr round trip
    assert seg["eps"] == 10.0 and seg["ellipsoid"] is None and seg["regions"] == [] and seg["obstacles"] == []


def test_monomial_edges_convert_exactly(library: Any) -> None:
    for edge in library.entries.values():
        coef = _legendre_from_monomial(np.asarray(edge.pos_coeffs), edge.T)
        ts = np.linspace(0.0, edge.T, 41)
        got = np.einsum("mk,ndk->mnd", np.polynomial.legendre.legvander(2 * ts / edge.T - 1, coef.shape[-1] - 1), coef)
        np.testing.assert_allclose(got, edge.position(ts), rtol=0, atol=1e-9)


def test_library_clips(library: Any, tmp_path: Path) -> None:
    data = page_data(to_html(library, tmp_path / "all.html"))
    assert [c["label"].split(" (")[0] for c in data["clips"]] == [f"{a} \u2192 {b}" for a, b in library.entries]
    center = np.asarray(library.params["center"])
    (region,) = data["clips"][0]["segments"][0]["regions"]  # shifted into the library's frame
    np.testing.assert_allclose(region["lower"], np.asarray(library.params["regions"][0]["lower"]) - center)
    seq = ["line", "diamond", "wedge"]
    data = page_data(to_html(library, tmp_path / "seq.html", sequence=seq))
    assert [len(c["segments"]) for c in data["clips"]] == [2, 1, 1]
    assert data["clips"][0]["label"] == "sequence: line \u2192 diamond \u2192 wedge"
    with pytest.raises(frpqp.InputError, match=r"sequence\[1\]: unknown formation .nowhere."):
        to_html(library, tmp_path / "bad.html", sequence=["line", "nowhere"])


def test_bad_arguments(swap3d: Any, tmp_path: Path) -> None:
    with pytest.raises(frpqp.InputError):
        to_html(swap3d, tmp_path / "x.html", samples=1)
    with pytest.raises(frpqp.InputError):
        to_html(swap3d, tmp_path / "x.html", sequence=["a", "b"])
    with pytest.raises(frpqp.InputError):
        to_html(object(), tmp_path / "x.html")
    assert not (tmp_path / "x.html").exists()


# --------------------------------------------------------------------------- in the browser


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    try:
        from playwright.sync_api import sync_playwright
    except ImportError as exc:
        pytest.fail(f"playwright is not installed ({exc}): {INSTALL}")
    if not CHROMIUM.exists():
        pytest.fail(f"{CHROMIUM} is missing: {INSTALL}")
    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=str(CHROMIUM), args=ARGS)
        try:
            yield b
        finally:
            b.close()


class Viewer:
    """One loaded page, its console, page errors and attempted network requests."""

    def __init__(self, page: Any) -> None:
        self.page = page
        self.console: list[str] = []
        self.errors: list[str] = []
        self.requests: list[str] = []
        self.blocked: list[str] = []

    def state(self) -> dict[str, Any]:
        st: dict[str, Any] = self.page.evaluate("window.frpqpViewer.state()")
        return st

    def set_time(self, t: float) -> dict[str, Any]:
        """Move the slider as a drag would: set its value, dispatch 'input' and 'change'."""
        self.page.evaluate(
            """(t) => { const s = document.getElementById("time"); s.value = String(t);
                        s.dispatchEvent(new Event("input", {bubbles: true}));
                        s.dispatchEvent(new Event("change", {bubbles: true})); }""",
            t,
        )
        return self.state()

    def check_clean(self) -> None:
        assert self.console == [], self.console
        assert self.errors == [], self.errors
        assert self.blocked == [], self.blocked
        assert all(u.startswith(("file://", "data:")) for u in self.requests), self.requests


@contextmanager
def viewer(browser: Any, path: Path) -> Iterator[Viewer]:
    context = browser.new_context(viewport={"width": 1280, "height": 800})
    try:
        page = context.new_page()
        v = Viewer(page)
        page.on("console", lambda m: v.console.append(f"{m.type}: {m.text}"))
        page.on("pageerror", lambda e: v.errors.append(str(e)))
        page.on("request", lambda r: v.requests.append(r.url))

        def block(route: Any) -> None:
            v.blocked.append(route.request.url)
            route.abort()

        context.route(NETWORK, block)
        page.goto(path.resolve().as_uri())
        # function predicates: the page's CSP forbids eval, which string predicates need
        page.wait_for_function("() => window.frpqpViewer !== undefined && window.frpqpViewer.state().frames > 0")
        yield v
        v.check_clean()
    finally:
        context.close()


def check_frame(st: dict[str, Any], traj: Any, t_local: float, ellipsoid: Any = None) -> None:
    p = traj.position(t_local)
    np.testing.assert_allclose(np.array(st["positions"]), p, rtol=0, atol=1e-6)
    d = separations(p, ellipsoid)
    i, j = st["pair"]  # formations at rest tie several pairs: any closest one will do
    assert 0 <= i < j < len(p)
    assert st["distance"] == pytest.approx(d[i, j], abs=1e-6)
    assert st["distance"] == pytest.approx(d.min(), abs=1e-6)


def check_controls(v: Viewer, traj: Any, tmp_path: Path, name: str) -> None:
    """Play/pause moves time; zoom and rotation work and do not throw; a screenshot."""
    page = v.page
    v.set_time(0.0)
    page.click("#play")
    page.wait_for_function("() => window.frpqpViewer.state().t > 0", timeout=5000)
    page.click("#play")
    st = v.state()
    assert not st["playing"] and 0 < st["t"] <= st["T"]
    page.wait_for_timeout(150)
    assert v.state()["t"] == st["t"]  # paused
    check_frame(v.state(), traj, st["t"])
    zoom = st["zoom"]
    page.click("#zoomin")
    page.click("#zoomin")
    assert v.state()["zoom"] == pytest.approx(zoom * 1.25**2)
    page.click("#zoomout")
    box = page.locator("#view").bounding_box()
    cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    page.mouse.move(cx, cy)
    page.mouse.wheel(0, -240)
    page.wait_for_function("(z) => window.frpqpViewer.state().zoom > z", arg=zoom * 1.25 * 1.01, timeout=5000)
    yaw, pitch = v.state()["yaw"], v.state()["pitch"]
    page.mouse.down()
    page.mouse.move(cx + 120, cy - 40, steps=6)
    page.mouse.up()
    st2 = v.state()
    assert st2["yaw"] != yaw and st2["pitch"] != pitch
    check_frame(st2, traj, st["t"])  # the view turns, the data does not move
    for box_id in ("o-trails", "o-safety", "o-persp"):
        page.click(f"#{box_id}")
    page.click("#reset")
    assert v.state()["zoom"] == 1
    shot = tmp_path / f"{name}.png"
    page.screenshot(path=str(shot))
    data = shot.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000


@pytest.mark.slow
def test_browser_3d_solution(browser: Any, swap3d: Any, tmp_path: Path) -> None:
    title = 'Six-vehicle swap <3-D> & "friends"'
    path = to_html(swap3d, tmp_path / "swap3d.html", title=title)
    with viewer(browser, path) as v:
        page = v.page
        assert page.title() == title and page.inner_text("h1") == title
        assert page.get_attribute("#time", "type") == "range"
        assert float(page.get_attribute("#time", "max")) == swap3d.T
        cert = swap3d.certificate
        for t in (3.7, cert.time, 27.25):
            st = v.set_time(t)  # the range input keeps 15 significant digits of its value
            assert st["t"] == pytest.approx(t, rel=1e-14) and st["clip"] == 0
            check_frame(st, swap3d, st["t"])
        st = v.set_time(cert.time)  # the certified minimum is what the page shows there
        assert tuple(st["pair"]) == tuple(cert.pair)
        assert st["distance"] == pytest.approx(cert.min_separation, abs=1e-6)
        assert "closest pair " + "\u2013".join(map(str, cert.pair)) in page.inner_text("#rpair")
        box = page.locator("#time").bounding_box()  # a real click on the slider, three quarters along
        page.mouse.click(box["x"] + 0.75 * box["width"], box["y"] + box["height"] / 2)
        st = v.state()
        assert 0.6 * swap3d.T < st["t"] < 0.9 * swap3d.T
        check_frame(st, swap3d, st["t"])
        check_controls(v, swap3d, tmp_path, "swap3d")


@pytest.mark.slow
def test_browser_2d_solution_with_region(browser: Any, rotate2d: Any, tmp_path: Path) -> None:
    path = to_html(rotate2d, tmp_path / "rotate2d.html", samples=50)
    with viewer(browser, path) as v:
        for t in (0.0, 14.090557, 30.0):
            st = v.set_time(t)
            assert np.array(st["positions"]).shape == (3, 2) and st["t"] == pytest.approx(t, rel=1e-14)
            check_frame(st, rotate2d, st["t"])
        assert "region" in v.page.inner_text("#legend")
        check_controls(v, rotate2d, tmp_path, "rotate2d")


@pytest.mark.slow
def test_browser_obstacles_and_ellipsoid(browser: Any, swap3d: Any, tmp_path: Path) -> None:
    """Problem's obstacles and ellipsoid are read defensively; a stand-in problem carries them."""

    class Sphere:
        def __init__(self, center: list[float], radius: float) -> None:
            self.center, self.radius = np.asarray(center, dtype=float), radius

    class Cylinder(Sphere):
        pass

    ell = (1.0, 1.0, 2.0)
    problem = types.SimpleNamespace(
        eps=10.0,
        regions=(frpqp.Region(4, [-30, -30, -25], [30, 30, 25]),),
        obstacles=(Cylinder([35.0, -10.0], 4.0), Sphere([0.0, 30.0, 20.0], 5.0)),
        ellipsoid=ell,
    )
    traj = types.SimpleNamespace(T=swap3d.T, series=swap3d.series, position=swap3d.position, problem=problem)
    path = to_html(traj, tmp_path / "obstacles.html")
    (seg,) = page_data(path)["clips"][0]["segments"]
    assert [o["kind"] for o in seg["obstacles"]] == ["cylinder", "sphere"] and seg["ellipsoid"] == list(ell)
    with viewer(browser, path) as v:
        for t in (5.0, 15.0, 25.0):
            st = v.set_time(t)
            check_frame(st, swap3d, st["t"], ellipsoid=ell)
        assert "obstacle" in v.page.inner_text("#legend")
        v.page.screenshot(path=str(tmp_path / "obstacles.png"))


@pytest.mark.slow
def test_browser_library_sequence_and_edges(browser: Any, library: Any, tmp_path: Path) -> None:
    seq = ["line", "diamond", "wedge", "rectangle", "line"]
    edges = list(zip(seq, seq[1:], strict=False))
    path = to_html(library, tmp_path / "library.html", sequence=seq)
    with viewer(browser, path) as v:
        page = v.page
        options = page.locator("#clip option").all_inner_texts()
        assert len(options) == 1 + len(edges) and options[0].startswith("sequence: line")
        assert page.is_visible("#clip")
        total = sum(library[e].T for e in edges)
        assert v.state()["T"] == pytest.approx(total)
        for t in (10.0, 40.0, total - 5.0):  # the whole sequence, back to back
            st = v.set_time(t)
            k = int(t // 30.0)
            assert st["segment"] == k and st["localT"] == pytest.approx(t - 30.0 * k, abs=1e-12)
            check_frame(st, library[edges[k]], st["localT"])
        for k, edge in enumerate(edges):  # each edge from its own coefficients
            page.select_option("#clip", str(k + 1))
            st = v.state()
            assert st["clip"] == k + 1 and st["t"] == 0 and st["T"] == library[edge].T
            for t in (0.0, 11.0, library[edge].T):
                st = v.set_time(t)
                check_frame(st, library[edge], st["t"])
        page.screenshot(path=str(tmp_path / "library.png"))


def _unconstrained(start: np.ndarray, goal: np.ndarray, **kw: Any) -> Any:
    """The minimum-energy trajectories of a transition, uncertified: thousands of vehicles in no time."""
    from frpqp.plan.variables import Variables
    from frpqp.trajectory import Trajectory

    problem = frpqp.Problem(start, goal, **kw)
    v = Variables(problem)
    return Trajectory(problem, v.coef(np.zeros(v.shape)))


@pytest.mark.slow
@pytest.mark.parametrize("ellipsoid", [None, (1.0, 1.0, 2.0)])
def test_browser_many_vehicles_closest_pair_is_exact(browser: Any, tmp_path: Path, ellipsoid: Any) -> None:
    """Beyond 64 vehicles the page finds the closest pair in a grid and keeps a neighbour list between
    frames; beyond 1000 it writes the dots into the pixels. Every frame's pair is the exact closest one."""
    from frpqp.instances import random_transition
    from frpqp.instances.shapes import show_shape

    start = show_shape("sphere", 1200, spacing=1.0, center=(0.0, 0.0, 20.0))
    goal = show_shape("logo", 1200, spacing=1.0, center=(3.0, 8.0, 20.0))
    cases = [_unconstrained(start, goal, T=20.0, eps=0.35, K=6, ellipsoid=ellipsoid)]
    if ellipsoid is None:
        s3, g3 = random_transition(300, density=5.0, seed=1)
        cases.append(_unconstrained(s3, g3, T=10.0, eps=0.35, K=6))
    for k, traj in enumerate(cases):
        path = to_html(traj, tmp_path / f"many{k}.html")
        with viewer(browser, path) as v:
            # a sweep forwards (the neighbour list carries from frame to frame), then jumps
            times = list(np.linspace(0.0, traj.T, 21)) + [traj.T * 0.77, 0.1, traj.T * 0.5]
            times += list(traj.T * 0.3 + np.linspace(0.0, 0.4, 21))  # small steps: the list holds
            for t in times:
                st = v.set_time(float(t))
                check_frame(st, traj, st["t"], ellipsoid=ellipsoid)
            v.page.click("#play")
            v.page.wait_for_function("() => window.frpqpViewer.state().t > 0.2", timeout=10000)
            v.page.click("#play")
            st = v.state()
            check_frame(st, traj, st["t"], ellipsoid=ellipsoid)
            assert v.page.is_checked("#o-safety") == (traj.n_vehicles <= 1000)  # thousands: on request
            shot = tmp_path / f"many{k}.png"
            v.page.screenshot(path=str(shot))
            assert len(shot.read_bytes()) > 10_000


def test_cli_plot_html_of_a_solution_and_a_library(tmp_path):
    from frpqp.cli import main
    from frpqp.io import dump_library, dump_solution
    from frpqp.paper.run import paper_library

    sol = frpqp.solve([[0.0, 0.0], [20.0, 0.0]], [[20.0, 0.0], [0.0, 0.0]], T=30, eps=10)
    sp = dump_solution(sol, tmp_path / "s.json")
    lp = dump_library(paper_library(workers=1), tmp_path / "lib.json")
    assert main(["--no-progress", "plot", str(sp), "-o", str(tmp_path / "out"), "--kind", "html"]) == 0
    assert (
        main(
            [
                "--no-progress",
                "plot",
                str(lp),
                "-o",
                str(tmp_path / "out"),
                "--kind",
                "html",
                "--sequence",
                "line",
                "diamond",
                "wedge",
            ]
        )
        == 0
    )
    for name in ("s.html", "lib.html"):
        text = (tmp_path / "out" / name).read_text()
        assert "frpqp-data" in text and "http://" not in text and "https://" not in text
    assert main(["--no-progress", "plot", str(lp), "-o", str(tmp_path / "out"), "--kind", "paths"]) == 2
