"""The polynomial toolkit: bases, evaluation and derivatives, Bernstein bounds, real roots, extrema.

Everything in frpqp that evaluates, differentiates, bounds or roots a polynomial
calls this module; nothing here knows about vehicles or problems.

Conventions: coefficient arrays are ascending (``c[..., k]`` multiplies ``x**k``,
numpy.polynomial's order), with leading axes for batches and vector values. The
variable is the physical time t where a function says so, else x in [-1, 1], the
normalised time of the certificate (x = 2 t / T - 1), where monomials are
well-scaled. Legendre series (``numpy.polynomial.legendre``) are in x.

Longer than 500 lines: one toolkit every layer shares (bases, evaluation, bounds, two root finders, extrema).
"""

from __future__ import annotations

from functools import lru_cache
from math import comb
from typing import Any

import numpy as np
from numpy.polynomial import legendre as L
from numpy.typing import ArrayLike

from .arrays import Array
from .errors import InputError

__all__ = [
    "legendre_to_monomial",
    "legendre_x_to_monomial",
    "affine_composition",
    "legendre_affine",
    "legendre_rows",
    "bernstein_on_parts",
    "horner",
    "polyval",
    "derivative",
    "to_monomial",
    "squared_norm",
    "stacked_squares",
    "real_roots",
    "sign_changes",
    "eigen_roots",
    "extrema",
    "bounds",
    "poly_norm_max",
    "poly_norm_min",
    "PARTS",
]


PARTS = 16
"""Equal parts of [-1, 1] on which :func:`bounds` takes Bernstein coefficients."""


# --------------------------------------------------------------------------- changes of basis


def legendre_to_monomial(n: int) -> Array:
    """Matrix M, shape (n+1, n+1), with monomial coefficients in s of the shifted Legendre basis.

    ``P_k(2 s - 1) = sum_j M[j, k] s**j`` (exact integers, stored as floats).

    Parameters
    ----------
    n : int
        The highest degree.
    """
    m = np.zeros((n + 1, n + 1))
    for k in range(n + 1):
        for j in range(k + 1):
            m[j, k] = (-1) ** (k + j) * comb(k, j) * comb(k + j, j)
    return m


@lru_cache(maxsize=64)
def _binomials(n: int) -> Array:
    """Pascal's triangle (n, n): ``C(k, j)`` at [k, j] for j <= k, else 0 (exact up to n = 57); read-only."""
    out = np.zeros((n, n))
    for k in range(n):
        out[k, : k + 1] = [comb(k, j) for j in range(k + 1)]
    out.setflags(write=False)
    return out


@lru_cache(maxsize=64)
def legendre_x_to_monomial(n: int) -> Array:
    """Matrix (n, n) from Legendre to monomial coefficients in x (column k = P_k); read-only.

    The values of :func:`numpy.polynomial.legendre.leg2poly` of each unit series, bit for bit
    (its Clenshaw recurrence, run for every column at once: column k takes part from step i = k
    down), without its n Python-level series operations per column.
    """
    m = np.zeros((n, n))
    m[0, 0] = 1.0
    if n > 1:
        m[1, 1] = 1.0
    if n < 3:
        m.setflags(write=False)
        return m
    c0 = np.zeros((n, n))  # column k: leg2poly's c0 and c1 for the unit series e_k
    c1 = np.zeros((n, n))
    c1[0] = 1.0
    for i in range(n - 1, 1, -1):
        k = slice(i, n)  # the columns whose recurrence has reached step i
        tmp = c0[:, k].copy()
        c0[:, k] = 0.0 - (c1[:, k] * (i - 1)) / i
        shifted = np.zeros_like(tmp)
        shifted[1:] = c1[:-1, k]
        c1[:, k] = tmp + (shifted * (2 * i - 1)) / i
    shifted = np.zeros_like(c1)
    shifted[1:] = c1[:-1]
    m[:, 2:] = (c0 + shifted)[:, 2:]
    m.setflags(write=False)
    return m


