import json

import numpy as np
import pytest
from _standin import paper_solution, standin_solution
from numpy.polynomial import polynomial as P

import frpqp.paper as paper
from frpqp.errors import InputError
from frpqp.io import ExportError, crazyswarm_pieces, export_crazyswarm, export_samples, read_crazyswarm_csv
from frpqp.io.pieces import CRAZYSWARM_HEADER, MAX_PIECES


@pytest.fixture(scope="module")
def sol4():
    return paper_solution("line", "diamond")


@pytest.fixture(scope="module")
def sol8():
    return paper_solution("diamond", "wedge", K=8)


def read_back(path):
    """Read a CSV with the call of Crazyswarm's uav_trajectory.loadcsv, no ndmin (tests/test_crazyswarm.py)."""
    with open(path) as fh:
        header = fh.readline().strip()
    data = np.loadtxt(path, delimiter=",", skiprows=1, usecols=range(33))
    assert data.ndim == 2, "one data row: Crazyswarm's loader fails on it"
    return header, data[:, 0], data[:, 1:].reshape(-1, 4, 8)


def evaluate(durations, coeffs, s, der=0):
    """Piecewise evaluation with numpy.polynomial, as uav_trajectory.Trajectory.eval does."""
    starts = np.concatenate([[0.0], np.cumsum(durations)[:-1]])
    k = np.clip(np.searchsorted(starts, s, side="right") - 1, 0, len(durations) - 1)
    out = np.empty((len(s), 4))
    for row, (piece, t) in enumerate(zip(k, s - starts[k], strict=True)):
        out[row] = [P.polyval(t, P.polyder(coeffs[piece, ax], der)) for ax in range(4)]
    return out


def flown(sol, s, tau, scale=1.0, offset=None, altitude=1.0):
    p = sol.position(np.minimum(tau * s, sol.T)) * scale
    if offset is not None:
        p = p + offset
    if sol.dim == 2:
        p = np.concatenate([p, np.full(p.shape[:-1] + (1,), altitude)], axis=-1)
    return p


def test_crazyswarm_csv_reads_back_to_the_solution(tmp_path, sol4):
    tau = 0.5
    out = export_crazyswarm(sol4, tmp_path / "cf", names=paper.vehicles, tau=tau, altitude=1.5)
    assert [p.name for p in out.paths] == ["UAV1_real.csv", "UAV2_virtual.csv", "UAV3_virtual.csv", "UAV4_virtual.csv"]
    assert out.pieces.n_pieces == 2  # degree K + 2 = 6 fits one piece; the loader needs two rows
    summary = json.loads(out.summary.read_text())
    assert summary["max_position_error"] == out.max_error <= 1e-8
    assert summary["pieces"] == 2 and summary["tau"] == tau
    assert summary["memory"]["bytes"] == 2 * 132 and summary["memory"]["capacity"] == 4096
    assert summary["duration"] == pytest.approx(sol4.T / tau)
    s = np.random.default_rng(0).uniform(0, sol4.T / tau, 500)
    for i, path in enumerate(out.paths):
        header, durations, coeffs = read_back(path)
        assert header == CRAZYSWARM_HEADER
        assert durations.sum() == pytest.approx(sol4.T / tau, rel=1e-12)
        got = evaluate(durations, coeffs, s)
        want = flown(sol4, s, tau, altitude=1.5)[:, i]
        err = np.linalg.norm(got[:, :3] - want, axis=1)
        assert err.max() <= summary["max_position_error_by_vehicle"][i] * 1.01 + 1e-9
        np.testing.assert_array_equal(got[:, 3], 0.0)  # yaw
        np.testing.assert_allclose(got[:, 2], 1.5)


def test_time_scaling_scales_velocity(tmp_path, sol4):
    tau = 0.25
    pieces = crazyswarm_pieces(sol4, tau=tau)
    s = np.linspace(0, sol4.T / tau, 33)
    vel = evaluate(pieces.durations, pieces.coeffs[2], s, der=1)[:, :2]
    np.testing.assert_allclose(vel, tau * sol4.velocity(tau * s)[:, 2], atol=1e-9)
    acc = evaluate(pieces.durations, pieces.coeffs[2], s, der=2)[:, :2]
    np.testing.assert_allclose(acc, tau**2 * sol4.acceleration(tau * s)[:, 2], atol=1e-9)


@pytest.mark.parametrize("tol", [1e-3, 1e-5])
def test_high_order_is_refit_in_c2_pieces(tmp_path, sol8, tol):
    tau, scale, offset = 0.8, 0.05, np.array([-3.0, -2.5])
    out = export_crazyswarm(sol8, tmp_path, tau=tau, tol=tol, scale=scale, offset=offset)
    m = out.pieces.n_pieces
    assert 1 < m <= MAX_PIECES
    assert np.all(out.pieces.max_error <= tol)
    s = np.linspace(0, sol8.T / tau, 2001)
    for i, path in enumerate(out.paths):
        _, durations, coeffs = read_back(path)
        assert len(durations) == m
        want = flown(sol8, s, tau, scale, offset)[:, i]
        err = np.linalg.norm(evaluate(durations, coeffs, s)[:, :3] - want, axis=1)
        assert err.max() <= out.pieces.max_error[i] * 1.01 + 1e-9
        # C2 at every breakpoint: position, velocity and acceleration agree on both sides
        for der in range(3):
            ends = np.array([P.polyval(durations[j], P.polyder(coeffs[j, :3].T, der)) for j in range(m - 1)])
            starts = np.array([P.polyval(0.0, P.polyder(coeffs[j, :3].T, der)) for j in range(1, m)])
            np.testing.assert_allclose(ends, starts, rtol=1e-9, atol=1e-9 * 10.0**der)
        # and the flight starts and ends in exactly the planned states (hover)
        ends = np.array([0.0, s[-1]])
        got = evaluate(durations, coeffs, ends)[:, :3]
        np.testing.assert_allclose(got, flown(sol8, ends, tau, scale, offset)[:, i], atol=1e-9)
        vel = evaluate(durations, coeffs, ends, der=1)
        np.testing.assert_allclose(vel, 0.0, atol=1e-9)


