"""frpqp/plan/diagnosis.py: the closest iterate's worst violation, named, measured and hinted at.

Each case builds an iterate that breaks one bound (the unconstrained optimum z = 0 of a problem
made to break it) and checks the error's kind, its pair or vehicle, its time and its violation
against positions, speeds and accelerations sampled densely with frpqp.Trajectory.
"""

from __future__ import annotations

import numpy as np
import pytest

import frpqp
from frpqp.plan.diagnosis import diagnose
from frpqp.plan.variables import Variables
from frpqp.trajectory import Trajectory

T = 10.0
TIMES = np.linspace(0.0, T, 20001)


def _closest(problem):
    """The diagnosis of the unconstrained optimum (z = 0) of ``problem``, and that trajectory."""
    var = Variables(problem)
    z = np.zeros(var.shape)
    return diagnose(problem, var, (var.cost(z), z), 7), Trajectory(problem, var.coef(z))


def _norms(values):
    return np.linalg.norm(values, axis=-1)  # (M, N)


def _swap(**kw):
    start = np.array([[0.0, 0.0], [10.0, 0.5]])
    goal = np.array([[10.0, 0.0], [0.0, 0.5]])
    return frpqp.Problem(start, goal, T=T, eps=3.0, K=5, **kw)


def test_no_qp_solution_at_all():
    problem = _swap()
    err = diagnose(problem, Variables(problem), None, 4)
    assert err.kind == "separation" and str(err) == "no QP solution in 4 iterations" and err.solution is None


def test_a_pair_that_stays_too_close_is_named_with_its_time_and_shortfall():
    err, traj = _closest(_swap())
    gap = _norms(traj.position(TIMES)[:, 0] - traj.position(TIMES)[:, 1])
    assert err.kind == "separation" and err.pair == (0, 1)
    assert err.violation == pytest.approx(3.0 - gap.min(), abs=1e-6)
    assert err.time == pytest.approx(TIMES[gap.argmin()], abs=1e-3)
    assert "vehicles 0 and 1 come within" in str(err) and "try a larger T, a larger K or a smaller eps" in str(err)
    assert err.solution is not None and np.array_equal(err.solution.coef, traj.coef)


def test_the_ellipsoid_norm_is_said_and_measured():
    err, traj = _closest(_swap(ellipsoid=(1.0, 0.25)))
    d = traj.position(TIMES)[:, 0] - traj.position(TIMES)[:, 1]
    gap = _norms(d / np.array([1.0, 0.25]))
    assert err.kind == "separation" and err.violation == pytest.approx(3.0 - gap.min(), abs=1e-6)
    assert "in the ellipsoid norm (axis scales [1.0, 0.25])" in str(err)


def test_a_vehicle_held_at_its_region_bound_is_the_hint():
    # Vehicle 0 runs along y = 0, its region's upper bound in y: the box blocks the way round.
    region = frpqp.Region(0, lower=[-1.0, -5.0], upper=[11.0, 0.0])
    err, _ = _closest(_swap(regions=[region]))
    assert err.kind == "separation"
    assert "vehicle 0 rides its region's bound" in str(err) and "relax that region" in str(err)


def test_an_obstacle_on_the_path_is_named():
    sphere = frpqp.Sphere(center=[5.0, 0.0], radius=2.0)
    start, goal = np.array([[0.0, 0.0], [0.0, 20.0]]), np.array([[10.0, 0.0], [10.0, 20.0]])
    err, traj = _closest(frpqp.Problem(start, goal, T=T, eps=1.0, K=5, obstacles=[sphere]))
    dist = _norms(traj.position(TIMES)[:, 0] - np.array([5.0, 0.0]))
    assert err.kind == "obstacle" and err.vehicle == 0 and err.obstacle == 0
    assert err.violation == pytest.approx(2.0 - dist.min(), abs=1e-6)
    assert err.time == pytest.approx(TIMES[dist.argmin()], abs=1e-3)
    assert "of obstacle 0" in str(err) and "inside it" in str(err)


@pytest.mark.parametrize(
    "kind, limit, derivative", [("speed", "v_max", "velocity"), ("accel", "a_max", "acceleration")]
)
def test_a_limit_broken_is_measured(kind, limit, derivative):
    start, goal = np.array([[0.0, 0.0], [0.0, 20.0]]), np.array([[10.0, 0.0], [20.0, 20.0]])
    free = Trajectory(
        frpqp.Problem(start, goal, T=T, eps=1.0, K=5), Variables(frpqp.Problem(start, goal, T=T, eps=1.0, K=5)).c_part
    )
    peak = _norms(getattr(free, derivative)(TIMES))
    bound = 0.8 * float(peak.max())
    err, traj = _closest(frpqp.Problem(start, goal, T=T, eps=1.0, K=5, **{limit: bound}))
    value = _norms(getattr(traj, derivative)(TIMES))
    assert err.kind == kind and err.vehicle == int(np.unravel_index(value.argmax(), value.shape)[1]) == 1
    assert err.violation == pytest.approx(value.max() - bound, rel=1e-6)
    assert f"> {limit}" in str(err)


def test_a_region_cut_by_the_path_is_named():
    # Vehicle 1 flies from (0, 20) to (0, 28), pushed in mid-flight beyond its box's y = 29.
    start, goal = np.array([[0.0, 0.0], [0.0, 20.0]]), np.array([[10.0, 0.0], [0.0, 28.0]])
    region = frpqp.Region(1, lower=[-1.0, 19.0], upper=[1.0, 29.0])
    problem = frpqp.Problem(start, goal, T=T, eps=1.0, K=5, regions=[region])
    var = Variables(problem)
    bulge = np.zeros(var.shape)
    bulge[1, 1, 0] = 5.0 / var.z_scale * problem.eps  # push vehicle 1 beyond y = 29 in mid-flight
    traj = Trajectory(problem, var.coef(bulge))
    y = traj.position(TIMES)[:, 1, 1]
    x = traj.position(TIMES)[:, 1, 0]
    excess = np.maximum(y - 29.0, np.maximum(19.0 - y, np.maximum(x - 1.0, -1.0 - x)))
    assert excess.max() > 0, "the test's iterate must leave the box"
    err = diagnose(problem, var, (var.cost(bulge), bulge), 3)
    assert err.kind == "region" and err.vehicle == 1
    assert err.violation == pytest.approx(excess.max(), rel=1e-6)
    assert err.time == pytest.approx(TIMES[excess.argmax()], abs=1e-3)


def test_an_iterate_that_breaks_nothing_is_out_of_iterations():
    start, goal = np.array([[0.0, 0.0], [0.0, 20.0]]), np.array([[10.0, 0.0], [10.0, 20.0]])
    err, _ = _closest(frpqp.Problem(start, goal, T=T, eps=1.0, K=5))
    assert err.kind == "max_iter" and str(err).startswith("no certified solution within 7 iterations")