def affine_composition(n: int, a: float, b: float) -> Array:
    """M (n, n) with ``f(a t + b) = sum_j (c @ M)[j] t**j`` for the ascending coefficients c of f.

    ``M[k, j] = C(k, j) a**j b**(k - j)``: the binomial expansion of (a t + b)**k.

    Parameters
    ----------
    n : int
        Number of coefficients.
    a, b : float
        The affine map ``t -> a t + b``.
    """
    return _affine_stack(n, np.array([a], dtype=float), np.array([b], dtype=float))[0]


def _affine_stack(n: int, a: Array, b: Array) -> Array:
    """:func:`affine_composition` for each of the maps ``t -> a[w] t + b[w]``: shape (W, n, n)."""
    j = np.arange(n)
    pa, pb = a[:, None] ** j, b[:, None] ** j  # (W, n) each
    lower = np.tril(np.ones((n, n), dtype=bool))
    diff = np.where(lower, j[:, None] - j, 0)  # k - j where j <= k
    return np.where(lower, _binomials(n) * pa[:, None, :] * pb[:, diff], 0.0)


def legendre_rows(x: Any, n: int) -> list[Any]:
    """P_0 .. P_{n-1} at x (a float or an array), by numpy's ``legvander`` recurrence in the same operations.

    The same floats as ``legvander(x, n - 1)``'s columns; a float gives Python floats (no array
    per term: a single time's row costs a few microseconds).

    Parameters
    ----------
    x : float or ndarray
        Where (in [-1, 1]).
    n : int
        How many polynomials (>= 1).
    """
    rows = [np.ones_like(x) if isinstance(x, np.ndarray) else 1.0, x]
    for i in range(2, n):
        rows.append((rows[i - 1] * x * (2 * i - 1) - rows[i - 2] * (i - 1)) / i)
    return rows[:n]


def legendre_affine(series: Array, a: float, b: float) -> Array:
    """Legendre series (..., n) in x of ``f(a x + b)``, f a Legendre series (..., n) in x.

    The composition is exact for polynomials (the degree stays n - 1): the values at the n
    Gauss-Legendre nodes are projected back by that quadrature, which integrates the products of
    degree 2n - 2 exactly, so the result is the same polynomial up to rounding, without the
    monomial form's loss of accuracy. A time shift of a series in x = 2 t / T - 1 to the interval
    [t0, T] (its own x' = 2 (t - t0) / (T - t0) - 1) is ``a = (T - t0) / T``, ``b = t0 / T``.

    Parameters
    ----------
    series : ndarray, shape (..., n)
        Legendre coefficients of f in x.
    a, b : float
        The affine map ``x -> a x + b``.
    """
    c = np.asarray(series, dtype=float)
    n = c.shape[-1]
    nodes, proj = _gauss_projection(n)
    x = a * nodes + b
    rows = np.array(legendre_rows(x, n))  # rows[k] = P_k at the mapped nodes (legvander's transpose)
    values = rows.T @ np.ascontiguousarray(c.reshape(-1, n).T)  # (n, batch)
    out = (proj @ values).reshape((n,) + c.shape[:-1])
    return out.transpose((*range(1, out.ndim), 0))


@lru_cache(maxsize=32)
def _gauss_projection(n: int) -> tuple[Array, Array]:
    """The n Gauss-Legendre nodes and the matrix (n, n) from values there to Legendre coefficients; read-only."""
    nodes, weights = L.leggauss(n)
    proj = (L.legvander(nodes, n - 1) * weights[:, None]).T * ((2.0 * np.arange(n) + 1.0) / 2.0)[:, None]
    nodes.setflags(write=False)
    proj.setflags(write=False)
    return nodes, proj