def test_more_than_31_pieces_is_an_error(sol8):
    with pytest.raises(ExportError, match=r"needs more than 31 pieces for a position error below") as info:
        crazyswarm_pieces(sol8, tol=1e-12)
    assert info.value.pieces == MAX_PIECES and info.value.max_error > 1e-12
    assert isinstance(info.value, InputError)
    with pytest.raises(ExportError, match="more than 2 pieces"):
        crazyswarm_pieces(sol8, tol=1e-6, max_pieces=2)


def test_three_dimensional_solution(tmp_path):
    sol = standin_solution(n=3, dim=3, K=6, T=12.0, seed=5)
    out = export_crazyswarm(sol, tmp_path, tol=1e-4)
    s = np.linspace(0, sol.T, 301)
    _, durations, coeffs = read_back(out.paths[1])
    np.testing.assert_allclose(evaluate(durations, coeffs, s)[:, :3], sol.position(s)[:, 1], atol=1.01e-4)
    with pytest.raises(InputError, match="altitude: only for 2-D solutions"):
        crazyswarm_pieces(sol, altitude=1.0)


def test_read_crazyswarm_csv(tmp_path, sol4):
    out = export_crazyswarm(sol4, tmp_path)
    coeffs, durations = read_crazyswarm_csv(out.paths[0])
    np.testing.assert_array_equal(coeffs, out.pieces.coeffs[0])
    np.testing.assert_array_equal(durations, out.pieces.durations)
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x\n1,2\n")
    with pytest.raises(InputError, match="not a uav_trajectory CSV"):
        read_crazyswarm_csv(bad)


def test_sampled_csv(tmp_path, sol4):
    tau, rate = 0.5, 4.0
    path = export_samples(sol4, tmp_path / "samples.csv", rate=rate, tau=tau)
    header = path.read_text().splitlines()[0]
    assert header == "t,vehicle,x,y,vx,vy,ax,ay"
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    n = sol4.n_vehicles
    times = np.arange(int(sol4.T / tau * rate) + 1) / rate
    assert data.shape == (len(times) * n, 8)
    np.testing.assert_allclose(data[::n, 0], times)
    np.testing.assert_array_equal(data[:n, 1], np.arange(n))
    rows = data.reshape(len(times), n, 8)
    np.testing.assert_allclose(rows[..., 2:4], sol4.position(tau * times), rtol=1e-8, atol=1e-6)
    np.testing.assert_allclose(rows[..., 4:6], tau * sol4.velocity(tau * times), rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(rows[..., 6:8], tau**2 * sol4.acceleration(tau * times), rtol=1e-8, atol=1e-8)


def test_sampled_csv_altitude_and_end_row(tmp_path, sol4):
    path = export_samples(sol4, tmp_path / "s.csv", rate=7.0, altitude=2.0)
    assert path.read_text().splitlines()[0] == "t,vehicle,x,y,z,vx,vy,vz,ax,ay,az"
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    assert data[-1, 0] == pytest.approx(sol4.T)  # 30 s at 7 Hz does not land on the end: it is added
    np.testing.assert_allclose(data[:, 4], 2.0)
    np.testing.assert_allclose(data[-4:, 2:4], sol4.position(sol4.T), atol=1e-6)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"tau": 0}, r"tau: must be positive and finite, got 0"),
        ({"tau": float("nan")}, r"tau: must be"),
        ({"tol": -1}, r"tol: must be positive"),
        ({"scale": "big"}, r"scale: expected a number, got 'big'"),
        ({"offset": [1.0, 2.0, 3.0]}, r"offset: expected shape \(2,\) \(one entry per axis\), got \(3,\)"),
        ({"altitude": float("inf")}, r"altitude: must be finite"),
        ({"max_pieces": 32}, r"max_pieces: expected an integer in \[2, 31\], got 32"),
        ({"max_pieces": 1}, r"max_pieces: expected an integer in \[2, 31\], got 1"),
    ],
)
def test_bad_pieces_arguments(sol4, kwargs, match):
    with pytest.raises(InputError, match=match):
        crazyswarm_pieces(sol4, **kwargs)


def test_bad_export_arguments(tmp_path, sol4):
    with pytest.raises(InputError, match=r"names: expected 4 names \(one per vehicle\), got 2"):
        export_crazyswarm(sol4, tmp_path, names=["a", "b"])
    with pytest.raises(InputError, match="names: file names must be distinct"):
        export_crazyswarm(sol4, tmp_path, names=["a", "a", "b", "c"])
    with pytest.raises(InputError, match="rate: must be positive"):
        export_samples(sol4, tmp_path / "s.csv", rate=0)
    assert not list(tmp_path.iterdir())
