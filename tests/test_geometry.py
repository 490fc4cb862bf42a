"""frpqp/plan/geometry.py and what it serves: ellipsoidal separation and keep-out obstacles, certified, solved, stored.

The geometry's arrays are checked against positions evaluated by frpqp.Trajectory (the end of
the file); the certificates against an independent dense check: ``position(t)`` on a fine grid,
then ``scipy.optimize.minimize_scalar`` from every grid minimum. The certificate's minimum must
agree within 1e-7 relative and never exceed the true one.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize_scalar

import frpqp
from frpqp import Cylinder, Sphere
from frpqp.errors import InfeasibleError, InputError, SeparationError, ShapeError
from frpqp.io import dump_problem, dump_solution, load_problem, load_solution, problem_to_dict, solution_to_dict
from frpqp.plan.certificate import certify, check, summarise
from frpqp.plan.scp import SCPOptions, run_scp
from frpqp.plan.variables import Variables
from frpqp.problem import Configuration, Problem
from frpqp.trajectory import Trajectory

GRID = 4001


# --------------------------------------------------------------------------- the independent check


def _refine(f: Any, t: np.ndarray, values: np.ndarray, T: float) -> float:
    """Smallest of f over [0, T]: the grid's local minima, each polished by a bounded scalar search."""
    h = t[1] - t[0]
    best = float(values.min())
    pad = np.concatenate([[np.inf], values, [np.inf]])
    for g in np.flatnonzero((values <= pad[:-2]) & (values <= pad[2:])):
        lo, hi = max(0.0, t[g] - h), min(T, t[g] + h)
        res = minimize_scalar(f, bounds=(lo, hi), method="bounded", options={"xatol": 1e-12 * T})
        best = min(best, float(res.fun))
    return best


def dense_separation(sol: Any) -> float:
    """The true minimum over t and pairs of ||(p_i - p_j) / ellipsoid||."""
    pr = sol.problem
    scale = 1.0 if pr.ellipsoid is None else np.asarray(pr.ellipsoid)
    t = np.linspace(0.0, pr.T, GRID)
    q = np.asarray(sol.position(t)) / scale
    best = np.inf
    for i in range(pr.n_vehicles):
        for j in range(i + 1, pr.n_vehicles):

            def f(s: float, i: int = i, j: int = j) -> float:
                p = np.asarray(sol.position(s)) / scale
                return float(np.linalg.norm(p[i] - p[j]))

            best = min(best, _refine(f, t, np.linalg.norm(q[:, i] - q[:, j], axis=1), pr.T))
    return best


def dense_clearance(sol: Any) -> float:
    """The true minimum over t, vehicles and obstacles of distance - radius."""
    pr = sol.problem
    t = np.linspace(0.0, pr.T, GRID)
    p = np.asarray(sol.position(t))
    best = np.inf
    for o in pr.obstacles:
        for i in range(pr.n_vehicles):

            def f(s: float, i: int = i, o: Any = o) -> float:
                return float(o.distance(np.asarray(sol.position(s))[i]) - o.radius)

            best = min(best, _refine(f, t, o.distance(p[:, i]) - o.radius, pr.T))
    return best


def assert_certified_like_dense(sol: Any) -> None:
    cert = frpqp.certify(sol)
    pr = sol.problem
    if pr.n_vehicles > 1:
        true = dense_separation(sol)
        assert cert.min_separation <= true * (1.0 + 1e-12)
        assert cert.min_separation == pytest.approx(true, rel=1e-7)
    if pr.obstacles:
        true = dense_clearance(sol)
        radius = pr.obstacles[cert.obstacle_index].radius
        assert cert.obstacle_clearance <= true + 1e-12 * (1.0 + radius)
        # as distances (clearance + radius): 1e-7 relative
        assert cert.obstacle_clearance + radius == pytest.approx(true + radius, rel=1e-7)
    else:
        assert cert.obstacle_clearance == np.inf and cert.obstacle_index == -1


# --------------------------------------------------------------------------- certificates of random trajectories


def random_trajectory(seed: int, dim: int, ellipsoid: Any, obstacles: Any, n: int = 3, K: int = 5) -> Trajectory:
    """Random input coefficients; the problem's boundary states are what they give (always consistent)."""
    rng = np.random.default_rng(seed)
    p0 = 15.0 * np.stack(np.unravel_index(np.arange(n), (n,) * dim), axis=1)[:, ::-1].astype(float)
    p0 += rng.normal(size=(n, dim))
    coef = rng.normal(size=(n, dim, K + 1)) * 2.0
    T = 10.0
    rest = Trajectory(Problem(p0, p0, T=T, eps=0.1, K=K), coef)
    initial = Configuration(p0, None, rest.acceleration(0.0))
    final = Configuration(rest.position(T), rest.velocity(T), rest.acceleration(T))
    return Trajectory(Problem(initial, final, T=T, eps=0.1, K=K, ellipsoid=ellipsoid, obstacles=obstacles), coef)