@lru_cache(maxsize=64)
def bernstein_on_parts(n: int, parts: int) -> Array:
    """(parts, n, n): monomials in x (a column) to Bernstein coefficients on each part of [-1, 1].

    The parts are ``parts`` equal ones; read-only. On a part a polynomial lies between its
    least and greatest Bernstein coefficient, and the first and last are its values at the
    part's ends.
    """
    binom = _binomials(n)
    to_bernstein = binom / binom[n - 1]  # monomials in u on [0, 1]: b_j = sum_{k <= j} C(j, k) / C(n-1, k) m_k
    h = 2.0 / parts
    # x = -1 + w h + h u: monomials in x to monomials in u, then to Bernstein.
    shift = _affine_stack(n, np.full(parts, h), -1.0 + np.arange(parts) * h)
    out = to_bernstein @ np.swapaxes(shift, 1, 2)
    out.setflags(write=False)
    return out


def to_monomial(series: Array) -> Array:
    """Legendre series (..., n) in x to monomial coefficients in x (..., n).

    Parameters
    ----------
    series : ndarray, shape (..., n)
        Legendre coefficients in x.
    """
    return series @ legendre_x_to_monomial(series.shape[-1]).T


# --------------------------------------------------------------------------- evaluation


def horner(c: Array, x: ArrayLike) -> Array:
    """``sum_k c[..., k] x**k`` by Horner's rule, ``x`` broadcasting against ``c[..., 0]``.

    The one polynomial evaluator of frpqp (:func:`polyval` and every batched evaluation
    call it). The arithmetic is done in the dtype of ``c`` and ``x`` (float32 in, float32
    out: the Crazyflie firmware's precision).

    Parameters
    ----------
    c : ndarray, shape (..., n)
        Ascending coefficients.
    x : array_like
        Where to evaluate.
    """
    xs = np.asarray(x)
    cols = c.transpose((c.ndim - 1, *range(c.ndim - 1)))  # (n, ...): the coefficients, one per degree
    out = np.empty(np.broadcast(cols[-1], xs).shape, dtype=c.dtype)
    out[...] = cols[-1]
    for ck in cols[-2::-1]:
        out *= xs
        out += ck
    return out


def polyval(coeffs: Array, t: ArrayLike) -> Array:
    """Evaluate ascending-power polynomials at a time or at an array of times.

    Parameters
    ----------
    coeffs : ndarray, shape (..., n)
        ``f(t) = sum_k coeffs[..., k] t**k``.
    t : float or ndarray, shape (M,)
        Times.

    Returns
    -------
    ndarray, shape (...) for scalar t, (M, ...) for M times
    """
    c = np.asarray(coeffs, dtype=float)
    t_arr = np.asarray(t, dtype=float)
    if t_arr.ndim == 0:
        return horner(c, float(t_arr))
    return horner(c[None], t_arr.reshape(t_arr.shape + (1,) * (c.ndim - 1)))


def derivative(coeffs: Array) -> Array:
    """Ascending coefficients (..., n) of the derivative, shape (..., n - 1) (a constant gives zero, (..., 1)).

    Parameters
    ----------
    coeffs : ndarray, shape (..., n)
        Ascending coefficients.
    """
    n = coeffs.shape[-1]
    if n == 1:
        return np.zeros_like(coeffs)
    return coeffs[..., 1:] * _ramp(n, 1)


# --------------------------------------------------------------------------- squared norms


@lru_cache(maxsize=64)
def _product_scatter(n: int) -> Array:
    """0/1 matrix (n*n, 2n-1) summing the products c_i c_k of two degree n-1 polynomials into degree i+k."""
    i, k = np.divmod(np.arange(n * n), n)
    out = np.zeros((n * n, 2 * n - 1))
    out[np.arange(n * n), i + k] = 1.0
    out.setflags(write=False)
    return out


def squared_norm(c: Array) -> Array:
    """Monomial coefficients of ``sum_d c[:, d](x)^2``; c shape (B, D, n) gives (B, 2n-1).

    Parameters
    ----------
    c : ndarray, shape (B, D, n)
        Ascending coefficients of B vector polynomials.
    """
    b, _, n = c.shape
    return np.einsum("bdi,bdk->bik", c, c).reshape(b, n * n) @ _product_scatter(n)


