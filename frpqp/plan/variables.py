"""The free coefficients of one solve and what they give: coefficients, cost, geometry, first points.

With the boundary conditions eliminated (:mod:`frpqp.basis`), every admissible input is
``c = c_part + z Z^T``: the variables of every QP are the free coefficients ``z``
(N, D, K-3), and the cost is ``sum W ||z||^2`` plus a constant, so ``z = 0`` is the
unconstrained optimum.
"""

from __future__ import annotations

from functools import cached_property
from typing import Any

import numpy as np

from ..arrays import Array
from ..basis import basis
from ..problem import Problem
from .geometry import lateral

__all__ = ["Variables"]


_PERTURB = 0.25  # the perturbed start passes every vehicle eps/4 to its right


class Variables:
    """The free coefficients of one sequential-convexification solve, and the constants they need.

    Parameters
    ----------
    problem : Problem
        The problem solved.
    """

    def __init__(self, problem: Problem) -> None:
        self.problem = problem
        self.basis = b = basis(problem.K, problem.T)
        N, D, nz = problem.n_vehicles, problem.dim, b.n_free
        init, fin = problem.initial, problem.final
        r = b.boundary_data(init.p, init.v, init.a, fin.p, fin.v, fin.a)  # (N, D, 4)
        self.c_part = r @ b.particular.T  # (N, D, K+1)
        self.cost_const = float(np.vdot(problem.W, (self.c_part**2) @ b.energy_diag))
        self._w = np.ascontiguousarray(problem.W[:, :, None])  # (N, D, 1): weights of the free coefficients
        self.n_z = N * D * nz
        self.col = np.arange(self.n_z).reshape(N, D, nz)
        self.length_scale = 1.0 + max(float(np.abs(init.p).max()), float(np.abs(fin.p).max()))
        # Positions in the basis's position features: p(s) = X(s) @ (base_feat + psi_feat z).
        self.psi_feat = b.position_nullspace  # (K+3, nz)
        feat = np.einsum("jk,ndk->njd", b.position_coeffs, self.c_part)  # (N, K+3, D)
        feat[:, 0] += init.p + 0.5 * problem.T * init.v
        feat[:, 1] += 0.5 * problem.T * init.v
        self.base_feat = feat

    @cached_property
    def z_scale(self) -> float:
        """The size of a free coefficient that moves a position by eps: the QP's unit of z.

        ``eps / max |psi(s)|`` over the sample times, psi the position's coefficients of z.
        """
        m = self.problem.n_samples
        psi = self.basis.position_features((np.arange(m) + 1.0) / (m + 1.0)) @ self.psi_feat
        return float(self.problem.eps / max(float(np.abs(psi).max()), 1e-300))

    @cached_property
    def right(self) -> Array:
        """Deterministic unit vector to the right of each vehicle's chord (N, D): the tie break."""
        return lateral(self.problem.final.p - self.problem.initial.p)

    # ---- iterate geometry --------------------------------------------------------------
    def base_velocity(self, veh: Array, phi_v: Array) -> Array:
        """Velocity of the particular solution at the rows: (R, D).

        Parameters
        ----------
        veh : ndarray of int, shape (R,)
            Each row's vehicle.
        phi_v : ndarray, shape (R, K+1)
            The velocity basis at the rows' times.
        """
        return self.problem.initial.v[veh] + np.einsum("rk,rdk->rd", phi_v, self.c_part[veh])

    def base_accel(self, veh: Array, phi_a: Array) -> Array:
        """Acceleration of the particular solution at the rows: (R, D).

        Parameters
        ----------
        veh : ndarray of int, shape (R,)
            Each row's vehicle.
        phi_a : ndarray, shape (R, K+1)
            The acceleration basis at the rows' times.
        """
        return np.einsum("rk,rdk->rd", phi_a, self.c_part[veh])

    def tie_direction(self, I: Array, J: Array) -> Array:
        """Deterministic normal where p_i = p_j exactly: their right-hand directions' difference.

        Parameters
        ----------
        I, J : ndarray of int, shape (R,)
            The rows' two vehicles.
        """
        d = self.right[I] - self.right[J]
        norm = np.linalg.norm(d, axis=1, keepdims=True)
        e0 = np.zeros_like(d)
        e0[:, 0] = 1.0
        return np.where(norm > 1e-12, d / np.where(norm > 0, norm, 1.0), e0)

    def perturbed_start(
        self, fraction: float = _PERTURB, bend: Array | None = None, axis: Array | None = None
    ) -> Array:
        """The tie-breaking first linearisation point: the unconstrained optimum bent to each vehicle's right.

        Every vehicle passes ``fraction`` eps to the right of its chord at mid-time (a deterministic
        "roundabout"). Used where vehicles come within ``_START_MIN`` eps of each other at the
        unconstrained optimum. ``bend`` (N,): vehicles whose paths nearly cross an obstacle's center
        are bent ``fraction`` times the larger of eps and that obstacle's radius. With an ellipsoid the
        bend is scaled axis by axis, so that it is ``fraction`` eps in the separation norm.

        Parameters
        ----------
        fraction : float, default 0.25
            How far (in eps) each vehicle passes to its right.
        bend : ndarray, shape (N,), optional
            Per vehicle, the radius of the obstacle it is bent around: the bend is ``fraction`` times
            the larger of eps and it.
        axis : ndarray, shape (3,), optional
            In 3-D, the axis each vehicle's right turns about (:func:`~frpqp.plan.geometry.lateral`;
            default z, as :attr:`right`).
        """
        b = self.basis
        phi_p, _, _ = b.input_matrices(np.array([0.5]))
        psi = (phi_p @ b.nullspace)[0]
        pr = self.problem
        amp: Any = fraction * pr.eps
        if bend is not None:
            amp = fraction * np.maximum(pr.eps, bend)[:, None, None]
        right = self.right if axis is None else lateral(pr.final.p - pr.initial.p, axis)
        right = right if pr.ellipsoid is None else right * np.asarray(pr.ellipsoid)
        return amp * right[:, :, None] * (psi / (psi @ psi))[None, None, :]

    @property
    def shape(self) -> tuple[int, int, int]:
        """Shape (N, D, K-3) of the free coefficients z."""
        pr = self.problem
        return (pr.n_vehicles, pr.dim, self.basis.n_free)

    def series(self, z: Array) -> Array:
        """Legendre series in x (N, D, K+3) of the positions for free coefficients z.

        Parameters
        ----------
        z : ndarray, shape (N, D, nz)
            Free coefficients of the iterate.
        """
        init = self.problem.initial
        return self.basis.series(self.coef(z), init.p, init.v)[0]

    def coef(self, z: Array) -> Array:
        """Input coefficients (N, D, K+1) for free coefficients z.

        Parameters
        ----------
        z : ndarray, shape (N, D, nz)
            Free coefficients of the iterate.
        """
        return self.c_part + z @ self.basis.nullspace.T

    def project(self, coef: Array) -> Array:
        """Free coefficients z of the admissible input nearest to ``coef`` (N, D, K+1) in energy.

        ``coef(project(c))`` is c corrected to this problem's boundary conditions by the
        minimum-energy correction (the null space is energy-orthonormal, the particular
        solution energy-orthogonal to it): a warm start from another plan.

        Parameters
        ----------
        coef : ndarray, shape (N, D, K+1)
            Input coefficients (normalised time) of another plan.
        """
        return (np.asarray(coef, dtype=float) * self.basis.energy_diag) @ self.basis.nullspace

    def cost(self, z: Array) -> float:
        """J for free coefficients z.

        Parameters
        ----------
        z : ndarray, shape (N, D, nz)
            Free coefficients of the iterate.
        """
        return self.cost_const + float(np.vdot(z, self._w * z))