def _obstacles_between(traj: Trajectory, dim: int, seed: int) -> list[Any]:
    """Obstacles near the paths' middle, clear of the end points."""
    rng = np.random.default_rng(seed + 100)
    mid = np.asarray(traj.position(traj.T / 2))
    out: list[Any] = []
    for k in range(3):
        c = mid[k % len(mid)] + rng.normal(size=dim) * 2.0
        ends = np.concatenate([traj.problem.initial.p, traj.problem.final.p])
        kind = Cylinder if (k == 1 and dim == 3) else Sphere
        center = c[:2] if kind is Cylinder else c
        probe = kind(center, 1.0)
        r = 0.9 * float(probe.distance(ends).min())
        out.append(kind(center, max(r, 0.05)))
    return out


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("seed", range(4))
def test_certificate_matches_dense_check_with_ellipsoid_and_obstacles(seed: int, dim: int) -> None:
    ell = (1.0, 1.5) if dim == 2 else (1.0, 0.7, 2.0)
    base = random_trajectory(seed, dim, ell, None)
    traj = Trajectory(
        Problem(
            base.problem.initial,
            base.problem.final,
            T=base.T,
            eps=0.1,
            K=base.problem.K,
            ellipsoid=ell,
            obstacles=_obstacles_between(base, dim, seed),
        ),
        base.coef,
    )
    assert_certified_like_dense(traj_as_solution(traj))
    # the pruned certificate is the exhaustive one
    fast, full = certify(traj), summarise(traj.problem, check(traj))
    for name in ("min_separation", "obstacle_clearance"):
        assert getattr(fast, name) == pytest.approx(getattr(full, name), rel=1e-12, abs=1e-12)
    assert (fast.pair, fast.obstacle_vehicle, fast.obstacle_index) == (
        full.pair,
        full.obstacle_vehicle,
        full.obstacle_index,
    )


@settings(max_examples=15, deadline=None)
@given(scales=st.lists(st.floats(0.2, 5.0), min_size=3, max_size=3), seed=st.integers(0, 2**16))
def test_ellipsoid_certificate_is_the_scaled_minimum(scales: list[float], seed: int) -> None:
    traj = random_trajectory(seed, 3, None, None)
    pr = traj.problem
    scaled = Trajectory(Problem(pr.initial, pr.final, T=pr.T, eps=1e-3, K=pr.K, ellipsoid=scales), traj.coef)
    assert_certified_like_dense(traj_as_solution(scaled))


def traj_as_solution(traj: Trajectory) -> Any:
    return frpqp.Solution(problem=traj.problem, coef=traj.coef, certificate=certify(traj))


# --------------------------------------------------------------------------- solving


def test_the_ellipsoid_bends_what_the_sphere_lets_pass() -> None:
    """Two 3-D vehicles cross 1.5 eps above one another: fine for the sphere, too close for (1, 1, 2)."""
    eps = 2.0
    start = np.array([[0.0, 0.0, 0.0], [20.0, 0.0, 1.5 * eps]])
    goal = np.array([[20.0, 0.0, 0.0], [0.0, 0.0, 1.5 * eps]])
    sphere = frpqp.solve(start, goal, T=10, eps=eps, backend="auto")
    assert sphere.iterations == 0 and sphere.certificate.holds  # the straight lines
    ell = frpqp.solve(start, goal, T=10, eps=eps, backend="auto", ellipsoid=(1, 1, 2))
    c = ell.certificate
    assert c.holds and c.min_separation >= eps * (1 - 1e-12)
    assert ell.problem.ellipsoid == (1.0, 1.0, 2.0)
    t = np.linspace(0.0, 10.0, 201)
    p = np.asarray(ell.position(t))
    gap = np.abs(p[:, 1, 2] - p[:, 0, 2])
    assert gap.max() > 1.5 * eps * 1.2 and gap.max() >= 2.0 * eps * (1 - 1e-6)  # the vertical gap grows to 2 eps
    assert ell.cost > sphere.cost * (1 + 1e-6)
    assert_certified_like_dense(ell)
    # the sphere's answer is not certified under the ellipsoid norm
    scaled = Trajectory(ell.problem, sphere.coef)
    assert not certify(scaled).holds and certify(scaled).min_separation == pytest.approx(0.75 * eps)


@pytest.mark.parametrize("backend", ["auto", "osqp"])
@pytest.mark.parametrize("case", ["2d", "3d"])
def test_vehicles_go_around_spheres_and_cylinders(case: str, backend: str) -> None:
    if case == "2d":  # a disc and a 2-D cylinder (a disc too) across two straight paths, one through its center
        start, goal = np.array([[0.0, 0.0], [0.0, 8.0]]), np.array([[20.0, 0.0], [20.0, 8.0]])
        obstacles = [Sphere([10.0, 0.2], 3.0), Cylinder([12.0, 8.0], 2.0)]
    else:
        start = np.array([[0.0, 0.0, 0.0], [0.0, 10.0, 0.0], [0.0, 20.0, 1.0]])
        goal = np.array([[30.0, 0.0, 0.0], [30.0, 10.0, 0.0], [30.0, 20.0, 1.0]])
        obstacles = [Sphere([15.0, 0.5, 0.3], 3.0), Cylinder([20.0, 9.0], 2.0), Cylinder([15.0, 20.0], 2.0)]
    sol = frpqp.solve(start, goal, T=10, eps=2, obstacles=obstacles, backend=backend)
    c = sol.certificate
    assert c.holds and c.obstacle_clearance >= 0 and sol.iterations > 0
    assert 0 <= c.obstacle_vehicle < len(start) and 0 <= c.obstacle_index < len(obstacles)
    assert "obstacle clearance" in c.describe()
    var = Variables(sol.problem)
    straight = Trajectory(sol.problem, var.coef(np.zeros(var.shape)))  # the unconstrained optimum: through them
    assert certify(straight).obstacle_clearance < 0
    assert_certified_like_dense(sol)


