"""frpqp/plan/start.py: the roundabout, the first linearisation point of vehicles that nearly coincide."""

import numpy as np

import frpqp
from frpqp.plan.culling import near_pairs_of
from frpqp.plan.geometry import plane_normal, scaled_series
from frpqp.plan.rows import DIPS
from frpqp.plan.start import ROUNDABOUT, roundabout


def _swap(make_pieces, n=4, eps=1.0):
    """n vehicles on a circle, each to the antipode: every path through the centre (a symmetric swap)."""
    a = 2 * np.pi * np.arange(n) / n
    start = 5.0 * np.c_[np.cos(a), np.sin(a)]
    pieces = make_pieces(frpqp.Problem(initial=start, final=-start, T=10.0, eps=eps, K=6))
    near = 1.5 * eps
    culled = lambda z: near_pairs_of(scaled_series(pieces.problem, pieces.var.series(z)), near)  # noqa: E731
    return pieces, culled


def test_a_symmetric_swap_gets_the_smallest_tried_amplitude_that_clears(make_pieces):
    pieces, culled = _swap(make_pieces)
    eps, var, grid = pieces.problem.eps, pieces.var, pieces.grid
    assert grid.screen(np.zeros(var.shape), culled(np.zeros(var.shape)), DIPS).min_dist < 0.25 * eps
    z, pairs, screen = roundabout(pieces.problem, var, grid, culled, True, None)
    np.testing.assert_array_equal(pairs, culled(z))
    again = grid.screen(z, pairs, DIPS)  # the screen returned is the grid's screen of those pairs there
    assert screen.min_dist == again.min_dist and screen.feasible == again.feasible
    assert screen.min_dist >= eps  # clear of each other on the grid
    # z is one of the tried amplitudes' bends (about z: no plane normal in 2-D) ...
    tried = [f for f in _amplitudes(pieces, culled) if np.array_equal(var.perturbed_start(f, None, None), z)]
    assert tried, "not a bend the roundabout tries"
    # ... and every smaller one tried before it leaves a pair nearer than eps.
    for f in _amplitudes(pieces, culled):
        if f >= tried[0]:
            break
        zf = var.perturbed_start(f, None, None)
        assert grid.distances(zf, culled(zf)).least < eps


def _amplitudes(pieces, culled, axis=None):
    """The amplitudes the roundabout tries, in order (grown by the ratio still missing)."""
    eps, var, grid = pieces.problem.eps, pieces.var, pieces.grid
    fraction, out = ROUNDABOUT[0], []
    for _ in ROUNDABOUT:
        out.append(fraction)
        zf = var.perturbed_start(fraction, None, axis)
        least = grid.distances(zf, culled(zf)).least
        if least >= eps:
            break
        fraction *= min(4.0, max(1.25, 1.1 * eps / max(least, 1e-3 * eps)))
    return out


def test_a_chance_encounter_keeps_the_first_bend(make_pieces):
    """Not symmetric and no obstacle: the first amplitude only, even where it does not clear."""
    pieces, culled = _swap(make_pieces, eps=3.0)
    var = pieces.var
    z, pairs, screen = roundabout(pieces.problem, var, pieces.grid, culled, False, None)
    np.testing.assert_array_equal(z, var.perturbed_start(ROUNDABOUT[0], None, None))
    assert screen.min_dist < pieces.problem.eps  # the plain eps/4 bend does not clear this swap


def test_a_swap_in_a_tilted_plane_turns_about_its_normal(make_pieces):
    """3-D: a symmetric swap in the plane x + z = 0 is bent about that plane's normal, not about z."""
    a = 2 * np.pi * np.arange(4) / 4
    start = 5.0 * np.c_[np.cos(a), np.sin(a), -np.cos(a)] / np.array([np.sqrt(2), 1.0, np.sqrt(2)])
    pieces = make_pieces(frpqp.Problem(initial=start, final=-start, T=10.0, eps=1.0, K=6))
    culled = lambda z: near_pairs_of(scaled_series(pieces.problem, pieces.var.series(z)), 1.5)  # noqa: E731
    z, _, screen = roundabout(pieces.problem, pieces.var, pieces.grid, culled, True, None)
    assert screen.min_dist >= 1.0
    normal = plane_normal(pieces.problem.final.p - pieces.problem.initial.p)
    bends = [pieces.var.perturbed_start(f, None, normal) for f in _amplitudes(pieces, culled, normal)]
    assert np.array_equal(z, bends[-1])  # the first bend about the normal that clears
