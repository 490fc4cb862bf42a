"""frpqp/plan/certificate.py: the continuous-time certificate against dense sampling (hypothesis)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import frpqp
from frpqp.plan.certificate import certify
from frpqp.poly import poly_norm_max, poly_norm_min
from frpqp.trajectory import Trajectory


def random_trajectory(seed: int, n: int, d: int, K: int, T: float, spread: float, region: bool = True) -> Trajectory:
    rng = np.random.default_rng(seed)
    p0 = rng.uniform(-spread, spread, size=(n, d))
    pT = rng.uniform(-spread, spread, size=(n, d))
    regions = [(0, p0[0] - 5 * spread, p0[0] + 5 * spread)] if region else None
    problem = frpqp.Problem(p0, pT, T=T, eps=1e-9, K=K, regions=regions)
    coef = rng.normal(scale=spread / T**2, size=(n, d, K + 1))
    return Trajectory(problem, coef)


def dense(traj: Trajectory, m: int = 20001):
    t = np.linspace(0, traj.T, m)
    p, v, a = traj.position(t), traj.velocity(t), traj.acceleration(t)
    iu, ju = np.triu_indices(traj.n_vehicles, 1)
    dist = np.linalg.norm(p[:, iu] - p[:, ju], axis=-1)
    return t, dist, np.linalg.norm(v, axis=-1), np.linalg.norm(a, axis=-1), p


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    n=st.integers(2, 6),
    d=st.sampled_from([1, 2, 3]),
    K=st.integers(4, 9),
    T=st.floats(0.5, 60.0),
    spread=st.floats(0.1, 100.0),
)
def test_certificate_matches_dense_sampling(seed, n, d, K, T, spread):
    traj = random_trajectory(seed, n, d, K, T, spread)
    cert = certify(traj)
    t, dist, speed, accel, p = dense(traj)
    scale = 1e-9 * (1 + spread)
    # Nothing sampled lies below the certified minimum ...
    assert cert.min_separation <= dist.min() + scale
    # ... and the certified minimum is attained where it says.
    i, j = cert.pair
    at = np.linalg.norm(np.diff(traj.position(cert.time)[[i, j]], axis=0))
    assert at == pytest.approx(cert.min_separation, rel=1e-7, abs=scale)
    # Maxima: no sample above, attained at the reported time.
    assert cert.max_speed >= speed.max() - scale
    assert np.linalg.norm(traj.velocity(cert.speed_time)[cert.speed_vehicle]) == pytest.approx(
        cert.max_speed, rel=1e-7, abs=scale
    )
    assert cert.max_accel >= accel.max() - scale
    # Region excess of vehicle 0: at least the sampled one.
    box = traj.problem.regions[0]
    sampled = np.max(np.maximum(box.lower - p[:, 0], p[:, 0] - box.upper))
    assert cert.region_violation >= sampled - scale


@settings(max_examples=30, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    d=st.integers(1, 3),
    n=st.integers(1, 9),
    t0=st.floats(-5, 5),
    length=st.floats(0.1, 20),
)
def test_poly_norm_extrema_match_sampling(seed, d, n, t0, length):
    rng = np.random.default_rng(seed)
    c = rng.normal(size=(4, d, n)) / (1 + abs(t0) + length) ** np.arange(n)
    t1 = t0 + length
    vmax, tmax = poly_norm_max(c, t0, t1)
    vmin, tmin = poly_norm_min(c, t0, t1)
    t = np.linspace(t0, t1, 20001)
    vals = np.linalg.norm(np.stack([np.polynomial.polynomial.polyval(t, c[b].T).T for b in range(4)]), axis=-1)
    tol = 1e-9 * (1 + np.abs(vals).max())
    assert np.all(vmax >= vals.max(axis=1) - tol)
    assert np.all(vmin <= vals.min(axis=1) + tol)
    assert np.all((tmax >= t0 - 1e-12) & (tmax <= t1 + 1e-12))


def test_paper_solution_certified_against_dense_sampling():
    """A solution's certificate agrees with 20,001 samples of the same trajectories."""
    from frpqp import paper

    sol = frpqp.solve_problem(paper.problem("line", "diamond"))
    cert = sol.certificate
    t, dist, *_ = dense(sol)
    assert cert.holds
    assert cert.min_separation >= 10.0
    assert dist.min() >= cert.min_separation - 1e-9


def test_poly_norm_rejects_bad_interval():
    with pytest.raises(frpqp.InputError, match="t1 must exceed t0"):
        poly_norm_max(np.zeros((1, 2, 3)), 1.0, 1.0)