def test_split_steps_keep_obstacles_and_the_ellipsoid() -> None:
    start = np.array([[0.0, 0.0, 0.0], [0.0, 10.0, 0.0], [0.0, 20.0, 1.0]])
    goal = np.array([[30.0, 0.0, 0.0], [30.0, 10.0, 0.0], [30.0, 20.0, 1.0]])
    pr = Problem(
        start,
        goal,
        T=10,
        eps=2,
        ellipsoid=(1, 1, 2),
        obstacles=[Sphere([15.0, 0.5, 0.3], 3.0), Cylinder([20.0, 9.0], 2.0), Cylinder([15.0, 20.0], 2.0)],
    )
    for method in ("central", "split"):
        sol = run_scp(pr, SCPOptions(method=method))
        assert sol.certificate.holds and sol.certificate.obstacle_clearance >= 0
        assert_certified_like_dense(sol)


def test_a_single_vehicle_through_a_center_goes_around_deterministically() -> None:
    runs = [
        frpqp.solve([[0.0, 0.0]], [[20.0, 0.0]], T=10, eps=1, obstacles=[Sphere([10.0, 0.0], 3.0)], backend="auto")
        for _ in range(2)
    ]
    assert all(r.certificate.holds for r in runs)
    assert np.array_equal(runs[0].coef, runs[1].coef)
    assert runs[0].certificate.obstacle_clearance == pytest.approx(0.0, abs=1e-3)  # tight: around, not far out


def test_without_ellipsoid_and_obstacles_nothing_changes() -> None:
    sol = frpqp.solve_problem(frpqp.paper.problem("line", "diamond"), backend="auto")
    c = sol.certificate
    assert c.holds and c.obstacle_clearance == np.inf and (c.obstacle_vehicle, c.obstacle_index) == (-1, -1)
    assert "obstacle" not in c.describe()


# --------------------------------------------------------------------------- diagnosis


def test_an_obstacle_that_cannot_be_passed_is_named() -> None:
    with pytest.raises(
        InfeasibleError,
        match=r"vehicle 0 comes within .* m of obstacle 0 \(Sphere at \[10\.0, 0\.0\], "
        r"radius 5\) at t = .* s, .* m inside it; .*relax that region.*moving "
        r"the obstacle",
    ) as exc:
        frpqp.solve(
            [[0.0, 0.0]],
            [[20.0, 0.0]],
            T=30,
            eps=10,
            obstacles=[Sphere([10.0, 0.0], 5.0)],
            regions=[frpqp.Region(0, [-1, -1], [21, 1])],
            backend="auto",
            max_iter=20,
        )
    e = exc.value
    assert e.kind == "obstacle" and e.vehicle == 0 and e.obstacle == 0 and e.violation > 0 and 0 < e.time < 30


def test_a_region_blocked_swap_suggests_relaxing_the_region() -> None:
    box = ([-1.0, -1.0], [21.0, 1.0])
    with pytest.raises(InfeasibleError, match=r"rides its region's bound .*: relax that region, or try a larger T"):
        frpqp.solve(
            [[0.0, 0.0], [20.0, 0.0]],
            [[20.0, 0.0], [0.0, 0.0]],
            T=30,
            eps=10,
            backend="auto",
            regions=[frpqp.Region(0, *box), frpqp.Region(1, *box)],
            max_iter=20,
        )


def test_separation_failures_say_the_ellipsoid_norm() -> None:
    with pytest.raises(InfeasibleError, match=r"in the ellipsoid norm \(axis scales \[1\.0, 1\.0, 3\.0\]\)"):
        # two vehicles that must swap through a tube too narrow for the ellipsoid
        frpqp.solve(
            [[0.0, 0.0, 0.0], [20.0, 0.0, 0.0]],
            [[20.0, 0.0, 0.0], [0.0, 0.0, 0.0]],
            T=30,
            eps=10,
            ellipsoid=(1, 1, 3),
            regions=[frpqp.Region(0, [-1, -1, -1], [21, 1, 1]), frpqp.Region(1, [-1, -1, -1], [21, 1, 1])],
            backend="auto",
            max_iter=10,
        )


# --------------------------------------------------------------------------- bad inputs