def stacked_squares(vectors: list[Array]) -> Array:
    """:func:`squared_norm` of several batches (B_k, D, n_k) in one pass, stacked: (sum B_k, 2 max n_k - 1).

    The shorter ones are padded with zero coefficients, which leaves their top ones zero.

    Parameters
    ----------
    vectors : list of ndarray, shapes (B_k, D, n_k)
        The batches.
    """
    n = max(v.shape[2] for v in vectors)
    stacked = np.zeros((sum(v.shape[0] for v in vectors), vectors[0].shape[1], n))
    r0 = 0
    for v in vectors:
        stacked[r0 : r0 + v.shape[0], :, : v.shape[2]] = v
        r0 += v.shape[0]
    return squared_norm(stacked)


# --------------------------------------------------------------------------- roots and extrema


_ISOLATE_MIN = 32  # rows from which real_roots isolates sign changes first (below, the eigenvalues are faster)
_ISOLATE_SURE = 1e-11  # a Bernstein coefficient within this of its rounding scale has no sure sign
_END_ORDER = 3  # roots of g at -1 and 1 of up to this order are set aside (see sign_changes)
_NEWTON_STEPS = 12  # safeguarded Newton steps at most; a root not settled by then goes to the eigenvalues


def real_roots(g: Array, isolate: bool | None = None) -> Array:
    """Real roots in [-1, 1] of polynomials g (B, m), ascending; NaN-padded (B, m-1).

    For batches of :data:`_ISOLATE_MIN` rows or more, the sign changes are isolated first
    (:func:`sign_changes`: Bernstein coefficients, safeguarded Newton steps, a few numpy operations
    for the whole batch); the rows it cannot settle, and smaller batches, take the companion
    matrices' eigenvalues (:func:`eigen_roots`, one LAPACK call per row, as every row did
    before). Roots of even multiplicity and roots at -1 and 1 of a settled row are not returned:
    they are no interior extrema (the end points are candidates of :func:`extrema` anyway).

    Parameters
    ----------
    g : ndarray, shape (B, m)
        Ascending coefficients in x.
    isolate : bool, optional
        Isolate first (default: for batches of :data:`_ISOLATE_MIN` rows or more).
    """
    b, m = g.shape
    if isolate is None:
        isolate = b >= _ISOLATE_MIN
    if not isolate or m < 3:
        return eigen_roots(g)
    out, unsettled = sign_changes(g)
    if unsettled.any():
        rows = np.flatnonzero(unsettled)
        out[rows] = eigen_roots(g[rows])
    return out


