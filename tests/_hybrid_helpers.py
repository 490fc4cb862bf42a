"""Synthetic reconfigurations for the hybrid-layer tests (no solver needed)."""

import numpy as np

from frpqp.basis import from_paper
from frpqp.poly import derivative
from frpqp.problem import Problem
from frpqp.trajectory import Trajectory


def quintic(p0, p1, T):
    """Rest-to-rest p(t) = p0 + (p1 - p0) s(t / T), s the quintic smoothstep, as a trajectory.

    K = 4 (7 position coefficients); no certificate, so the controller computes its extrema.
    """
    p0 = np.asarray(p0, dtype=float)
    d = np.asarray(p1, dtype=float) - p0
    pos = np.zeros(p0.shape + (7,))
    pos[..., 0] = p0
    pos[..., 3] = 10 * d / T**3
    pos[..., 4] = -15 * d / T**4
    pos[..., 5] = 6 * d / T**5
    acc = derivative(derivative(pos))[..., :5]
    problem = Problem(p0, p0 + d, T=T, eps=1e-3, K=4)
    return Trajectory(problem, from_paper(acc, float(T)))


#: Exact extrema of the smoothstep: max |s'| = 15/8, max |s''| = 10 / sqrt(3).
SPEED, ACCEL = 15 / 8, 10 / np.sqrt(3)