S3 = np.array([[0.0, 0.0, 0.0], [30.0, 0.0, 0.0]])
G3 = np.array([[0.0, 30.0, 0.0], [30.0, 30.0, 0.0]])

BAD: list[tuple[dict[str, Any], type[Exception], str]] = [  # ids: BAD_IDS, rows of docs/bad-inputs.md
    (
        {"obstacles": [Sphere([0.3, 0.0, 0.0], 1.0)]},
        InputError,
        r"^initial: vehicle 0 is 0\.3 m from obstacle 0 \(Sphere at \[0\.3, 0\.0, 0\.0\], radius 1\)",
    ),
    (
        {"obstacles": [Sphere([50.0, 50.0, 50.0], 1.0), Cylinder([30.2, 30.0], 0.5)]},
        InputError,
        r"^final: vehicle 1 is 0\.2 m from obstacle 1 \(Cylinder at \[30\.2, 30\.0\], radius 0\.5\)",
    ),
    ({"obstacles": 5}, InputError, r"^obstacles: expected a sequence of obstacles .* got 5"),
    ({"obstacles": ["ball"]}, InputError, r"^obstacles\[0\]: expected a frpqp\.Sphere"),
    (
        {"obstacles": [{"kind": "sphere", "center": [9.0, 9.0, 9.0], "radius": 0.0}]},
        InputError,
        r"^obstacles\[0\]: radius: must be positive and finite, got 0",
    ),
    (
        {"obstacles": [{"kind": "box", "center": [9.0, 9.0, 9.0], "radius": 1.0}]},
        InputError,
        r"^obstacles\[0\]: kind: expected one of \['cylinder', 'sphere'\], got 'box'",
    ),
    (
        {"obstacles": [Sphere([9.0, 9.0], 1.0)]},
        ShapeError,
        r"^obstacles\[0\]: center: a Sphere in 3-D needs a center of shape \(3,\), got \(2,\)",
    ),
    (
        {"obstacles": [{"kind": "sphere", "center": [9.0, 9.0, 1e13], "radius": 1.0}]},
        InputError,
        r"^obstacles\[0\]: a center coordinate or a radius beyond what frpqp accepts",
    ),
    ({"ellipsoid": (1.0, 2.0)}, ShapeError, r"^ellipsoid: expected 3 axis scales \(one per axis, D = 3\), got shape"),
    ({"ellipsoid": (1.0, 0.0, 2.0)}, InputError, r"^ellipsoid: every axis scale must be positive"),
    ({"ellipsoid": (1.0, -1.0, 2.0)}, InputError, r"^ellipsoid: every axis scale must be positive"),
    ({"ellipsoid": (1.0, float("nan"), 2.0)}, InputError, r"^ellipsoid: contains NaN or inf"),
    ({"ellipsoid": (1.0, True, 2.0)}, InputError, r"^ellipsoid: expected an array of numbers, got True"),
    ({"ellipsoid": 2.0}, InputError, r"^ellipsoid: expected None or a sequence of 3 positive axis scales, got 2\.0"),
]


BAD_IDS = [
    "start-inside-sphere",
    "goal-inside-cylinder",
    "obstacles-int",
    "obstacle-string",
    "obstacle-radius-zero",
    "obstacle-kind-unknown",
    "obstacle-center-shape",
    "obstacle-far",
    "ellipsoid-length",
    "ellipsoid-zero",
    "ellipsoid-negative",
    "ellipsoid-nan",
    "ellipsoid-bool",
    "ellipsoid-scalar",
]


@pytest.mark.parametrize(("kwargs", "error", "match"), BAD, ids=BAD_IDS)
def test_bad_geometry_is_refused_by_argument(kwargs: dict[str, Any], error: type[Exception], match: str) -> None:
    kwargs = {"eps": 1.0, **kwargs}
    with pytest.raises(error, match=match):
        frpqp.solve(S3, G3, T=30, **kwargs)


def test_every_bad_geometry_case_is_documented() -> None:
    doc = (Path(__file__).resolve().parent.parent / "docs" / "bad-inputs.md").read_text(encoding="utf-8")
    missing = [i for i in BAD_IDS if f"| `{i}` |" not in doc]
    assert not missing, f"docs/bad-inputs.md lacks {missing}"


def test_an_ellipsoid_can_make_the_ends_too_close() -> None:
    with pytest.raises(
        SeparationError,
        match=r"^initial: vehicles 0 and 1 are 7\.5 apart in the ellipsoid norm "
        r"\(axis scales \[1\.0, 1\.0, 2\.0\]\), less than eps = 10",
    ):
        frpqp.solve(
            [[0.0, 0.0, 0.0], [0.0, 0.0, 15.0]], [[9.0, 0.0, 0.0], [9.0, 0.0, 15.0]], T=10, eps=10, ellipsoid=(1, 1, 2)
        )


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: Sphere([0.0, 0.0], -1.0), r"^radius: must be positive and finite, got -1"),
        (lambda: Sphere([0.0, 0.0], float("inf")), r"^radius: must be positive and finite"),
        (lambda: Sphere([0.0, 0.0], True), r"^radius: expected a number, got True"),
        (lambda: Sphere([0.0, float("nan")], 1.0), r"^center: contains NaN or inf"),
        (lambda: Sphere("abc", 1.0), r"^center: expected an array of numbers, got a string"),
        (lambda: Sphere(np.zeros((1, 2)), 1.0), r"^center: expected a 1-D array of coordinates"),
        (lambda: Sphere([[0.0, 1.0]], 1.0), r"^center: expected a 1-D array of coordinates, got shape \(1, 2\)"),
        (lambda: Cylinder([0.0, 0.0, 1.0], 1.0), r"^center: a Cylinder's center is its axis's \(x, y\)"),
    ],
)
def test_obstacles_refuse_bad_fields(make: Any, match: str) -> None:
    with pytest.raises(InputError, match=match):
        make()