def _full_certificate(traj: Trajectory):
    from frpqp.plan.certificate import check, summarise

    return summarise(traj.problem, check(traj))


def _assert_same(a, b):
    for name in (
        "min_separation",
        "time",
        "max_speed",
        "speed_time",
        "max_accel",
        "accel_time",
        "region_violation",
        "region_time",
        "boundary_error",
    ):
        assert getattr(a, name) == pytest.approx(getattr(b, name), rel=1e-12, abs=1e-12), name
    assert (a.pair, a.speed_vehicle, a.accel_vehicle, a.region_vehicle, a.holds) == (
        b.pair,
        b.speed_vehicle,
        b.accel_vehicle,
        b.region_vehicle,
        b.holds,
    )


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    n=st.integers(2, 12),
    d=st.sampled_from([1, 2, 3]),
    K=st.integers(4, 9),
    T=st.floats(0.5, 60.0),
    spread=st.floats(0.1, 100.0),
    twins=st.booleans(),
    region=st.booleans(),
)
def test_pruned_certificate_equals_the_exhaustive_one(seed, n, d, K, T, spread, twins, region):
    """certify skips pairs, vehicles and region axes by Bernstein bounds: the certificate is the exhaustive one."""
    traj = random_trajectory(seed, n, d, K, T, spread, region)
    if twins:  # exact ties: vehicle 1 moves like vehicle 0, shifted; equal speeds, equal pair distances
        coef = traj.coef.copy()
        coef[1] = coef[0]
        p0, pT = traj.problem.initial.p.copy(), traj.problem.final.p.copy()
        p0[1], pT[1] = p0[0] + 3.0 * spread, pT[0] + 3.0 * spread
        problem = frpqp.Problem(p0, pT, T=T, eps=1e-9, K=K, regions=list(traj.problem.regions) or None)
        traj = Trajectory(problem, coef)
    if region:  # a second, tight box: excesses of either sign, on several axes
        pr = traj.problem
        ends = np.stack([pr.initial.p[-1], pr.final.p[-1]])
        box = (n - 1, ends.min(axis=0) - 0.1 * spread, ends.max(axis=0) + 0.1 * spread)
        problem = frpqp.Problem(pr.initial.p, pr.final.p, T=T, eps=1e-9, K=K, regions=[*pr.regions, box])
        traj = Trajectory(problem, traj.coef)
    _assert_same(certify(traj), _full_certificate(traj))


def test_pruned_certificate_by_chunks(monkeypatch):
    """Beyond a chunk of pairs the bounds are taken chunk by chunk; the certificate is unchanged."""
    import frpqp.plan.certificate as C

    traj = random_trajectory(7, 30, 2, 5, 20.0, 50.0)
    want = _full_certificate(traj)
    monkeypatch.setattr(C, "_CHUNK", 16)
    _assert_same(certify(traj), want)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), m=st.integers(1, 25))
def test_bernstein_bounds_enclose_the_polynomial(seed, m):
    from frpqp.poly import bounds as _bounds

    f = np.random.default_rng(seed).normal(size=(5, m)) * 10.0 ** np.random.default_rng(seed).uniform(-3, 3)
    lower, upper, end_min, end_max = _bounds(f)
    x = np.linspace(-1.0, 1.0, 4001)
    vals = np.polynomial.polynomial.polyval(x, f.T)  # (5, 4001)
    tol = 1e-12 * np.abs(f).sum(axis=1)
    assert np.all(lower <= vals.min(axis=1) + tol) and np.all(upper >= vals.max(axis=1) - tol)
    # The end values are attained: within the sampled range.
    assert np.all(end_min >= vals.min(axis=1) - tol) and np.all(end_max <= vals.max(axis=1) + tol)


# ------------------------------------------------------------ the rounding bound, against exact rationals


def _far_trajectory(seed: int, growth: float = 1.4) -> Trajectory:
    """Two vehicles, K = 16, T = 1000 s, coordinates near 8.5e4 m; the problem's end states are the trajectory's."""
    rng = np.random.default_rng(seed)
    K, T = 16, 1000.0
    p0 = 8.5e4 + np.array([[0.0, 0.0], [30.0, 0.0]])
    coef = rng.normal(size=(2, 2, K + 1)) * growth ** np.arange(K + 1) * 1e-5
    draft = Trajectory(frpqp.Problem(p0, p0 + 1.0, T=T, eps=1e-3, K=K), coef)
    init = frpqp.Configuration(p0, draft.velocity(0.0), draft.acceleration(0.0))
    fin = frpqp.Configuration(draft.position(T), draft.velocity(T), draft.acceleration(T))
    return Trajectory(frpqp.Problem(init, fin, T=T, eps=1e-3, K=K), coef)


