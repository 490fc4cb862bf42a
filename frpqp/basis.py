"""Polynomial basis: normalised time and shifted-Legendre input coefficients.

Internally time is normalised, ``s = t / T`` in [0, 1], written ``x = 2 s - 1`` in
[-1, 1] for the Legendre routines. The input of each (vehicle, axis) is

    a(s) = sum_{n=0..K} c_n P_n(2 s - 1)

with P_n the Legendre polynomials. The energy ``(1/T) int_0^T a(t)^2 dt`` equals
``sum_n c_n^2 / (2 n + 1)``: the Hessian is diagonal, its condition number 2K+1
(the monomial basis gives a Hilbert matrix, ~5e5 at K = 4).

The four boundary conditions per (vehicle, axis), a(0), a(T), v(T) and p(T), are
linear in c and the same for every block. They are eliminated once: every
admissible input is ``c = G r + Z z`` with ``r`` the 4 boundary data, ``G r`` the
minimum-energy particular solution and ``Z`` an energy-orthonormal basis of the
K-3 free directions (``Z^T H Z = I``, ``(G r)^T H Z = 0``). The energy of a block
is then ``r^T G^T H G r + ||z||^2``.

Positions and velocities are Legendre series in x too, of degree K+2 and K+1,
obtained by exact integration (:func:`numpy.polynomial.legendre.legint`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property, lru_cache

import numpy as np
from numpy.polynomial import legendre as L

from .arrays import Array
from .poly import legendre_to_monomial, legendre_x_to_monomial

__all__ = ["Basis", "basis", "to_paper", "from_paper"]


_MONO_MAX_K = 12  # position features are monomials in x up to this K (see Basis.position_features)
_SHARED_TIMES = 1024  # time sets up to this size (grids, sample sets) share their K-only matrices across T


@dataclass(frozen=True)
class Basis:
    """Precomputed matrices for input order K and duration T.

    Parameters
    ----------
    K : int
        Order of the input polynomial (>= 4).
    T : float
        Duration in seconds.
    """

    K: int
    T: float
    _memo: dict[bytes, tuple[Array, Array, Array]] = field(default_factory=dict, compare=False, repr=False)
    _grids: dict[int, tuple[Array, Array, Array, Array]] = field(default_factory=dict, compare=False, repr=False)

    @property
    def n_free(self) -> int:
        """Free coefficients per (vehicle, axis) once the 4 boundary conditions hold, K-3."""
        return self.K - 3

    @cached_property
    def energy_diag(self) -> Array:
        """Diagonal of the energy Hessian H in c, shape (K+1,): 1 / (2 n + 1)."""
        return _energy_diag(self.K)

    @cached_property
    def boundary_matrix(self) -> Array:
        """E, shape (4, K+1): rows a(0), a(T), v(T) - v(0) over T, and p(T) - p(0) - v(0) T over T^2."""
        return _boundary_matrix(self.K)

    @property
    def _elimination(self) -> tuple[Array, Array]:
        return _elimination(self.K)

    @property
    def particular(self) -> Array:
        """G, shape (K+1, 4): minimum-energy input coefficients for boundary data r."""
        return self._elimination[0]

    @property
    def nullspace(self) -> Array:
        """Z, shape (K+1, K-3): energy-orthonormal free directions of the input."""
        return self._elimination[1]

    def boundary_data(self, p0: Array, v0: Array, a0: Array, pT: Array, vT: Array, aT: Array) -> Array:
        """Right-hand sides r, shape (..., 4), of ``E c = r`` for boundary states of shape (...).

        Parameters
        ----------
        p0, v0, a0 : ndarray, shape (...)
            Position, velocity and acceleration at t = 0.
        pT, vT, aT : ndarray, shape (...)
            Position, velocity and acceleration at t = T.
        """
        T = self.T
        r = np.empty(np.shape(a0) + (4,))
        r[..., 0], r[..., 1], r[..., 2], r[..., 3] = a0, aT, (vT - v0) / T, (pT - p0 - v0 * T) / T**2
        return r

    # ---- evaluation matrices at normalised times s ------------------------------------------
    @property
    def _int2(self) -> Array:
        return _integral(self.K, 2)

    def input_matrices(self, s: Array) -> tuple[Array, Array, Array]:
        """Matrices mapping c to p, v, a at normalised times s.

        Parameters
        ----------
        s : ndarray, shape (M,)
            Normalised times in [0, 1].

        Returns
        -------
        Phi_p, Phi_v, Phi_a : ndarray, shape (M, K+1)
            ``p(s) = p0 + v0 T s + Phi_p c``, ``v(s) = v0 + Phi_v c``, ``a(s) = Phi_a c``.
        """
        s = np.asarray(s, dtype=float)
        key = s.tobytes()
        hit = self._memo.get(key)
        if hit is not None:  # grids and sample sets recur across iterations and solves
            return hit
        if s.size <= _SHARED_TIMES:
            phi_a, v, p = _unscaled_inputs(self.K, key, s.shape)
        else:
            phi_a, v, p = _unscaled(self.K, s)
        out = (self.T**2 * p, self.T * v, phi_a)
        for m in out:
            m.setflags(write=False)
        if len(self._memo) >= 64:
            self._memo.pop(next(iter(self._memo)))
        self._memo[key] = out
        return out

    def grid(self, n: int) -> tuple[Array, Array, Array, Array]:
        """Uniform grid of n normalised times (ends included) and Psi_p, Psi_v, Psi_a there.

        Psi = Phi @ Z maps the free coefficients to p, v, a on the grid; cached per n, read-only.

        Parameters
        ----------
        n : int
            Number of grid times, the ends included.
        """
        hit = self._grids.get(n)
        if hit is None:
            s = np.linspace(0.0, 1.0, n)
            phi_p, phi_v, phi_a = self.input_matrices(s)
            hit = (s, phi_p @ self.nullspace, phi_v @ self.nullspace, phi_a @ self.nullspace)
            for m in hit:
                m.setflags(write=False)
            self._grids[n] = hit
        return hit

    def position_matrix(self, s: Array) -> Array:
        """Phi_p alone (see :meth:`input_matrices`), shape (M, K+1): the hot path of moving rows.

        Parameters
        ----------
        s : ndarray, shape (M,)
            Normalised times t / T in [0, 1].
        """
        return self.position_features(s) @ self.position_coeffs

    def position_features(self, s: Array) -> Array:
        """Features X (M, K+3) of normalised times s: ``Phi_p = X @ position_coeffs``.

        Up to K = 12 they are the monomials x^j (one power table; the Legendre-to-monomial
        coefficients reach 1.1e4 at K = 12, and tests hold Phi_p to 1e-12 relative of the
        recurrence's there), beyond, the Legendre polynomials P_j(x). Either
        way x^0 = P_0 = 1 and x^1 = P_1 = x, so ``p0 + v0 T s`` is ``(p0 + v0 T / 2, v0 T / 2)``
        in the first two features.

        Parameters
        ----------
        s : ndarray, shape (M,)
            Normalised times t / T in [0, 1].
        """
        x = 2.0 * np.asarray(s, dtype=float) - 1.0
        if self.K <= _MONO_MAX_K:
            return x[:, None] ** np.arange(self.K + 3)
        return L.legvander(x, self.K + 2)

    @cached_property
    def position_nullspace(self) -> Array:
        """(K+3, K-3): ``position_coeffs @ nullspace``, the position features of the free coefficients; read-only."""
        out = self.position_coeffs @ self.nullspace
        out.setflags(write=False)
        return out

    @cached_property
    def position_coeffs(self) -> Array:
        """(K+3, K+1): Phi_p in the features of :meth:`position_features`."""
        scaled = self.T**2 * self._int2
        out = legendre_x_to_monomial(self.K + 3) @ scaled if self.K <= _MONO_MAX_K else scaled
        out.setflags(write=False)
        return out

    # ---- Legendre series (in x) of p, v, a ------------------------------------------------
    def series(self, c: Array, p0: Array, v0: Array) -> tuple[Array, Array, Array]:
        """Legendre series in x of position, velocity and acceleration.

        Parameters
        ----------
        c : ndarray, shape (..., K+1)
            Input coefficients.
        p0, v0 : ndarray, shape (...)
            Initial positions and velocities.

        Returns
        -------
        P, V, A : ndarray, shapes (..., K+3), (..., K+2), (..., K+1)
        """
        T = self.T
        A = np.asarray(c, dtype=float)
        V = T * (A @ _integral(self.K, 1).T)
        V[..., 0] += v0
        P = T**2 * (A @ _integral(self.K, 2).T)
        half = 0.5 * v0 * T  # v0 T s = (v0 T / 2) (P_0 + P_1) in x
        P[..., 0] += p0 + half
        P[..., 1] += half
        return P, V, A


# ---- what depends on K alone: computed once per K, shared by every duration T ----------------
def _energy_diag(K: int) -> Array:
    return 1.0 / (2.0 * np.arange(K + 1) + 1.0)


def _boundary_matrix(K: int) -> Array:
    n = np.arange(K + 1)
    e = np.zeros((4, K + 1))
    e[0] = (-1.0) ** n
    e[1] = 1.0
    e[2, 0] = 1.0
    e[3, 0] = 0.5
    e[3, 1] = -1.0 / 6.0
    return e


@lru_cache(maxsize=64)
def _elimination(K: int) -> tuple[Array, Array]:
    """(G, Z) of :class:`Basis` (particular solution, energy-orthonormal free directions), read-only."""
    h = _energy_diag(K)
    e = _boundary_matrix(K)
    hinv = 1.0 / h
    ehe = (e * hinv) @ e.T
    g = (hinv[:, None] * e.T) @ np.linalg.inv(ehe)
    # Energy-orthonormal null space: null(E H^-1/2) mapped back by H^-1/2.
    _, _, vt = np.linalg.svd(e * np.sqrt(hinv))
    y = vt[4:].T
    z = np.sqrt(hinv)[:, None] * y
    # A deterministic sign for each free direction (SVD signs are arbitrary).
    sign = np.sign(z[np.argmax(np.abs(z), axis=0), np.arange(z.shape[1])])
    out = (g, z * sign)
    for m in out:
        m.setflags(write=False)
    return out


@lru_cache(maxsize=64)
def _integral(K: int, m: int) -> Array:
    """Legendre coefficients (in x) of the m-th integral of each basis function, from s = 0; read-only."""
    out = L.legint(np.eye(K + 1), m=m, lbnd=-1, scl=0.5, axis=0)
    out.setflags(write=False)
    return out


def _unscaled(K: int, s: Array) -> tuple[Array, Array, Array]:
    """Phi_a, Phi_v / T and Phi_p / T^2 (see :meth:`Basis.input_matrices`) at normalised times s."""
    x = 2.0 * s - 1.0
    return L.legvander(x, K), L.legvander(x, K + 1) @ _integral(K, 1), L.legvander(x, K + 2) @ _integral(K, 2)


@lru_cache(maxsize=128)
def _unscaled_inputs(K: int, key: bytes, shape: tuple[int, ...]) -> tuple[Array, Array, Array]:
    """:func:`_unscaled` at the times s whose bytes are ``key``, shared by every T (grids, sample sets); read-only."""
    out = _unscaled(K, np.frombuffer(key).reshape(shape))
    for m in out:
        m.setflags(write=False)
    return out


@lru_cache(maxsize=128)
def basis(K: int, T: float) -> Basis:
    """The shared :class:`Basis` for (K, T): its matrices are computed once."""
    return Basis(K, T)


def to_paper(c: Array, p0: Array, v0: Array, T: float) -> tuple[Array, Array]:
    """Paper coefficients from internal ones.

    Parameters
    ----------
    c : ndarray, shape (..., K+1)
        Shifted-Legendre input coefficients in normalised time.
    p0, v0 : ndarray, shape (...)
        Initial positions and velocities.
    T : float
        Duration (s).

    Returns
    -------
    a_coeffs : ndarray, shape (..., K+1)
        ``a(t) = sum_k a_coeffs[..., k] t**k`` (t in seconds, ascending powers).
    p_coeffs : ndarray, shape (..., K+3)
        ``p(t) = sum_k p_coeffs[..., k] t**k``; ``p_(k+2) = a_k / ((k+1)(k+2))``.
    """
    c = np.asarray(c, dtype=float)
    K = c.shape[-1] - 1
    alpha = c @ legendre_to_monomial(K).T  # monomials in s
    k = np.arange(K + 1)
    a_coeffs = alpha / T**k
    p_coeffs = np.zeros(c.shape[:-1] + (K + 3,))
    p_coeffs[..., 0] = p0
    p_coeffs[..., 1] = v0
    p_coeffs[..., 2:] = a_coeffs / ((k + 1) * (k + 2))
    return a_coeffs, p_coeffs


def from_paper(a_coeffs: Array, T: float) -> Array:
    """Internal shifted-Legendre coefficients from the paper's a_k (inverse of :func:`to_paper`).

    Parameters
    ----------
    a_coeffs : ndarray, shape (..., K+1)
        ``a(t) = sum_k a_coeffs[..., k] t**k``.
    T : float
        Duration (s).

    Returns
    -------
    ndarray, shape (..., K+1)
    """
    a_coeffs = np.asarray(a_coeffs, dtype=float)
    K = a_coeffs.shape[-1] - 1
    alpha = a_coeffs * T ** np.arange(K + 1)
    return np.linalg.solve(legendre_to_monomial(K), alpha[..., None])[..., 0]
