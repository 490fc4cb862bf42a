"""Test helpers for io/export/plots: real solutions when the solver exists, else a stand-in.

The stand-in has the solver solution's read-only surface (problem, coefficients, cost,
certificate, evaluation at t) built from random input polynomials whose boundary
conditions define the problem, so every consistency check of the loaders holds.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

import frpqp
from frpqp.certificate import Certificate
from frpqp.problem import Configuration, Problem


def _polyval(c: np.ndarray, t: Any) -> np.ndarray:
    t = np.asarray(t, dtype=float)
    out = np.zeros(t.shape + c.shape[:2])
    for k in range(c.shape[2] - 1, -1, -1):
        out = out * t[..., None, None] + c[:, :, k]
    return out


@dataclass(frozen=True)
class StandInSolution:
    problem: Problem
    accel_coeffs: np.ndarray
    pos_coeffs: np.ndarray
    cost: float
    certificate: Certificate
    status: str = "certified"
    iterations: int = 3
    solve_time: float = 0.001
    history: list = field(default_factory=list)

    @property
    def T(self) -> float:
        return self.problem.T

    @property
    def n_vehicles(self) -> int:
        return self.problem.n_vehicles

    @property
    def dim(self) -> int:
        return self.problem.dim

    def position(self, t):
        return _polyval(self.pos_coeffs, t)

    def velocity(self, t):
        c = self.pos_coeffs
        return _polyval(c[:, :, 1:] * np.arange(1, c.shape[2]), t)

    def acceleration(self, t):
        return _polyval(self.accel_coeffs, t)


def standin_solution(n: int = 4, dim: int = 2, K: int = 4, T: float = 20.0, seed: int = 0) -> StandInSolution:
    rng = np.random.default_rng(seed)
    # Vehicles on a wide grid, moving a few metres: far apart, so eps = 1 holds at the ends.
    p0 = 20.0 * np.stack(np.unravel_index(np.arange(n), (n,) * dim), axis=1)[:, ::-1].astype(float)
    p0 += rng.normal(size=(n, dim))
    a = rng.normal(size=(n, dim, K + 1)) * 0.1 / T ** np.arange(K + 1)
    k = np.arange(K + 1)
    pos = np.zeros((n, dim, K + 3))
    pos[:, :, 0] = p0
    pos[:, :, 2:] = a / ((k + 1) * (k + 2))
    vel = pos[:, :, 1:] * np.arange(1, K + 3)
    final = Configuration(_polyval(pos, T), _polyval(vel, T), _polyval(a, T))
    initial = Configuration(p0, None, a[:, :, 0])
    problem = Problem(initial, final, T=T, eps=1.0, K=K, v_max=5.0, a_max=2.0, samples=20)
    ts = np.linspace(0, T, 2001)
    p = _polyval(pos, ts)
    iu, ju = np.triu_indices(n, 1)
    dist = np.linalg.norm(p[:, iu] - p[:, ju], axis=-1)
    if n > 1:
        m, q = np.unravel_index(np.argmin(dist), dist.shape)
        sep, pair, t_sep = float(dist[m, q]), (int(iu[q]), int(ju[q])), float(ts[m])
    else:
        sep, pair, t_sep = np.inf, (-1, -1), 0.0
    speed = np.linalg.norm(_polyval(vel, ts), axis=-1)
    acc = np.linalg.norm(_polyval(a, ts), axis=-1)
    ms, vs = np.unravel_index(np.argmax(speed), speed.shape)
    ma, va = np.unravel_index(np.argmax(acc), acc.shape)
    cert = Certificate(
        min_separation=sep, pair=pair, time=t_sep,
        max_speed=float(speed.max()), speed_vehicle=int(vs), speed_time=float(ts[ms]),
        max_accel=float(acc.max()), accel_vehicle=int(va), accel_time=float(ts[ma]),
        region_violation=-np.inf, region_vehicle=-1, region_time=0.0, boundary_error=0.0,
        eps=problem.eps, v_max=problem.v_max, a_max=problem.a_max, holds=True,
    )
    cost = float(np.mean(np.sum(acc**2, axis=-1)))
    history = [{"cost": cost, "violation": 0.0, "rows": 12}]
    return StandInSolution(problem, a, pos, cost, cert, history=history)


def have_solver() -> bool:
    return hasattr(frpqp, "solve")


def paper_solution(start: str = "line", goal: str = "diamond", **overrides: Any):
    """The paper's reconfiguration solved by frpqp, or a stand-in of the same shape."""
    if have_solver():
        return frpqp.solve_problem(frpqp.paper.problem(start, goal, **overrides))
    return standin_solution(n=4, dim=2, K=overrides.get("K", 4), T=30.0)