def _exact_min_squared(traj: Trajectory):
    """min over x in [-1, 1] of ||p_0 - p_1||^2 in rational arithmetic, from the position series' floats.

    Legendre to monomials by Bonnet's recursion, then the derivative's sign changes on a grid of
    4000 cells, each bisected 60 times with exact signs; the least of f there and at the ends.
    """
    from fractions import Fraction as F

    series = traj.series[0]
    n = series.shape[-1]
    leg = [[F(1)], [F(0), F(1)]]
    for j in range(1, n - 1):
        up, down = [F(0), *leg[j]], [*leg[j - 1], F(0), F(0)]
        leg.append([(F(2 * j + 1) * up[k] - F(j) * down[k]) / (j + 1) for k in range(j + 2)])

    def mono(c):
        out = [F(0)] * n
        for j in range(n):
            for k, m in enumerate(leg[j]):
                out[k] += F(float(c[j])) * m
        return out

    f = [F(0)] * (2 * n - 1)
    for d in range(series.shape[1]):
        diff = [a - b for a, b in zip(mono(series[0, d]), mono(series[1, d]), strict=True)]
        for i, a in enumerate(diff):
            for k, b in enumerate(diff):
                f[i + k] += a * b
    g = [k * f[k] for k in range(1, len(f))]

    def at(c, x):
        s = F(0)
        for ck in reversed(c):
            s = s * x + ck
        return s

    xs = [F(-1) + F(i, 2000) for i in range(4001)]
    gs = [at(g, x) for x in xs]
    best = min(at(f, F(-1)), at(f, F(1)))
    for i in range(4000):
        if gs[i] < 0 <= gs[i + 1]:
            lo, hi = xs[i], xs[i + 1]
            for _ in range(60):
                mid = F(float((lo + hi) / 2))  # dyadic, so the numbers stay short
                lo, hi = (mid, hi) if at(g, mid) < 0 else (lo, mid)
            best = min(best, at(f, lo), at(f, hi))
    return best


@pytest.mark.parametrize("seed", [0, 1])
def test_rounding_bound_covers_the_exact_minimum_far_from_the_origin(seed):
    """K = 16, T = 1000 s, coordinates near 8.5e4 m: the exact minimum lies within the bound of min_separation.

    And ``holds`` follows the bound: an eps 3e-10 m above the exact minimum is refused (the float minimum may
    be that much above it), one 10 bounds below it is certified.
    """
    from dataclasses import replace
    from fractions import Fraction as F

    traj = _far_trajectory(seed)
    cert = certify(traj)
    exact = _exact_min_squared(traj)
    lo, hi = F(cert.min_separation - cert.separation_error_bound), F(cert.min_separation + cert.separation_error_bound)
    assert 0 < cert.separation_error_bound < 1e-6
    assert lo > 0 and lo * lo <= exact <= hi * hi
    exact_dist = float(exact) ** 0.5
    over = replace(traj.problem, eps=exact_dist + 3e-10)
    assert not certify(Trajectory(over, traj.coef)).holds
    under = replace(traj.problem, eps=exact_dist - 10 * cert.separation_error_bound)
    assert certify(Trajectory(under, traj.coef)).holds


def test_rounding_bound_grows_with_the_coordinates():
    """The same smooth motion 8.5e4 m from the origin has a bound far above that of the motion near it."""
    traj = _far_trajectory(0, growth=1.0)
    pr = traj.problem
    shift = pr.initial.p[0]
    near = frpqp.Problem(
        frpqp.Configuration(pr.initial.p - shift, pr.initial.v, pr.initial.a),
        frpqp.Configuration(pr.final.p - shift, pr.final.v, pr.final.a),
        T=pr.T,
        eps=pr.eps,
        K=pr.K,
    )
    far_bound = certify(traj).separation_error_bound
    near_bound = certify(Trajectory(near, traj.coef)).separation_error_bound
    assert 10 * near_bound < far_bound