def test_obstacle_classes() -> None:
    s, c = Sphere([1.0, 2.0, 3.0], 2.0), Cylinder([1.0, 2.0], 0.5)
    assert s.axes == (0, 1, 2) and c.axes == (0, 1) and isinstance(s, frpqp.Obstacle)
    assert s == Sphere(np.array([1.0, 2.0, 3.0]), 2) and s != c
    assert c.distance([[1.0, 3.0, 100.0]]) == pytest.approx([1.0])  # the vertical axis: z does not count
    assert "Sphere" in frpqp.__all__ and "Cylinder" in frpqp.__all__
    with pytest.raises(AttributeError):
        s.radius = 3.0  # type: ignore[misc]  # frozen


# --------------------------------------------------------------------------- documents


@pytest.fixture(scope="module")
def geo_solution() -> Any:
    start = np.array([[0.0, 0.0, 0.0], [0.0, 10.0, 0.0]])
    goal = np.array([[30.0, 0.0, 0.0], [30.0, 10.0, 0.0]])
    return frpqp.solve(
        start,
        goal,
        T=10,
        eps=2,
        ellipsoid=(1, 1, 2),
        backend="auto",
        obstacles=[Sphere([15.0, 0.5, 0.3], 3.0), Cylinder([20.0, 9.0], 2.0)],
    )


def test_problem_and_solution_documents_round_trip_bit_for_bit(geo_solution: Any, tmp_path: Path) -> None:
    pr = geo_solution.problem
    doc = problem_to_dict(pr)
    assert doc["ellipsoid"] == [1.0, 1.0, 2.0]
    assert doc["obstacles"] == [
        {"kind": "sphere", "center": [15.0, 0.5, 0.3], "radius": 3.0},
        {"kind": "cylinder", "center": [20.0, 9.0], "radius": 2.0},
    ]
    text = dump_problem(pr, tmp_path / "p.json").read_text()
    again = load_problem(tmp_path / "p.json")
    assert again.ellipsoid == pr.ellipsoid and again.obstacles == pr.obstacles
    assert dump_problem(again, tmp_path / "p2.json").read_text() == text
    s_text = dump_solution(geo_solution, tmp_path / "s.json").read_text()
    back = load_solution(tmp_path / "s.json")
    assert np.array_equal(back.coef, geo_solution.coef) and back.certificate == geo_solution.certificate
    assert dump_solution(back, tmp_path / "s2.json").read_text() == s_text
    cert = json.loads(s_text)["certificate"]
    assert {"obstacle_clearance", "obstacle_vehicle", "obstacle_index", "obstacle_time"} <= set(cert)


def test_old_documents_without_the_new_fields_still_load(geo_solution: Any) -> None:
    plain = frpqp.solve_problem(frpqp.paper.problem("line", "diamond"), backend="auto")
    doc = solution_to_dict(plain)
    for key in ("ellipsoid", "obstacles"):
        del doc["problem"][key]
    for key in ("obstacle_clearance", "obstacle_vehicle", "obstacle_index", "obstacle_time"):
        del doc["certificate"][key]
    back = load_solution(doc)
    assert back.certificate == plain.certificate and back.problem.obstacles == () and back.problem.ellipsoid is None


@pytest.mark.parametrize(
    ("path", "value", "match"),
    [
        (("ellipsoid",), [1.0, 1.0], r"\$\.ellipsoid: expected 3 numbers, got 2"),
        (("ellipsoid",), [1.0, 0.0, 1.0], r"\$\.ellipsoid\[1\]: every axis scale must be positive"),
        (("obstacles",), {"kind": "sphere"}, r"\$\.obstacles: expected an array, got an object"),
        (("obstacles", 0, "kind"), "box", r"\$\.obstacles\[0\]\.kind: expected one of"),
        (("obstacles", 0, "radius"), -1.0, r"\$\.obstacles\[0\]\.radius: must be positive"),
        (("obstacles", 1, "center"), [1.0, 2.0, 3.0], r"\$\.obstacles\[1\]\.center: expected 2 numbers, got 3"),
        (("obstacles", 0, "center"), [0.0, 0.0, 0.0], r"\$\.initial: vehicle 0 is .* m from obstacle 0"),
        (("obstacles", 0, "colour"), "red", r"\$\.obstacles\[0\]\.colour: unknown field"),
    ],
)
def test_problem_documents_name_bad_geometry_fields(
    geo_solution: Any, path: tuple[Any, ...], value: Any, match: str
) -> None:
    doc = problem_to_dict(geo_solution.problem)
    target: Any = doc
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = value
    with pytest.raises(InputError, match=match):
        load_problem(doc)


