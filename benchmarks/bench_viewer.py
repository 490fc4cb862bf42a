"""Frame rate of the offline viewer (frpqp.viz.html.to_html) at show size, in headless Chromium.

For each N: a page of N drones flying from a sphere to a star-shaped "logo"
(:func:`frpqp.instances.shapes.show_shape`, 1 m apart), the unconstrained minimum-energy
trajectories of that transition (the frame cost does not depend on the certificate;
``--solution DOC`` plays a solution document instead). The page is opened in Debian's
Chromium (headless, software rendering, 1280 x 800, the flags of scripts/browser.py, as tests/test_viewer.py),
played, and the frames it draws in ``--seconds`` of wall time are counted with the
page's own hook (``window.frpqpViewer.state().frames``). Prints one row per N and
writes ``benchmarks/results/bench_viewer.json``.

    .venv/bin/python benchmarks/bench_viewer.py --n 256 1024 4096 10000
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys
import tempfile
import time
import types
from pathlib import Path
from typing import Any

import numpy as np
from harness import RESULTS_DIR, git_commit, loadavg, machine, versions

import frpqp
from frpqp.instances.shapes import show_shape
from frpqp.viz.html import to_html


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


def transition(n: int) -> Any:
    from corpus import unconstrained

    start = show_shape("sphere", n, spacing=1.0, center=(0.0, 0.0, 40.0))
    goal = show_shape("logo", n, spacing=1.0, center=(0.0, 30.0, 40.0))
    return unconstrained(frpqp.Problem(start, goal, T=20.0, eps=0.35, K=6))


def measure(browser: Any, path: Path, seconds: float) -> dict[str, float]:
    context = browser.new_context(viewport={"width": 1280, "height": 800})
    try:
        page = context.new_page()
        errors: list[str] = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        t0 = time.perf_counter()
        page.goto(path.resolve().as_uri())
        page.wait_for_function(
            "() => window.frpqpViewer !== undefined && window.frpqpViewer.state().frames > 0", timeout=300_000
        )
        load = time.perf_counter() - t0
        page.select_option("#speed", "0.1")  # slow: the clip does not end within the measurement
        page.click("#play")
        page.wait_for_timeout(1000)
        f0, w0 = page.evaluate("window.frpqpViewer.state().frames"), time.perf_counter()
        page.wait_for_timeout(seconds * 1000)
        f1, w1 = page.evaluate("window.frpqpViewer.state().frames"), time.perf_counter()
        st = page.evaluate("window.frpqpViewer.state()")
        assert st["playing"], "the clip ended during the measurement"
        assert not errors, errors
        return {"load_s": load, "fps": (f1 - f0) / (w1 - w0), "frames": f1 - f0}
    finally:
        context.close()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="+", default=[256, 1024, 4096, 10000])
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--solution", default=None, help="a solution document to play instead")
    ap.add_argument("--repeat", type=int, default=3, help="measurements per N (the median is reported)")
    ap.add_argument("--before", default=None, help="a bench_viewer.json of the viewer before a change, kept beside")
    args = ap.parse_args(argv)
    from playwright.sync_api import sync_playwright

    rows = []
    with tempfile.TemporaryDirectory() as tmp, sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=ARGS)
        try:
            cases: list[tuple[int, Any]] = []
            if args.solution:
                sol = frpqp.io.load_solution(args.solution)
                cases.append((sol.n_vehicles, sol))
            else:
                cases = [(n, None) for n in args.n]
            for n, traj in cases:
                traj = transition(n) if traj is None else traj
                path = Path(tmp) / f"view{n}.html"
                t0 = time.perf_counter()
                to_html(traj, path)
                write = time.perf_counter() - t0
                runs = [measure(browser, path, args.seconds) for _ in range(args.repeat)]
                row = {
                    "n": n,
                    "page_bytes": path.stat().st_size,
                    "write_s": write,
                    "load_s": float(np.median([r["load_s"] for r in runs])),
                    "fps": float(np.median([r["fps"] for r in runs])),
                    "fps_runs": [r["fps"] for r in runs],
                }
                rows.append(row)
                print(
                    f"N={n:6d}  page {row['page_bytes'] / 1e6:7.2f} MB  write {write:6.2f} s  "
                    f"load {row['load_s']:6.2f} s  playing {row['fps']:5.1f} fps "
                    f"(runs {', '.join(f'{x:.1f}' for x in row['fps_runs'])})",
                    flush=True,
                )
        finally:
            browser.close()
    RESULTS_DIR.mkdir(exist_ok=True)
    out = {
        "command": " ".join([Path(sys.argv[0]).name, *(argv if argv is not None else sys.argv[1:])]),
        "machine": machine(),
        "versions": versions(["numpy", "playwright"]),
        "commit": git_commit(),
        "loadavg": loadavg(),
        "rows": rows,
    }
    if args.before:
        out["before"] = json.loads(Path(args.before).read_text())["rows"]
    (RESULTS_DIR / "bench_viewer.json").write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