def test_certificate_records_name_value_index_time_and_bound():
    """check gives per-row records; summarise keeps the worst of each, as certify does."""
    from frpqp.plan.certificate import check, summarise

    traj = random_trajectory(3, 5, 2, 6, 10.0, 20.0)
    ch = check(traj)
    assert ch.separation.index.shape == (10, 2) and ch.separation.value.shape == (10,)
    assert np.all(ch.separation.bound > 0) and ch.speed.index.tolist() == list(range(5))
    cert = summarise(traj.problem, ch)
    k = int(np.argmin(ch.separation.value))
    assert cert.pair == tuple(ch.separation.index[k]) and cert.min_separation == ch.separation.value[k]
    assert cert.separation_error_bound >= ch.separation.bound[k]


@pytest.mark.parametrize(
    "tau, center",
    [(2.0, None), (0.5, [3.0, -2.0]), (1.5, [[0.0, 0.2, 0.01], [1.0, 0.0, 0.0]])],
    ids=["faster", "slower-shifted", "moving-center"],
)
def test_certify_takes_a_scaled_trajectory(tau, center):
    """frpqp.certify(ScaledTrajectory(sol, tau, center)) certifies the motion flown, as dense samples of it show."""
    from frpqp.hybrid.controller import ScaledTrajectory

    start = np.array([[0.0, 0.0], [30.0, 0.0], [15.0, 20.0]])
    sol = frpqp.solve(start, start[[1, 2, 0]], T=30, eps=10)
    scaled = ScaledTrajectory(sol, tau, center=center)
    cert = frpqp.certify(scaled)
    t = np.linspace(0.0, scaled.T, 20001)
    p, v, a = scaled.position(t), scaled.velocity(t), scaled.acceleration(t)
    iu, ju = np.triu_indices(3, 1)
    assert cert.holds and cert.boundary_error < 1e-12
    assert np.linalg.norm(p[:, iu] - p[:, ju], axis=-1).min() >= cert.min_separation - 1e-9
    assert cert.min_separation == pytest.approx(sol.certificate.min_separation, rel=1e-9)
    assert np.linalg.norm(v, axis=-1).max() == pytest.approx(cert.max_speed, rel=1e-6)
    assert np.linalg.norm(a, axis=-1).max() == pytest.approx(cert.max_accel, rel=1e-6)
    if center is None:
        assert cert.max_speed == pytest.approx(tau * sol.certificate.max_speed, rel=1e-9)


def test_certify_a_scaled_trajectory_with_a_moving_center_and_a_region_is_refused():
    from frpqp import paper
    from frpqp.hybrid.controller import ScaledTrajectory

    sol = frpqp.solve_problem(paper.problem("line", "diamond"))
    with pytest.raises(frpqp.InputError, match="center: a moving center with regions or obstacles"):
        frpqp.certify(ScaledTrajectory(sol, 1.0, center=[[0.0, 0.1], [0.0, 0.0]]))
    assert frpqp.certify(ScaledTrajectory(sol, 1.0, center=[1.0, 1.0])).holds  # a shift moves the region along


