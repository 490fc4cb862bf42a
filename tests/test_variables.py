"""frpqp/plan/variables.py: every z gives an admissible input, its cost, and the planner's first points.

The boundary conditions are checked on positions, velocities and accelerations evaluated by
frpqp.Trajectory, the cost against the energy integrated by Gauss-Legendre quadrature of those
accelerations, and the projection against random admissible inputs.
"""

from __future__ import annotations

import numpy as np
import pytest

import frpqp
from frpqp.plan.variables import Variables
from frpqp.trajectory import Trajectory


def _problem(dim=2, K=6, W=None):
    rng = np.random.default_rng(dim + K)
    n = 3
    init = frpqp.Configuration(rng.uniform(-5, 5, (n, dim)), rng.normal(size=(n, dim)), rng.normal(size=(n, dim)))
    fin = frpqp.Configuration(rng.uniform(10, 20, (n, dim)), rng.normal(size=(n, dim)), rng.normal(size=(n, dim)))
    return frpqp.Problem(init, fin, T=7.0, eps=0.5, K=K, W=W)


def _energy(problem, coef_a, coef_b=None):
    """sum_i W_i (1/T) int ||a_i - b_i||^2 dt by 40-point Gauss-Legendre quadrature."""
    x, w = np.polynomial.legendre.leggauss(40)
    t = 0.5 * problem.T * (x + 1)
    a = Trajectory(problem, coef_a).acceleration(t)
    if coef_b is not None:
        a = a - Trajectory(problem, coef_b).acceleration(t)
    return float(0.5 * np.einsum("m,mnd,nd->", w, a**2, problem.W))


@pytest.mark.parametrize("dim, K", [(2, 4), (2, 6), (3, 7)])
def test_every_z_keeps_the_boundary_conditions(dim, K):
    problem = _problem(dim, K)
    var = Variables(problem)
    z = np.random.default_rng(0).normal(size=var.shape)
    assert var.shape == (3, dim, K - 3) and var.n_z == z.size
    traj = Trajectory(problem, var.coef(z))
    for t, conf in ((0.0, problem.initial), (problem.T, problem.final)):
        assert np.allclose(traj.position(t), conf.p, atol=1e-9)
        assert np.allclose(traj.velocity(t), conf.v, atol=1e-9)
        assert np.allclose(traj.acceleration(t), conf.a, atol=1e-9)
    assert np.allclose(var.series(z), traj.series[0], atol=1e-12)


@pytest.mark.parametrize("W", [None, 2.5, [1.0, 2.0, 3.0]])
def test_cost_is_the_weighted_energy_and_z0_is_its_minimum(W):
    problem = _problem(3, 6, W=W)
    var = Variables(problem)
    rng = np.random.default_rng(1)
    assert var.cost(np.zeros(var.shape)) == pytest.approx(var.cost_const, rel=1e-14)
    for _ in range(3):
        z = rng.normal(size=var.shape)
        assert var.cost(z) == pytest.approx(_energy(problem, var.coef(z)), rel=1e-9)
        assert var.cost(z) > var.cost_const


def test_project_is_the_minimum_energy_correction():
    problem = _problem(2, 6)
    var = Variables(problem)
    rng = np.random.default_rng(2)
    z = rng.normal(size=var.shape)
    assert np.allclose(var.project(var.coef(z)), z, atol=1e-10)  # an admissible input is kept
    other = rng.normal(size=(3, 2, problem.K + 1))  # inadmissible: wrong boundary conditions
    best = var.coef(var.project(other))
    closest = _energy(problem, best, other)
    for _ in range(5):  # no admissible input is nearer in energy
        assert _energy(problem, var.coef(var.project(other) + 0.1 * rng.normal(size=var.shape)), other) > closest


def test_the_perturbed_start_passes_each_vehicle_to_its_right():
    start = np.array([[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]])
    goal = np.array([[10.0, 0.0], [0.0, 0.0], [0.0, -10.0]])
    problem = frpqp.Problem(start, goal, T=4.0, eps=2.0, K=5)
    var = Variables(problem)
    right = np.array([[0.0, -1.0], [0.0, 1.0], [-1.0, 0.0]])  # clockwise of each chord
    assert np.allclose(var.right, right)
    mid = problem.T / 2
    z0 = np.zeros(var.shape)
    for fraction in (0.25, 1.0):
        moved = Trajectory(problem, var.coef(var.perturbed_start(fraction))).position(mid)
        assert np.allclose(moved - Trajectory(problem, var.coef(z0)).position(mid), fraction * 2.0 * right)
    bend = np.array([0.0, 6.0, 0.0])  # vehicle 1 bent by the larger of eps and an obstacle's radius
    moved = Trajectory(problem, var.coef(var.perturbed_start(0.5, bend))).position(mid)
    assert np.allclose(
        moved - Trajectory(problem, var.coef(z0)).position(mid), 0.5 * np.array([2.0, 6.0, 2.0])[:, None] * right
    )


def test_right_in_3d_and_the_tie_direction():
    start = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 5.0], [5.0, 5.0, 5.0]])
    goal = np.array([[5.0, 0.0, 0.0], [0.0, 0.0, 10.0], [5.0, 5.0, 5.0]])  # along x, straight up, at rest
    var = Variables(frpqp.Problem(start, goal, T=4.0, eps=1.0, K=4))
    r = var.right
    assert np.allclose(r[0], [0.0, -1.0, 0.0])  # chord x cross z
    assert np.allclose(r[1], [0.0, 1.0, 0.0])  # vertical chord: x cross ... uses the x axis
    assert np.allclose(r[2], 0.0)  # no chord, no right
    tie = var.tie_direction(np.array([0, 0, 2]), np.array([1, 2, 2]))
    assert np.allclose(tie[0], [0.0, -1.0, 0.0]) and np.allclose(tie[1], [0.0, -1.0, 0.0])
    assert np.allclose(tie[2], [1.0, 0.0, 0.0])  # equal rights: the first axis
    assert np.allclose(np.linalg.norm(tie, axis=1), 1.0)


def test_z_scale_moves_a_position_by_eps():
    problem = _problem(2, 6)
    var = Variables(problem)
    m = problem.n_samples
    s = (np.arange(m) + 1.0) / (m + 1.0)
    z0 = np.zeros(var.shape)
    base = Trajectory(problem, var.coef(z0)).position(s * problem.T)
    largest = 0.0
    for k in range(var.basis.n_free):  # one free coefficient of one vehicle's axis at a time
        z = z0.copy()
        z[0, 0, k] = var.z_scale
        moved = Trajectory(problem, var.coef(z)).position(s * problem.T) - base
        largest = max(largest, float(np.abs(moved).max()))
    assert largest == pytest.approx(problem.eps, rel=1e-9)


def test_base_velocity_and_acceleration_are_those_of_z0():
    problem = _problem(3, 5)
    var = Variables(problem)
    s = np.array([0.1, 0.5, 0.9, 0.3])
    veh = np.array([0, 2, 1, 0])
    _, phi_v, phi_a = var.basis.input_matrices(s)
    traj = Trajectory(problem, var.coef(np.zeros(var.shape)))
    t = s * problem.T
    assert np.allclose(var.base_velocity(veh, phi_v), traj.velocity(t)[np.arange(4), veh], atol=1e-9)
    assert np.allclose(var.base_accel(veh, phi_a), traj.acceleration(t)[np.arange(4), veh], atol=1e-9)
