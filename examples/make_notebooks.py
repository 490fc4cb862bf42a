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
        (
            "md",
            """\
# The paper's experiment

*Hybrid System Design for Formations of Autonomous Vehicles*: one real helicopter (UAV1, in wind)
and three virtual ones switch line → diamond → wedge → rectangle → line around a fixed group
center. Each reconfiguration is a certified FRP solution from the library; the hybrid automaton
switches when every vehicle is inside its ball around the reference; the group controller
time-scales each reconfiguration to v_max and a_max.""",
        ),
        ("code", SETUP),
        (
            "md",
            "## The reconfiguration library\n\nThe four edges of the experiment, certified over "
            "continuous time (UAV1 inside its safety rectangle).",
        ),
        (
            "code",
            """\
from frpqp import paper
from frpqp.paper.run import paper_library

library = paper_library()
print(f"T = {paper.T:g} s, eps = {paper.eps:g} m, K = {paper.K}")
for (a, b), r in library.entries.items():
    c = r.certificate
    print(f"{a:>9} -> {b:<9}  J = {r.cost:.4f}  min separation {c.min_separation:6.3f} m  "
          f"max speed {c.max_speed:.3f} m/s  {r.iterations} iterations")""",
        ),
        (
            "md",
            "## Synchronous and asynchronous switching\n\nAsynchronous: one automaton per vehicle, "
            "exchanging their deltas over a channel with 40–200 ms delay and 20 % loss.",
        ),
        (
            "code",
            """\
from frpqp.paper.figures import all_figures

records = {}
for communication in ("sync", "async"):
    rec = paper.experiment(seed=0, communication=communication, library=library)
    records[communication] = rec
    err = np.linalg.norm(rec.actual - rec.desired, axis=-1)
    print(f"{communication}: {rec.status} after {rec.t[-1]:.1f} s, modes: {' -> '.join(rec.modes)}")
    print(f"   max tracking error UAV1 {err[:, 0].max():.3f} m, virtual {err[:, 1:].max():.1e} m")
    assert rec.status == "completed"
figures = all_figures(records["sync"], OUT)""",
        ),
        ("md", "Figure 5: desired (dashed) and actual positions; vertical lines at the mode switches."),
        ("code", "display(Image(filename=str(figures[0])))"),
        ("md", "Figure 6: desired and actual paths of each reconfiguration, with UAV1's safety rectangle."),
        ("code", "display(Image(filename=str(figures[1])))"),
    ],
    "drone_show": [
        (
            "md",
            """\
# A 100-drone show: grid to sphere and back, with downwash, for a real fleet

100 drones take off from a 10 × 10 grid on the ground (3 m apart) and form a Fibonacci sphere
(nearest pair 3 m apart) centred 20 m up, hold it, and land back on the grid. Which drone goes to
which point of the sphere is free: assigning goals to minimise the sum of squared distances makes
straight paths that mostly do not cross. Quadrotors need more clearance above and below each other
than beside (downwash), so the separation is an ellipsoid, `ellipsoid=(1, 1, 2)` as in Luis and
Schoellig's DMPC: `||(p_i - p_j) / (1, 1, 2)|| >= eps` for all t, 1.5 m sideways and 3 m vertically.""",
        ),
        ("code", SETUP),
        (
            "code",
            """\
from frpqp.hybrid.formations import grid, sphere

start = grid(100, 3.0, dimension=3).offsets              # z = 0
shape = sphere(100, 3.0).offsets + np.array([0.0, 0.0, 20.0])
T, eps, ellipsoid = 60.0, 1.5, (1.0, 1.0, 2.0)""",
        ),
        (
            "md",
            """\
`frpqp.solve(..., assign=True)` assigns the goals (the solution's `permutation` says which slot
each drone took) and certifies the separation in the ellipsoid norm.""",
        ),
        (
            "code",
            """\
sol = frpqp.solve(start, shape, T=T, eps=eps, ellipsoid=ellipsoid, assign=True)
slot = np.asarray(sol.permutation)
c = sol.certificate
print(f"{sol.status} in {sol.iterations} iterations, {sol.solve_time:.2f} s")
print(f"certified min separation {c.min_separation:.3f} (ellipsoid norm, eps {eps} m), "
      f"pair {c.pair} at t = {c.time:.1f} s")
print(f"max speed {c.max_speed:.2f} m/s, max acceleration {c.max_accel:.3f} m/s^2")
assert c.holds and sorted(slot) == list(range(100))""",
        ),
        (
            "code",
            """\
from frpqp.viz import figures
from frpqp.viz.html import to_html

display(Image(filename=str(figures.plot_paths(sol, OUT / "show_paths.png", samples=100))))
display(Image(filename=str(figures.plot_separation(sol, OUT / "show_separation.png", samples=300))))
print("turn, zoom and scrub the show in a browser:", to_html(sol, OUT / "show.html"))""",
        ),
        (
            "md",
            """\
For the fleet the show is a sequence: ground → sphere, a 5 s hold, sphere → ground. A library of
the two formations (the sphere's slots in the assigned order) holds both reconfigurations, the
return one obtained by time reversal and certified anew; the export writes one Crazyswarm
`uav_trajectory` CSV per drone for the whole show, scaled to a 1:20 lab, and checks with cflib's
own packing that it fits a Crazyflie's 4 KB trajectory memory.""",
        ),
        (
            "code",
            """\
from frpqp.hybrid.library import build_library
from frpqp.io import export_crazyswarm_sequence

lib = build_library({"ground": start, "sphere": shape[slot]}, T=T, eps=eps, ellipsoid=ellipsoid, workers=1)
flight = export_crazyswarm_sequence(lib, ["ground", "sphere", "ground"], OUT / "show_crazyswarm", hold=5.0,
                                    scale=0.05)
print(f"{len(flight.paths)} files, {flight.pieces.n_pieces} pieces over {flight.pieces.duration:.0f} s each, "
      f"max position error {flight.max_error:.1e} m")
print(open(flight.summary).read()[:400])""",
        ),
        (
            "md",
            """\
To fly it (docs/flying.md has the details): take off, `goTo` each drone's first point (its start
on the scaled grid) and wait, upload each drone's CSV with `uploadTrajectory(0, 0, traj)`, start
them all with `allcfs.startTrajectory(0, timescale=1.0, relative=False)` (Crazyswarm's default is
relative, which would offset the show by where each drone happens to hover), wait the duration,
land. Take-off and `goTo` are not part of the certified plan: keep them apart in time.""",
        ),
        (
            "md",
            """\
## Shape to shape: a sphere becomes a star, for Skybrush

Show designers move hundreds to thousands of drones between point clouds. `frpqp.instances.shapes.show_shape`
gives a few (`"sphere"`, `"grid"`, `"ring"`, `"logo"`: a star in a vertical plane), every two
points at least `spacing` apart. 600 drones fly from a sphere to the star 30 m away in 20 s,
goals assigned, separation certified; the viewer plays the show (the closest pair drawn at every
frame, its distance over time in the chart), and `export_skybrush` writes a `.skyc` that Skybrush
Live and the Skybrush server load, with the fit error and the certified separation in its
metadata. The file starts and ends in the air: take-off and landing are added in Skybrush.""",
        ),
        (
            "code",
            """\
from frpqp.io.skybrush import export_skybrush
from frpqp.instances.shapes import show_shape

sphere_pts = show_shape("sphere", 600, spacing=1.0, center=(0.0, 0.0, 30.0))
star_pts = show_shape("logo", 600, spacing=1.0, center=(0.0, 30.0, 30.0))
show = frpqp.solve(sphere_pts, star_pts, T=20.0, eps=0.35, K=6, assign=True)
print(f"{show.status}, certified min separation {show.certificate.min_separation:.3f} m "
      f"(eps 0.35 m), cost {show.cost:.4g}, {show.solve_time:.2f} s")
print("the viewer:", to_html(show, OUT / "sphere_to_star.html"))
skyc = export_skybrush(show, OUT / "sphere_to_star.skyc", title="sphere to star")
meta = skyc.show["meta"]["frpqp"]
print(f"{skyc.path}: {skyc.n_drones} drones, {skyc.duration:g} s, max position error "
      f"{meta['max_position_error']:.2e} m (tol {meta['tolerance']:g})")
print("separation:", meta["separation"])
print("not covered:", meta["not_covered"])
assert show.certificate.holds and meta["max_position_error"] <= 1e-3""",
        ),
    ],
    "hybrid_wind_lossy": [
        (
            "md",
            """\
# The hybrid automaton under wind and lossy links

The paper's formations and library, flown with wind and gusts on every vehicle and sensor noise,
and with asynchronous switching over a channel that loses messages. A vehicle switches only when
its own guard holds and its peers' last deltas are fresh; lost messages delay switches but never
break the invariant. `frpqp.hybrid.batch.fly` runs R runs at once (vectorised).""",
        ),
        ("code", SETUP),
        (
            "code",
            """\
from frpqp import paper
from frpqp.hybrid.batch import fly, summarise
from frpqp.paper.run import paper_library
from frpqp.hybrid.tracking import Wind

library = paper_library()
sequence = ["line", "diamond", "wedge"]
wind = [Wind((0, 1, 2, 3), np.array([0.3, -0.2]), gust=0.3, gust_time=3.0)]
common = dict(center=paper.center, v_max=paper.v_max, a_max=paper.a_max, wind=wind, noise=0.02,
              radius=2.5, omega_n=2.0, dt=0.05, hold=2.0, runs=4)""",
        ),
        (
            "code",
            """\
results = {}
for loss in (0.0, 0.3, 0.6):
    run = fly(library, sequence, communication="async", loss=loss, seed=1, **common)
    results[loss] = run
    for s in summarise(run):
        print(f"loss {loss:.1f} run {s.seed}: {s.status:9} after {s.duration:6.1f} s, "
              f"switches at {[round(t, 1) for t in s.switch_times]}, "
              f"max error {max(s.max_error):.2f} m, violations {s.violations}")""",
        ),
        ("md", "Tracking error of every vehicle of run 0, with more and more messages lost."),
        (
            "code",
            """\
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
display(Image(filename=str(OUT / "wind_lossy.png")))""",
        ),
    ],
    "backend_comparison": [
        (
            "md",
            """\
# QP backends on the paper's instance

Every installed backend (`frpqp.available_backends()`) solves the paper's four reconfigurations,
without fallbacks (`backend=(name,)`): wall time, SCP iterations and the total cost J. All of
them must agree on the cost; they differ in speed.""",
        ),
        ("code", SETUP),
        (
            "code",
            """\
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
    print(f"{name:<20} {ms:8.1f} {its:10d} {cost:12.6f} {failed}")""",
        ),
        (
            "code",
            """\
ok = [r for r in rows if not r[4]]
costs = np.array([r[3] for r in ok])
print(f"{len(ok)} of {len(rows)} backends solved all four; costs agree to "
      f"{(costs.max() - costs.min()) / costs.min():.1e} (relative)")
assert len(ok) >= 3 and (costs.max() - costs.min()) / costs.min() < 1e-3""",
        ),
        (
            "code",
            """\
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
display(Image(filename=str(OUT / "backends.png")))""",
        ),
    ],
    "online_replanning": [
        (
            "md",
            """\
# Replanning in flight

The paper's first reconfiguration (line → diamond, time-scaled to its limits), UAV1 in wind with
its slow position loop, and a keep-out zone that appears on a vehicle's path while the group flies.
`frpqp.replan` plans again from the state the vehicles are in, at 10 Hz and at once after an event;
every plan it returns is certified over continuous time, and when there is no time (or no plan)
it returns a certified brake and hold.""",
        ),
        ("code", SETUP),
        (
            "code",
            """\
from frpqp.hybrid.events import FormationCommanded, VehicleLeaves, ZoneAppears
from frpqp.hybrid.inflight import simulate_inflight
from frpqp.hybrid.legs import library_legs
from frpqp.hybrid.tracking import Wind
from frpqp.paper.run import REAL_OMEGA_N, paper_library

library = paper_library()
(leg,), _ = library_legs(
    library, ["line", "diamond"], center=frpqp.paper.center, v_max=frpqp.paper.v_max, a_max=frpqp.paper.a_max
)
zone = frpqp.Cylinder(leg.position(0.5 * leg.T)[3], 2.0)  # on vehicle 3's path, at mid-leg
t_zone = 0.3 * leg.T  # known from 30 % of the leg on
c = leg.certificate
print(f"leg of {leg.T:.1f} s, certified min separation {c.min_separation:.4f} m (eps {leg.problem.eps:g})")
print(f"zone {zone.describe()} appears at {t_zone:.1f} s")""",
        ),
        (
            "md",
            "## One replan\n\nFrom the plan's own state the rest of the plan is kept; with the zone it is replanned; "
            "with no time at all, the certified brake and hold.",
        ),
        (
            "code",
            """\
for kwargs in ({}, {"obstacles": [zone]}, {"obstacles": [zone], "deadline": 0.0}):
    r = frpqp.replan(leg, t_zone, **kwargs)
    c = r.solution.certificate
    print(f"{r.status:>9}: {1e3 * r.solve_time:6.1f} ms, certified min separation {c.min_separation:.4f} m, "
          f"clearance {c.obstacle_clearance:.3g} m, T = {r.solution.T:.1f} s  ({r.reason})")""",
        ),
        ("md", "## The flight, with and without replanning"),
        (
            "code",
            """\
wind = [Wind((0,), np.array([0.15, -0.1]), gust=0.2, gust_time=3.0)]
omega = np.full(4, frpqp.paper.omega_n)
omega[0] = REAL_OMEGA_N
common = dict(wind=wind, omega_n=omega, eta=frpqp.paper.eta, replan_hz=10)
flown = simulate_inflight(leg, [ZoneAppears(t_zone, zone)], replan_from="reference", **common)
blind = simulate_inflight(leg, [ZoneAppears(t_zone, zone)], replan=False, **common)
lat = 1e3 * flown.latencies()
print(f"{len(flown.replans)} replans {flown.statuses()}, latency median {np.median(lat):.1f} ms, "
      f"p99 {np.percentile(lat, 99):.1f} ms (this machine, now)")
for name, run in (("with replanning", flown), ("without", blind)):
    print(f"{name:>16}: flown min separation {run.min_separation:.3f} m (eps - tracking bound "
          f"{run.eps - run.tracking_bound:.3f}), min clearance {run.min_clearance:.3f} m, "
          f"{run.incursions} incursions")""",
        ),
        (
            "code",
            """\
from frpqp.viz.inflight import plot_inflight

plot_inflight(flown, OUT / "online_replanning.png", compare=blind)
display(Image(filename=str(OUT / "online_replanning.png")))""",
        ),
        (
            "md",
            "## A vehicle leaves, another formation is commanded\n\nVehicle 2 leaves at 10 s; at 20 s the "
            "operator commands the wedge, to be reached within 25 s: the others replan without it.",
        ),
        (
            "code",
            """\
wedge = library.formations["wedge"].offsets + np.asarray(frpqp.paper.center)
events = [VehicleLeaves(10.0, 2), FormationCommanded(20.0, wedge, T=25.0, name="wedge")]
run = simulate_inflight(leg, events, replan_hz=5, dt=0.05)
for e in run.log:
    if e.kind in ("event", "switch") or (e.kind == "replan" and "kept" not in e.message):
        print(f"{e.time:6.2f} s  {e.kind:7} {e.message[:110]}")
end = run.actual[-1]
print("distance to the wedge at the end (m):", np.round(np.linalg.norm(end - wedge, axis=1), 3))""",
        ),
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