def _polynomials(kind: str, rng: np.random.Generator, b: int, m: int) -> np.ndarray:
    """Batches like the certificate's: random, derivatives of squared norms, given roots in [-1, 1], low degree."""
    from frpqp.poly import squared_norm

    if kind == "random":
        return rng.standard_normal((b, m))
    if kind == "squares":
        f = squared_norm(rng.standard_normal((b, 3, (m + 2) // 2)))
        g = np.zeros((b, m))
        g[:, : f.shape[1] - 1] = (f[:, 1:] * np.arange(1, f.shape[1]))[:, :m]
        return g
    out = np.zeros((b, m))
    for r in range(b):
        k = int(rng.integers(1, m))
        if kind == "roots":  # inside [-1, 1], in one row of five also at a part's end (0) or at +-1
            roots = rng.uniform(-1.0, 1.0, size=k)
            if r % 5 == 0:
                roots[0] = rng.choice([-1.0, 0.0, 1.0])
        else:  # "low": the top coefficients (near) zero, as rows of lower degree in a padded batch
            roots = rng.uniform(-1.5, 1.5, size=max(1, k // 2))
        c = np.polynomial.polynomial.polyfromroots(roots) * rng.lognormal(0.0, 2.0)
        out[r, : c.size] = c
        if kind == "low":
            out[r, c.size :] = rng.normal(scale=1e-15, size=m - c.size) * np.abs(c).max()
    return out


@pytest.mark.parametrize("kind", ["random", "squares", "roots", "low"])
@pytest.mark.parametrize("m", [4, 9, 13, 17, 25])
def test_isolated_roots_are_the_eigenvalue_roots_and_the_sign_changes(kind, m):
    """real_roots on a batch (sign changes isolated by Bernstein coefficients, Newton) against the companion
    eigenvalues and against dense sampling: every sign change is found, and every root found is one."""
    from frpqp.poly import _ISOLATE_MIN, eigen_roots, real_roots, sign_changes

    rng = np.random.default_rng([m, len(kind)])
    g = _polynomials(kind, rng, 3 * _ISOLATE_MIN, m)
    got, ref = real_roots(g), eigen_roots(g)
    _, unsettled = sign_changes(g)
    if kind in ("random", "squares"):  # most rows are settled by isolation (else the test tests the fallback)
        assert unsettled.mean() < 0.5
    xs = np.linspace(-1.0, 1.0, 40001)
    vals = g @ (xs[None, :] ** np.arange(m)[:, None])
    scale = np.abs(g).sum(axis=1)
    for r in range(len(g)):
        found = got[r][~np.isnan(got[r])]
        if unsettled[r]:  # the rows isolation cannot settle are the eigenvalues' (as every row was before)
            np.testing.assert_array_equal(got[r], ref[r])
            continue
        # Every root found is inside [-1, 1] and a root (to rounding).
        assert np.all(np.abs(found) <= 1.0)
        assert np.all(np.abs(np.polynomial.polynomial.polyval(found, g[r])) <= 1e-9 * scale[r])
        # Every sign change on the dense grid has a root found next to it (but at -1 and 1: roots there
        # are set aside by design, the end points being candidates of every extremum anyway).
        for j in np.flatnonzero(np.signbit(vals[r, 1:]) != np.signbit(vals[r, :-1])):
            if vals[r, j] == 0.0 or vals[r, j + 1] == 0.0 or j in (0, xs.size - 2):
                continue
            assert np.any(np.abs(found - xs[j]) <= 1e-4), (r, xs[j], found)
        # Every eigenvalue root where g changes sign is found too.
        for x in ref[r][~np.isnan(ref[r])]:
            left, right = np.polynomial.polynomial.polyval([max(x - 1e-6, -1.0), min(x + 1e-6, 1.0)], g[r])
            if np.signbit(left) != np.signbit(right) and min(abs(left), abs(right)) > 1e-9 * scale[r]:
                assert np.any(np.abs(found - x) <= 1e-8), (r, x, found)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(9, 24), d=st.sampled_from([1, 2, 3]), K=st.integers(4, 10))
def test_extrema_the_same_with_isolated_and_eigenvalue_roots(seed, n, d, K):
    """The squared distances of every pair of random trajectories: the same minima and maxima either way."""
    from frpqp.plan.culling import all_pairs
    from frpqp.poly import extrema, squared_norm, to_monomial

    traj = random_trajectory(seed, n, d, K, 20.0, 30.0)
    mono = to_monomial(traj.series[0])
    pairs = all_pairs(n)
    f = squared_norm(mono[pairs[:, 0]] - mono[pairs[:, 1]])
    got, want = extrema(f, isolate=True), extrema(f, isolate=False)
    scale = np.abs(f).sum(axis=1)
    for k in (0, 2):  # fmin, fmax, to rounding (relative to the coefficients: minima at crossings are ~0)
        assert np.all(np.abs(got[k] - want[k]) <= 1e-12 * scale)


@pytest.mark.parametrize("d", [1, 2, 3])
def test_repeated_rows_are_rooted_once_and_the_certificate_is_unchanged(d, monkeypatch):
    """Shifted goals (every vehicle the same displacement): every speed row repeats; rooted once, same answer."""
    import frpqp.plan.certificate as C

    p0 = 10.0 * np.arange(6)[:, None] * np.ones(d) + np.arange(d)  # exact displacements: equal rows, bit for bit
    problem = frpqp.Problem(p0, p0 + np.array([3.5, -2.25, 1.0])[:d], T=4.0, eps=0.5, K=6)
    traj = Trajectory(problem, frpqp.solve_problem(problem).coef)
    rooted = []
    extrema = C.extrema
    monkeypatch.setattr(C, "extrema", lambda f, **kw: rooted.append(len(f)) or extrema(f, **kw))
    deduplicated = C.check(traj)
    assert rooted[-1] < 2 * problem.n_vehicles  # the six speed rows are one, as are the six acceleration rows
    monkeypatch.setattr(C, "_DISTINCT", 0.0)  # every row rooted as it is
    plain = C.check(traj)
    for name in ("separation", "speed", "accel", "region"):
        a, b = getattr(deduplicated, name), getattr(plain, name)
        for field in ("value", "time", "bound"):
            np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
    _assert_same(certify(traj), C.summarise(problem, plain))