def test_certificate_obstacle_index_is_checked(geo_solution: Any) -> None:
    doc = solution_to_dict(geo_solution)
    doc["certificate"]["obstacle_index"] = 5
    with pytest.raises(InputError, match=r"\$\.certificate\.obstacle_index: obstacle 5 out of range for 2 obstacles"):
        load_solution(doc)


# --------------------------------------------------------------------------- library, CLI, figures, viewer


def test_a_library_with_ellipsoid_and_obstacles_round_trips(tmp_path: Path) -> None:
    from frpqp.hybrid.formations import Formation
    from frpqp.hybrid.library import build_library
    from frpqp.io import dump_library, load_library

    forms = [
        Formation("row", [[-10.0, 0.0, 0.0], [10.0, 0.0, 0.0]]),
        Formation("column", [[0.0, -10.0, 0.0], [0.0, 10.0, 0.0]]),
    ]
    center = [100.0, 50.0, 10.0]
    lib = build_library(
        forms,
        T=10,
        eps=4,
        center=center,
        ellipsoid=(1, 1, 2),
        workers=1,
        obstacles=[Sphere([100.0, 50.0, 10.0], 2.0), Cylinder([105.0, 55.0], 1.0)],
    )
    assert lib.params["ellipsoid"] == [1.0, 1.0, 2.0]
    assert lib.params["obstacles"][1] == {"kind": "cylinder", "center": [105.0, 55.0], "radius": 1.0}
    edge = lib[("row", "column")]
    assert edge.problem.obstacles == (Sphere([0.0, 0.0, 0.0], 2.0), Cylinder([5.0, 5.0], 1.0))  # the center's frame
    assert edge.certificate.holds and edge.certificate.obstacle_clearance >= 0 and edge.problem.ellipsoid == (1, 1, 2)
    assert_certified_like_dense(edge)
    assert lib[("column", "row")].certificate.holds  # the time reversal, certified anew
    text = dump_library(lib, tmp_path / "lib.json").read_text()
    back = load_library(tmp_path / "lib.json")
    assert back.params == lib.params and np.array_equal(back[("row", "column")].coef, edge.coef)
    assert dump_library(back, tmp_path / "lib2.json").read_text() == text
    old = json.loads(text)  # as a library written before the two parameters
    for key in ("ellipsoid", "obstacles"):
        del old["params"][key]
    for e in old["edges"]:
        for key in ("obstacle_clearance", "obstacle_vehicle", "obstacle_index", "obstacle_time"):
            del e["certificate"][key]
    plain = load_library(old)  # a library written before the two parameters: read as a sphere, no obstacles
    assert plain.params["ellipsoid"] is None and plain.params["obstacles"] == []
    assert plain[("row", "column")].problem.obstacles == ()


def test_cli_library_build_takes_an_ellipsoid(tmp_path: Path) -> None:
    from frpqp.cli import main
    from frpqp.io import dump_formations, load_library

    dump_formations(
        {"row": [[-10.0, 0.0, 0.0], [10.0, 0.0, 0.0]], "column": [[0.0, -10.0, 0.0], [0.0, 10.0, 0.0]]},
        tmp_path / "f.json",
    )
    out = tmp_path / "lib.json"
    assert (
        main(
            [
                "--no-progress",
                "library",
                "build",
                str(tmp_path / "f.json"),
                "-o",
                str(out),
                "--T",
                "10",
                "--eps",
                "4",
                "--ellipsoid",
                "1",
                "1",
                "2",
            ]
        )
        == 0
    )
    lib = load_library(out)
    assert lib.params["ellipsoid"] == [1.0, 1.0, 2.0]
    assert all(e.problem.ellipsoid == (1.0, 1.0, 2.0) and e.certificate.holds for e in lib.entries.values())


def test_cli_solves_documents_with_obstacles(geo_solution: Any, tmp_path: Path, capsys: Any) -> None:
    from frpqp.cli import main

    dump_problem(geo_solution.problem, tmp_path / "p.json")
    assert (
        main(["--no-progress", "solve", str(tmp_path / "p.json"), "-o", str(tmp_path / "s.json"), "--backend", "auto"])
        == 0
    )
    err = capsys.readouterr().err
    assert "(ellipsoid norm)" in err and "obstacle clearance" in err
    assert load_solution(tmp_path / "s.json").certificate.holds


