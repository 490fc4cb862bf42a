"""Synthetic reconfigurations for the hybrid-layer tests (no solver needed)."""

from types import SimpleNamespace

import numpy as np

from frpqp.poly import derivative


def quintic(p0, p1, T):
    """Rest-to-rest p(t) = p0 + (p1 - p0) s(t / T), s the quintic smoothstep, as a solution-like record.

    Padded to K = 4 (7 position coefficients); no certificate, so the controller computes its extrema.
    """
    p0 = np.asarray(p0, dtype=float)
    d = np.asarray(p1, dtype=float) - p0
    pos = np.zeros(p0.shape + (7,))
    pos[..., 0] = p0
    pos[..., 3] = 10 * d / T**3
    pos[..., 4] = -15 * d / T**4
    pos[..., 5] = 6 * d / T**5
    acc = derivative(derivative(pos))[..., :5]
    return SimpleNamespace(T=float(T), pos_coeffs=pos, accel_coeffs=acc, certificate=None)


#: Exact extrema of the smoothstep: max |s'| = 15/8, max |s''| = 10 / sqrt(3).
SPEED, ACCEL = 15 / 8, 10 / np.sqrt(3)