def sign_changes(g: Array) -> tuple[Array, Array]:
    """The points in [-1, 1] where polynomials g (B, m) change sign, and the rows this could not settle.

    On each of the :data:`PARTS` equal parts the Bernstein coefficients of a row are computed
    with a bound on their rounding error. When every coefficient's sign is sure (it exceeds the
    bound), the number of sign changes of the coefficients bounds the number of roots in the part
    and has their parity (Descartes' rule for the Bernstein basis): none, no root; one, exactly one
    simple root, bracketed by the part's ends, which safeguarded Newton steps (bisection when a
    step leaves the bracket) find to rounding. A row with a coefficient of unsure sign, a part with
    two or more sign changes or a root that does not settle is unsettled (its output row NaN).
    Roots of even multiplicity are not sign changes and are not returned: they are not extrema.

    Parameters
    ----------
    g : ndarray, shape (B, m)
        Ascending coefficients in x.

    Returns
    -------
    roots : ndarray, shape (B, m-1)
        NaN-padded, in increasing order.
    unsettled : ndarray of bool, shape (B,)
    """
    b, m = g.shape
    parts = PARTS
    M, M_abs = _bernstein_pieces(m), _abs_bernstein_pieces(m)
    coef = (g @ M).reshape(b, parts, m)
    scale = (np.abs(g) @ M_abs).reshape(b, parts, m)  # the coefficients' rounding scale
    sure = np.abs(coef) > _ISOLATE_SURE * scale.max(axis=(1, 2), keepdims=True) + 1e-300
    # g may vanish at -1 and 1, to several orders: the derivative of a squared distance does where the
    # vehicles start and end at rest (twice: v = a = 0). A root at an end is no interior extremum, and
    # with g = (x + 1)^k h the part's coefficients from the k-th on have the signs of h's: the unsure
    # leading ones (at most _END_ORDER) take the sign of the first sure one, and the trailing ones of the
    # last part likewise, so that the changes count the roots inside.
    for end, first in ((0, True), (-1, False)):
        s_part, c_part = sure[:, end, :], coef[:, end, :]
        if not first:
            s_part, c_part = s_part[:, ::-1], c_part[:, ::-1]
        j = np.argmax(s_part, axis=1)  # the first sure coefficient from the end
        lead = (np.arange(m)[None, :] < j[:, None]) & (j <= _END_ORDER)[:, None]
        c_part[...] = np.where(lead, c_part[np.arange(b), j][:, None], c_part)
        s_part |= lead
    positive = coef > 0
    changes = (positive[:, :, 1:] != positive[:, :, :-1]).sum(axis=2)  # (B, parts)
    unsettled = ~sure.all(axis=(1, 2)) | (changes > 1).any(axis=1) | (changes.sum(axis=1) > m - 1)
    out = np.full((b, m - 1), np.nan)
    row, part = np.nonzero((changes == 1) & ~unsettled[:, None])
    if row.size:
        h = 2.0 / parts
        lo, hi = -1.0 + part * h, -1.0 + (part + 1) * h
        g_lo, g_hi = coef[row, part, 0], coef[row, part, -1]  # the values at the part's ends (signs at +-1)
        c = g[row]
        dc = derivative(c)
        powers = np.arange(m)
        x = (lo * g_hi - hi * g_lo) / (g_hi - g_lo)  # the secant through the ends, inside the bracket
        lo_positive = g_lo > 0
        done = np.zeros(row.size, dtype=bool)
        for _ in range(_NEWTON_STEPS):
            xp = x[:, None] ** powers
            gx = (c * xp).sum(axis=1)
            dgx = (dc * xp[:, :-1]).sum(axis=1)
            same = (gx > 0) == lo_positive  # the root lies above x
            lo, hi = np.where(same, x, lo), np.where(same, hi, x)
            with np.errstate(divide="ignore", invalid="ignore"):
                step = gx / dgx
            new = x - step
            inside = (new >= lo) & (new <= hi)
            # Settled: a Newton step this small, inside the bracket, leaves an error of its square.
            settled = (inside & (np.abs(step) <= 1e-12)) | (gx == 0.0) | (hi - lo <= 1e-15)
            new = np.where(inside, new, 0.5 * (lo + hi))
            x = np.where(done | (gx == 0.0), x, new)
            done |= settled
            if done.all():
                break
        unsettled[row[~done]] = True
        keep = done & ~unsettled[row]
        row, part, x = row[keep], part[keep], x[keep]
        rank = np.arange(row.size) - np.searchsorted(row, row)  # sorted by row, then part: the rank in its row
        out[row, rank] = x
    out[unsettled] = np.nan
    return out, unsettled


@lru_cache(maxsize=64)
def _shift_matrix(n: int) -> Array:
    """(1, n, n): ones just below the diagonal, the fixed part of every companion matrix of degree n."""
    out = np.eye(n, k=-1)[None]
    out.setflags(write=False)
    return out