def test_figures_draw_obstacles_and_the_scaled_separation(geo_solution: Any, tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    from frpqp.viz.figures import plot_paths, plot_separation

    flat = frpqp.solve(
        [[0.0, 0.0], [0.0, 8.0]],
        [[20.0, 0.0], [20.0, 8.0]],
        T=10,
        eps=2,
        backend="auto",
        obstacles=[Sphere([10.0, 0.2], 3.0), Cylinder([12.0, 8.0], 2.0)],
    )
    for sol, name in ((flat, "flat.png"), (geo_solution, "space.png")):
        assert plot_paths(sol, tmp_path / name).stat().st_size > 1000
    assert plot_separation(geo_solution, tmp_path / "sep.png").stat().st_size > 1000


def test_viewer_reads_the_obstacles_and_ellipsoid(geo_solution: Any, tmp_path: Path) -> None:
    from frpqp.viz.html import to_html

    text = to_html(geo_solution, tmp_path / "v.html").read_text(encoding="utf-8")
    m = re.search(r'<script type="application/json" id="frpqp-data">(.*?)</script>', text, re.DOTALL)
    assert m is not None
    (seg,) = json.loads(m.group(1))["clips"][0]["segments"]
    assert seg["ellipsoid"] == [1.0, 1.0, 2.0]
    assert seg["obstacles"] == [
        {"kind": "sphere", "center": [15.0, 0.5, 0.3], "radius": 3.0},
        {"kind": "cylinder", "center": [20.0, 9.0], "radius": 2.0},
    ]


def test_culling_works_in_the_ellipsoid_norm() -> None:
    """Beyond ALL_PAIRS pairs the certificate culls with swept boxes: scaled per axis, the minimum is the scaled one."""
    from frpqp.plan.certificate import pair_minima, separation_series
    from frpqp.plan.culling import ALL_PAIRS

    n = 100
    assert n * (n - 1) // 2 > ALL_PAIRS
    traj = random_trajectory(7, 3, None, None, n=n, K=4)
    pr = traj.problem
    scaled = Trajectory(Problem(pr.initial, pr.final, T=pr.T, eps=1e-3, K=pr.K, ellipsoid=(1.0, 0.5, 3.0)), traj.coef)
    iu, ju = np.triu_indices(n, 1)
    dist, _, _ = pair_minima(separation_series(scaled), np.stack([iu, ju], axis=1))
    cert = certify(scaled)
    assert cert.min_separation == pytest.approx(float(dist.min()), rel=1e-12)
    assert cert.pair == (int(iu[dist.argmin()]), int(ju[dist.argmin()]))


# ---- frpqp/plan/geometry.py itself ----------------------------------------------------------------


def _geo_problem(ellipsoid=None, obstacles=()):
    rng = np.random.default_rng(5)
    start, goal = rng.uniform(-6, 6, size=(2, 4, 3))
    return Problem(start, goal, T=8.0, eps=0.5, K=6, ellipsoid=ellipsoid, obstacles=list(obstacles))


def _random_traj(problem, seed=0):
    rng = np.random.default_rng(seed)
    return Trajectory(problem, rng.normal(scale=0.2, size=(problem.n_vehicles, problem.dim, problem.K + 1)))


def test_geometry_is_computed_once_per_problem() -> None:
    from frpqp.plan.geometry import geometry

    plain_a, plain_b = _geo_problem(), Problem(np.eye(2, 3) * 5, -np.eye(2, 3) * 5, T=1.0, eps=1.0)
    assert geometry(plain_a) is geometry(plain_b)  # one shared geometry for the sphere without obstacles
    assert geometry(plain_a).inv_scale is None and geometry(plain_a).n_obstacles == 0
    pr = _geo_problem(ellipsoid=(1.0, 2.0, 4.0), obstacles=[Sphere([21.0, 2.0, 3.0], 1.5), Cylinder([24.0, 5.0], 2.0)])
    g = geometry(pr)
    assert geometry(pr) is g
    assert np.array_equal(g.inv_scale, [1.0, 0.5, 0.25]) and not g.inv_scale.flags.writeable
    assert np.array_equal(g.mask, [[1, 1, 1], [1, 1, 0]]) and np.array_equal(g.center, [[21, 2, 3], [24, 5, 0]])
    assert np.array_equal(g.radius, [1.5, 2.0]) and g.n_obstacles == 2


def test_scaled_series_is_the_position_over_the_ellipsoid() -> None:
    from numpy.polynomial import legendre

    from frpqp.plan.geometry import scaled_series

    scales = np.array([1.0, 2.0, 0.5])
    pr = _geo_problem(ellipsoid=tuple(scales))
    traj = _random_traj(pr)
    t = np.linspace(0, pr.T, 97)
    got = legendre.legval(2 * t / pr.T - 1, np.moveaxis(scaled_series(pr, traj.series[0]), -1, 0))  # (N, D, M)
    assert np.allclose(np.moveaxis(got, -1, 0), traj.position(t) / scales, rtol=1e-12, atol=1e-12)
    plain = _geo_problem()
    assert scaled_series(plain, traj.series[0]) is traj.series[0]


def test_obstacle_differences_are_the_masked_offsets() -> None:
    from numpy.polynomial import legendre

    from frpqp.plan.geometry import obstacle_differences

    obstacles = [Sphere([21.0, 2.0, 3.0], 1.5), Cylinder([24.0, 5.0], 2.0), Sphere([-21.0, 0.0, 2.0], 0.5)]
    pr = _geo_problem(obstacles=obstacles)
    traj = _random_traj(pr, seed=1)
    pos = traj.series[0]
    mono = np.apply_along_axis(legendre.leg2poly, -1, pos)
    t = np.linspace(0, pr.T, 41)
    x = 2 * t / pr.T - 1
    p = traj.position(t)  # (T, N, D)
    mask = np.array([[1, 1, 1], [1, 1, 0], [1, 1, 1]], dtype=float)
    center = np.array([[21.0, 2.0, 3.0], [24.0, 5.0, 0.0], [-21.0, 0.0, 2.0]])
    for vehicles in (None, np.array([3, 1])):
        diff = obstacle_differences(pr, mono, vehicles)
        who = np.arange(4) if vehicles is None else vehicles
        assert diff.shape == (len(who) * 3, 3, pos.shape[-1])
        values = np.polynomial.polynomial.polyval(x, np.moveaxis(diff, -1, 0))  # (Q, D, T)
        for r, i in enumerate(who):
            for k in range(3):
                want = mask[k] * (p[:, i] - center[k])
                assert np.allclose(values[r * 3 + k].T, want, atol=1e-9)


def test_obstacle_normals() -> None:
    from frpqp.plan.geometry import obstacle_normals

    mask = np.array([[1.0, 1.0, 1.0], [1.0, 1.0, 0.0], [1.0, 1.0, 1.0], [0.0, 1.0, 1.0]])
    d = np.array([[3.0, 0.0, 4.0], [0.5, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    radius = np.array([1.0, 2.0, 1.0, 1.0])
    chord = np.array([[1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    right = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 2.0], [1.0, 0.0, 0.0]])
    n = obstacle_normals(d, radius, chord, right, mask, 1e-12)
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0)
    assert np.allclose(n[0], [0.6, 0.0, 0.8])  # outside: radial
    # Inside: the offset across the chord (unit, orthogonal to the chord, on the offset's side).
    u = np.array([1.0, 1.0, 0.0]) / np.sqrt(2)
    assert abs(n[1] @ u) < 1e-12 and n[1] @ d[1] > 0 and np.allclose(n[1], [0.5**0.5, -(0.5**0.5), 0.0])
    assert np.allclose(n[2], [0.0, 0.0, 1.0])  # through the center: the vehicle's right
    assert np.allclose(n[3], [0.0, 1.0, 0.0])  # no right in the obstacle's axes: its first axis


def test_a_tilted_swap_turns_about_its_own_plane() -> None:
    from frpqp.plan.geometry import lateral, plane_normal

    n = 12
    a = 2 * np.pi * np.arange(n) / n
    flat = np.c_[np.cos(a), np.sin(a), np.zeros(n)] * 5.0
    chord = -2 * flat  # an antipodal swap in z = 0: its normal is z, the default axis
    assert plane_normal(chord) is None
    right = lateral(chord)
    assert np.allclose(right, np.cross(chord, [0.0, 0.0, 1.0]) / 10.0)  # every vehicle the same way round
    q, _ = np.linalg.qr(np.random.default_rng(3).normal(size=(3, 3)))
    normal = plane_normal(chord @ q.T)
    assert normal is not None and np.isclose(np.linalg.norm(normal), 1.0) and normal[2] >= 0
    assert np.allclose(normal @ (chord @ q.T).T, 0.0)
    tilted = lateral(chord @ q.T, normal)  # the same swap in a tilted plane: the same rights, rotated
    assert np.allclose(tilted, right @ q.T) or np.allclose(tilted, -right @ q.T)
    # Chords that span space evenly (a cube's diagonals) or lie on a line have no plane.
    cube = np.array([[1.0, 1.0, 1.0], [1.0, -1.0, 1.0], [-1.0, 1.0, 1.0], [-1.0, -1.0, 1.0]])
    assert plane_normal(np.r_[cube, -cube]) is None
    assert plane_normal(np.array([[1.0, 2.0, 3.0], [-1.0, -2.0, -3.0]])) is None


def test_a_tilted_swap_is_solved_as_the_flat_one_rotated() -> None:
    n, eps = 10, 1.0
    a = 2 * np.pi * np.arange(n) / n
    radius = eps / 0.6 / (2 * np.sin(np.pi / n))
    flat = np.c_[np.cos(a), np.sin(a), np.zeros(n)] * radius
    q, _ = np.linalg.qr(np.random.default_rng(5).normal(size=(3, 3)))
    sol_flat = frpqp.solve(flat, -flat, T=10.0, eps=eps, K=6)
    sol_tilted = frpqp.solve(flat @ q.T, -flat @ q.T, T=10.0, eps=eps, K=6)
    assert sol_flat.certificate.holds and sol_tilted.certificate.holds
    assert sol_tilted.cost == pytest.approx(sol_flat.cost, rel=1e-6)
    mid = sol_flat.position(5.0)
    assert np.allclose(sol_tilted.position(5.0), mid @ q.T, atol=1e-6 * radius)
