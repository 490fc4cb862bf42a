"""Write the example notebooks (examples/*.ipynb) from the cells below, without outputs.

    python examples/make_notebooks.py          # rewrite them
    python examples/make_notebooks.py --check  # exit 1 if a committed notebook differs

tests/test_notebooks.py executes every notebook and checks that the committed files
are exactly what this script writes (so they carry no outputs and do not drift).
"""

import sys
from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

HERE = Path(__file__).resolve().parent

SETUP = """\
from pathlib import Path

import numpy as np
from IPython.display import Image, display

import frpqp

OUT = Path("out")  # figures are written to files, then shown
OUT.mkdir(exist_ok=True)"""

NOTEBOOKS = {
    "paper_experiment": [
        ("md", """\
# The paper's experiment

*Hybrid System Design for Formations of Autonomous Vehicles*: one real helicopter (UAV1, in wind)
and three virtual ones switch line → diamond → wedge → rectangle → line around a fixed group
center. Each reconfiguration is a certified FRP solution from the library; the hybrid automaton
switches when every vehicle is inside its ball around the reference; the group controller
time-scales each reconfiguration to v_max and a_max."""),
        ("code", SETUP),
        ("md", "## The reconfiguration library\n\nThe four edges of the experiment, certified over "
               "continuous time (UAV1 inside its safety rectangle)."),
        ("code", """\
from frpqp import paper
from frpqp.paper.run import paper_library

library = paper_library()
print(f"T = {paper.T:g} s, eps = {paper.eps:g} m, K = {paper.K}")
for (a, b), r in library.entries.items():
    c = r.certificate
    print(f"{a:>9} -> {b:<9}  J = {r.cost:.4f}  min separation {c.min_separation:6.3f} m  "
          f"max speed {c.max_speed:.3f} m/s  {r.iterations} iterations")"""),
        ("md", "## Synchronous and asynchronous switching\n\nAsynchronous: one automaton per vehicle, "
               "exchanging their deltas over a channel with 40–200 ms delay and 20 % loss."),
        ("code", """\
from frpqp.paper.figures import all_figures

records = {}
for communication in ("sync", "async"):
    rec = paper.experiment(seed=0, communication=communication, library=library)
    records[communication] = rec
    err = np.linalg.norm(rec.actual - rec.desired, axis=-1)
    print(f"{communication}: {rec.status} after {rec.t[-1]:.1f} s, modes: {' -> '.join(rec.modes)}")
    print(f"   max tracking error UAV1 {err[:, 0].max():.3f} m, virtual {err[:, 1:].max():.1e} m")
    assert rec.status == "completed"
figures = all_figures(records["sync"], OUT)"""),
        ("md", "Figure 5: desired (dashed) and actual positions; vertical lines at the mode switches."),
        ("code", "display(Image(filename=str(figures[0])))"),
        ("md", "Figure 6: desired and actual paths of each reconfiguration, with UAV1's safety rectangle."),
        ("code", "display(Image(filename=str(figures[1])))"),
    ],
    "drone_show": [
        ("md", """\
# A 100-drone show: grid to sphere, with goal assignment

100 drones take off from a 10 × 10 grid on the ground (3 m apart) and form a Fibonacci sphere
(nearest pair 3 m apart) centred 20 m up. Which drone goes to which point of the sphere is free:
assigning goals to minimise the sum of squared distances makes straight paths that mostly do not
cross, so the separation constraints (eps = 1.5 m, for all t) are few and the solve takes
seconds."""),
        ("code", SETUP),
        ("code", """\
import inspect

from scipy.optimize import linear_sum_assignment
from scipy.spatial.distance import cdist

from frpqp.hybrid.formations import grid, sphere

start = grid(100, 3.0, dimension=3).offsets              # z = 0
shape = sphere(100, 3.0).offsets + np.array([0.0, 0.0, 20.0])
T, eps = 60.0, 1.5"""),
        ("md", """\
`frpqp.solve(..., assign=True)` assigns the goals itself (the solution's `permutation` says
which slot each drone took). Where this version of frpqp has no `assign` yet, the notebook
assigns with `scipy.optimize.linear_sum_assignment` on squared distances, the same assignment."""),
        ("code", """\
if "assign" in inspect.signature(frpqp.solve).parameters:
    sol = frpqp.solve(start, shape, T=T, eps=eps, backend="daqp", assign=True)
    slot = np.asarray(sol.permutation)
else:
    _, slot = linear_sum_assignment(cdist(start, shape, "sqeuclidean"))
    sol = frpqp.solve(start, shape[slot], T=T, eps=eps, backend="daqp")
print("goal assignment by", "frpqp.solve(assign=True)" if sol.permutation is not None else "scipy")
c = sol.certificate
print(f"{sol.status} in {sol.iterations} iterations, {sol.solve_time:.2f} s")
print(f"certified min separation {c.min_separation:.3f} m (eps {eps} m), "
      f"pair {c.pair} at t = {c.time:.1f} s")
print(f"max speed {c.max_speed:.2f} m/s, max acceleration {c.max_accel:.3f} m/s^2")
assert c.holds and sorted(slot) == list(range(100))"""),
        ("code", """\
from frpqp.viz import figures

display(Image(filename=str(figures.plot_paths(sol, OUT / "show_paths.png", samples=100))))
display(Image(filename=str(figures.plot_separation(sol, OUT / "show_separation.png", samples=300))))"""),
        ("md", "For the fleet: one Crazyswarm `uav_trajectory` CSV per drone, scaled to a 1:20 lab."),
        ("code", """\
from frpqp.io import export_crazyswarm

flight = export_crazyswarm(sol, OUT / "show_crazyswarm", scale=0.05)
print(f"{len(flight.paths)} files, {flight.pieces.n_pieces} piece(s) of {flight.pieces.duration:.0f} s, "
      f"max position error {flight.max_error:.1e} m")"""),
    ],
    "hybrid_wind_lossy": [
        ("md", """\
# The hybrid automaton under wind and lossy links

The paper's formations and library, flown with wind and gusts on every vehicle and sensor noise,
and with asynchronous switching over a channel that loses messages. A vehicle switches only when
its own guard holds and its peers' last deltas are fresh; lost messages delay switches but never
break the invariant. `frpqp.hybrid.batch.fly` runs R runs at once (vectorised)."""),
        ("code", SETUP),
        ("code", """\
from frpqp import paper
from frpqp.hybrid.batch import fly, summarise
from frpqp.paper.run import paper_library
from frpqp.hybrid.tracking import Wind

library = paper_library()
sequence = ["line", "diamond", "wedge"]
wind = [Wind((0, 1, 2, 3), np.array([0.3, -0.2]), gust=0.3, gust_time=3.0)]
common = dict(center=paper.center, v_max=paper.v_max, a_max=paper.a_max, wind=wind, noise=0.02,
              radius=2.5, omega_n=2.0, dt=0.05, hold=2.0, runs=4)"""),
        ("code", """\
results = {}
for loss in (0.0, 0.3, 0.6):
    run = fly(library, sequence, communication="async", loss=loss, seed=1, **common)
    results[loss] = run
    for s in summarise(run):
        print(f"loss {loss:.1f} run {s.seed}: {s.status:9} after {s.duration:6.1f} s, "
              f"switches at {[round(t, 1) for t in s.switch_times]}, "
              f"max error {max(s.max_error):.2f} m, violations {s.violations}")"""),
        ("md", "Tracking error of every vehicle of run 0, with more and more messages lost."),
        ("code", """\
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

fig, axes = plt.subplots(1, 3, figsize=(12, 3), sharey=True)
for ax, (loss, run) in zip(axes, results.items(), strict=True):
    err = np.linalg.norm(run.actual[:, 0] - run.desired[:, 0], axis=-1)
    ax.plot(run.t, err)
    for t, *_ in run.switches(0):
        ax.axvline(t, color="k", lw=0.5)
    ax.axhline(2.5, color="r", ls="--", lw=0.8)
    ax.set(title=f"loss {loss:.0%}", xlabel="t (s)")
axes[0].set_ylabel("distance to reference (m)")
fig.tight_layout()
fig.savefig(OUT / "wind_lossy.png", dpi=100)
plt.close(fig)
display(Image(filename=str(OUT / "wind_lossy.png")))"""),
    ],
    "backend_comparison": [
        ("md", """\
# QP backends on the paper's instance

Every installed backend (`frpqp.available_backends()`) solves the paper's four reconfigurations,
without fallbacks (`backend=(name,)`): wall time, SCP iterations and the total cost J. All of
them must agree on the cost; they differ in speed."""),
        ("code", SETUP),
        ("code", """\
import time
import warnings

from frpqp import paper

rows = []
for name in frpqp.available_backends():
    start = time.perf_counter()
    iterations, cost, failed = 0, 0.0, ""
    for a, b in paper.reconfigurations():
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                sol = frpqp.solve_problem(paper.problem(a, b), backend=(name,))
        except frpqp.FrpqpError as exc:
            failed = type(exc).__name__
            break
        iterations += sol.iterations
        cost += sol.cost
    rows.append((name, 1e3 * (time.perf_counter() - start), iterations, cost, failed))

print(f"{'backend':<20} {'ms':>8} {'iterations':>10} {'J (sum)':>12}")
for name, ms, its, cost, failed in sorted(rows, key=lambda r: r[1]):
    print(f"{name:<20} {ms:8.1f} {its:10d} {cost:12.6f} {failed}")"""),
        ("code", """\
ok = [r for r in rows if not r[4]]
costs = np.array([r[3] for r in ok])
print(f"{len(ok)} of {len(rows)} backends solved all four; costs agree to "
      f"{(costs.max() - costs.min()) / costs.min():.1e} (relative)")
assert len(ok) >= 3 and (costs.max() - costs.min()) / costs.min() < 1e-3"""),
        ("code", """\
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

ok.sort(key=lambda r: r[1])
fig, ax = plt.subplots(figsize=(7, 0.35 * len(ok) + 1))
ax.barh([r[0] for r in ok], [r[1] for r in ok])
ax.set(xlabel="wall time for the four reconfigurations (ms)")
ax.invert_yaxis()
fig.tight_layout()
fig.savefig(OUT / "backends.png", dpi=100)
plt.close(fig)
display(Image(filename=str(OUT / "backends.png")))"""),
    ],
}


def build(name: str) -> nbformat.NotebookNode:
    """Return the notebook ``name`` (no outputs, no execution counts)."""
    cells = [new_markdown_cell(src) if kind == "md" else new_code_cell(src) for kind, src in NOTEBOOKS[name]]
    nb = new_notebook(cells=cells)
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nb.metadata["language_info"] = {"name": "python"}
    for k, cell in enumerate(nb.cells):
        cell["id"] = f"{name[:20]}-{k}"  # stable ids: the files do not change from run to run
    return nb


def text(name: str) -> str:
    """The file content of notebook ``name``."""
    return nbformat.writes(build(name)) + "\n"


def main(argv: list[str]) -> int:
    stale = []
    for name in NOTEBOOKS:
        path = HERE / f"{name}.ipynb"
        if "--check" in argv:
            if not path.exists() or path.read_text() != text(name):
                stale.append(path.name)
        else:
            path.write_text(text(name))
            print("wrote", path)
    if stale:
        print("stale notebooks (run python examples/make_notebooks.py):", ", ".join(stale))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