def eigen_roots(g: Array) -> Array:
    """Real roots in [-1, 1] of polynomials g (B, m), ascending; NaN-padded (B, m-1): companion eigenvalues.

    One batched companion-matrix eigenvalue call serves every row: rows of lower effective
    degree d are multiplied by x^(m-1-d), whose extra roots at x = 0 are points of the
    interval and only add candidates. A coefficient below 1e-13 of a row's largest does not
    count towards its degree, so no companion entry exceeds 1e13 in magnitude (no overflow);
    a row with a non-finite coefficient has degree 0 (no roots).

    Parameters
    ----------
    g : ndarray, shape (B, m)
        Ascending coefficients in x.
    """
    b, m = g.shape
    if m < 2:
        return np.full((b, 1), np.nan)
    n = m - 1
    mag = np.abs(g)
    significant = mag > 1e-13 * np.maximum.reduce(mag, axis=1, keepdims=True)
    deg = np.maximum.reduce(significant * _ramp(m, 0), axis=1)  # the last significant coefficient (0: none)
    low = int(deg.min())
    if low == n:
        shifted = g
    else:  # row r of degree d is g_r times x^(n - d): its coefficient j is g_r[j + d - n] (0 below)
        padded = np.zeros((b, m + n))
        padded[:, n:] = g
        shifted = padded[np.arange(b)[:, None], deg[:, None] + _ramp(m, 0)]
    lead = shifted[:, -1:]
    comp = _shift_matrix(n).repeat(b, axis=0)  # ones below the diagonal; the last column follows
    if low > 0:  # every lead is significant: the ratios are finite
        np.divide(shifted[:, :-1], -lead, out=comp[:, :, -1])
    else:  # rows of degree 0 (constant, zero or non-finite): their last column 0
        ratio = np.divide(shifted[:, :-1], lead, out=np.zeros((b, n)), where=lead != 0)
        comp[:, :, -1] = np.where(np.isfinite(ratio), np.negative(ratio, out=ratio), 0.0)  # NaN: a non-finite row
    r = np.linalg.eigvals(comp)
    re = r.real
    size = np.abs(re)
    keep = (np.abs(r.imag) <= 1e-6 * (1.0 + size)) & (size <= 1.0 + 1e-9)
    if low < 1:
        keep &= (deg >= 1)[:, None]
    return np.where(keep, np.minimum(np.maximum(re, -1.0), 1.0), np.nan)


@lru_cache(maxsize=64)
def _ramp(m: int, start: int) -> Array:
    """``arange(start, m)`` (int64), read-only: the factors of a derivative's coefficients, or the column numbers."""
    out = np.arange(start, m)
    out.setflags(write=False)
    return out


@lru_cache(maxsize=64)
def _candidates(m: int, grid: int) -> tuple[Array, Array]:
    """Fixed candidate points (Chebyshev extrema, end points included) and their Vandermonde (m, G)."""
    x = np.cos(np.linspace(0.0, np.pi, max(grid, 2 * m + 1)))
    return x, np.vander(x, m, increasing=True).T


def extrema(f: Array, grid: int = 0, keep_roots: bool = False, isolate: bool | None = None) -> tuple[Array, ...]:
    """Minimum and maximum over [-1, 1] of polynomials f (B, m), ascending in x.

    The candidates are the real roots of the derivative (:func:`real_roots`) and a fixed
    grid of 2 m + 1 Chebyshev points: a root lost to rounding could only make the reported
    extremum that of the nearest grid point.

    Parameters
    ----------
    f : ndarray, shape (B, m)
        Ascending coefficients in x.
    grid : int, default 0
        Chebyshev points among the candidates at least (at least 2 m + 1 are used).
    keep_roots : bool, default False
        Also return the stationary points and the values there.
    isolate : bool, optional
        Passed to :func:`real_roots` (default: by the batch's size).

    Returns
    -------
    fmin, xmin, fmax, xmax : ndarray, shape (B,)
    roots, root_values : ndarray, shape (B, m-2), only with ``keep_roots``
        Stationary points (NaN-padded) and f there.
    """
    b, m = f.shape
    if m == 1:
        x = np.full(b, -1.0)
        none = np.full((b, 1), np.nan)
        out = (f[:, 0].copy(), x, f[:, 0].copy(), x.copy())
        return out + (none, none) if keep_roots else out
    g = derivative(f)
    roots = real_roots(g, isolate)
    fixed, vander = _candidates(m, grid)
    # Missing roots stand in as x = 1, an end point and a candidate anyway: min and max stay.
    filled = np.where(np.isnan(roots), 1.0, roots)
    cand = np.empty((b, filled.shape[1] + fixed.size))
    cand[:, : filled.shape[1]], cand[:, filled.shape[1] :] = filled, fixed
    root_vals = horner(f[:, None, :], filled)
    vals = np.concatenate([root_vals, f @ vander], axis=1)
    imin, imax = vals.argmin(axis=1), vals.argmax(axis=1)
    rows = np.arange(b)
    out = (vals[rows, imin], cand[rows, imin], vals[rows, imax], cand[rows, imax])
    return out + (roots, root_vals) if keep_roots else out


