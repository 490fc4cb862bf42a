"""The paper's four reconfigurations: solve, certify, tabulate, draw (``make demo``).

Prints one row per reconfiguration (from, to, cost J, certified minimum separation,
SCP iterations, milliseconds) and writes ``out/figure1_reconfigurations.png``: the
four reconfiguration paths with UAV1's safety rectangle, like the paper's Figure 1.
``make demo`` then runs ``examples/experiment.py`` (the hybrid system in the loop).
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

import frpqp  # noqa: E402
from frpqp import paper  # noqa: E402

OUT = Path(__file__).resolve().parent.parent / "out"


def solve_all(backend: str = "auto") -> list[tuple[str, str, frpqp.Solution]]:
    """Solve the four reconfigurations of the paper."""
    return [(a, b, frpqp.solve_problem(paper.problem(a, b), backend=backend)) for a, b in paper.reconfigurations()]


def table(rows: list[tuple[str, str, frpqp.Solution]]) -> str:
    """The demo's table as text."""
    lines = [f"{'from':<10} {'to':<10} {'cost J':>10} {'min sep (m)':>12} {'iters':>6} {'ms':>8}"]
    for a, b, sol in rows:
        c = sol.certificate
        lines.append(
            f"{a:<10} {b:<10} {sol.cost:>10.5f} {c.min_separation:>12.6f} {sol.iterations:>6d} "
            f"{1e3 * sol.solve_time:>8.2f}"
        )
    total = sum(s.solve_time for *_, s in rows)
    lines.append(f"{'total':<43} {sum(s.iterations for *_, s in rows):>6d} {1e3 * total:>8.2f}")
    return "\n".join(lines)


def figure1(rows: list[tuple[str, str, frpqp.Solution]], path: Path) -> Path:
    """Four panels of certified paths, UAV1's safety rectangle shaded (cf. the paper's Figure 1)."""
    fig, axes = plt.subplots(2, 2, figsize=(11, 9), sharex=True, sharey=True)
    colors = plt.get_cmap("tab10").colors
    t = np.linspace(0.0, paper.T, 400)
    lo, hi = paper.region.lower, paper.region.upper
    for ax, (a, b, sol) in zip(axes.ravel(), rows, strict=True):
        ax.add_patch(
            Rectangle(
                lo,
                *(hi - lo),
                facecolor="tab:red",
                alpha=0.08,
                edgecolor="tab:red",
                linestyle="--",
                label="UAV1 safety rectangle",
            )
        )
        p = sol.position(t)
        for i in range(sol.n_vehicles):
            ax.plot(p[:, i, 0], p[:, i, 1], color=colors[i], lw=2, label=paper.vehicles[i])
            ax.plot(*p[0, i], "o", color=colors[i], mfc="white", ms=8)
            ax.plot(*p[-1, i], "s", color=colors[i], ms=7)
        c = sol.certificate
        i, j = c.pair
        pc = sol.position(c.time)
        ax.plot(pc[[i, j], 0], pc[[i, j], 1], "k:", lw=1)
        ax.plot(*paper.center, "k+", ms=10)
        ax.set_title(
            f"{a} → {b}   J = {sol.cost:.4f}, min sep {c.min_separation:.3f} m "
            f"(UAV{i + 1}-UAV{j + 1} at {c.time:.1f} s)",
            fontsize=9,
        )
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("x (m)")
    for ax in axes[:, 0]:
        ax.set_ylabel("y (m)")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=5, frameon=False)
    fig.suptitle(
        f"Certified reconfigurations of the paper (T = {paper.T:g} s, eps = {paper.eps:g} m, "
        f"K = {paper.K}); o start, ■ goal, dotted: closest pair",
        fontsize=11,
    )
    fig.tight_layout(rect=(0, 0.05, 1, 0.96), h_pad=2.5)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def main() -> int:
    solve_all()  # the first solve loads and compiles the solvers; time the second
    rows = solve_all()
    print(table(rows))
    print(f"wrote {figure1(rows, OUT / 'figure1_reconfigurations.png')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