@lru_cache(maxsize=64)
def _bernstein_pieces(m: int) -> Array:
    """(m, PARTS * m): ``f @ it`` gives the Bernstein coefficients of f (B, m) on every part, part by part."""
    out = np.concatenate(list(np.swapaxes(bernstein_on_parts(m, PARTS), 1, 2)), axis=1)
    out.setflags(write=False)
    return out


@lru_cache(maxsize=64)
def _abs_bernstein_pieces(m: int) -> Array:
    """``|_bernstein_pieces(m)|``: ``|f| @ it`` bounds the rounding of the Bernstein coefficients' sums."""
    out = np.abs(_bernstein_pieces(m))
    out.setflags(write=False)
    return out


def bounds(f: Array) -> tuple[Array, Array, Array, Array]:
    """Bounds over [-1, 1] of polynomials f (B, m): (lower, upper, least end value, greatest end value).

    The bounds are the extreme Bernstein coefficients over the :data:`PARTS` parts, widened
    by 1e-10 sum |f_k| (|f| <= that on [-1, 1]) for rounding; the end values are values
    that f attains (at the parts' ends).

    Parameters
    ----------
    f : ndarray, shape (B, m)
        Ascending coefficients in x.
    """
    b = (f @ _bernstein_pieces(f.shape[1])).reshape(f.shape[0], -1)
    ends = b.reshape(f.shape[0], PARTS, f.shape[1])[:, :, [0, -1]]
    margin = 1e-10 * np.abs(f).sum(axis=1)
    return b.min(axis=1) - margin, b.max(axis=1) + margin, ends.min(axis=(1, 2)), ends.max(axis=(1, 2))


# --------------------------------------------------------------------------- norms over an interval


def _norm_on(coeffs: Array, t0: float, t1: float) -> Array:
    """Squared-norm polynomials in x of vector polynomials in t on [t0, t1]; checks the arguments."""
    c = np.asarray(coeffs, dtype=float)
    if c.ndim != 3:
        raise InputError(f"coeffs: expected shape (B, D, n), got {c.shape}")
    if not t1 > t0:
        raise InputError(f"t1 must exceed t0, got [{t0}, {t1}]")
    # Monomials in t to monomials in x, where t = (t0 + t1)/2 + (t1 - t0)/2 x.
    return squared_norm(c @ affine_composition(c.shape[-1], 0.5 * (t1 - t0), 0.5 * (t1 + t0)))


def poly_norm_max(coeffs: Array, t0: float, t1: float) -> tuple[Array, Array]:
    """Exact maximum over [t0, t1] of ``||sum_k coeffs[b, :, k] t**k||``.

    Parameters
    ----------
    coeffs : ndarray, shape (B, D, n)
        Ascending monomial coefficients in t of B vector polynomials.
    t0, t1 : float
        The interval.

    Returns
    -------
    values, times : ndarray, shape (B,)
    """
    _, _, fmax, xmax = extrema(_norm_on(coeffs, t0, t1))
    return np.sqrt(np.maximum(fmax, 0.0)), 0.5 * (t0 + t1) + 0.5 * (t1 - t0) * xmax


def poly_norm_min(coeffs: Array, t0: float, t1: float) -> tuple[Array, Array]:
    """Exact minimum over [t0, t1] of ``||sum_k coeffs[b, :, k] t**k||`` (see :func:`poly_norm_max`).

    Parameters
    ----------
    coeffs : ndarray, shape (B, D, n)
        Ascending coefficients in t of B vector polynomials.
    t0, t1 : float
        The interval.
    """
    fmin, xmin, _, _ = extrema(_norm_on(coeffs, t0, t1))
    return np.sqrt(np.maximum(fmin, 0.0)), 0.5 * (t0 + t1) + 0.5 * (t1 - t0) * xmin
