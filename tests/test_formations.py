import numpy as np
import pytest

from frpqp import paper
from frpqp.errors import InputError, ShapeError
from frpqp.hybrid.formations import (
    Formation,
    circle,
    diamond,
    grid,
    line,
    rectangle,
    sphere,
    wedge,
)

GENERATORS = [line, wedge, circle, diamond, grid, rectangle]


@pytest.mark.parametrize("gen", GENERATORS)
@pytest.mark.parametrize("n", [1, 2, 3, 4, 7, 16, 50])
@pytest.mark.parametrize("spacing", [0.3, 12.0])
def test_every_pair_at_least_spacing_apart(gen, n, spacing):
    f = gen(n, spacing)
    assert f.offsets.shape == (n, 2)
    assert f.min_separation() >= spacing
    if n > 1 and gen is not wedge:  # the nearest pair sits exactly at the spacing
        assert f.min_separation() == pytest.approx(spacing, rel=1e-9)
    np.testing.assert_allclose(f.offsets.mean(axis=0), 0.0, atol=1e-9 * spacing * n)


@pytest.mark.parametrize("n", [1, 2, 5, 40, 300])
def test_sphere(n):
    f = sphere(n, 2.5)
    assert f.dimension == 3 and f.n_vehicles == n
    assert f.min_separation() >= 2.5
    if n > 1:
        assert f.min_separation() == pytest.approx(2.5, rel=1e-9)


def test_planar_generators_in_3d():
    f = line(4, 2.0, dimension=3)
    assert f.offsets.shape == (4, 3) and np.all(f.offsets[:, 2] == 0)


def test_wedge_angle_checked():
    with pytest.raises(InputError, match="half_angle"):
        wedge(5, 1.0, half_angle=0.2)
    assert wedge(9, 1.0, half_angle=np.pi / 6).min_separation() >= 1.0


def test_diamond_of_four_is_top_left_bottom_right():
    off = diamond(4, np.sqrt(2)).offsets
    np.testing.assert_allclose(off, [[0, 1], [-1, 0], [0, -1], [1, 0]], atol=1e-12)


def test_formation_validation():
    with pytest.raises(ShapeError, match="offsets: expected shape"):
        Formation("a", [1.0, 2.0])
    with pytest.raises(InputError, match="name"):
        Formation("", [[0.0, 0.0]])
    with pytest.raises(InputError, match="name"):
        Formation("a->b", [[0.0, 0.0]])
    with pytest.raises(InputError, match="NaN"):
        Formation("a", [[np.nan, 0.0]])
    with pytest.raises(ShapeError, match="dimension"):
        Formation("a", [[0.0, 0.0]], dimension=3)
    with pytest.raises(InputError, match="spacing"):
        line(3, -1.0)
    with pytest.raises(InputError, match="n: expected"):
        grid(0, 1.0)


def test_formation_is_frozen_and_read_only():
    f = line(3, 1.0)
    with pytest.raises(AttributeError):
        f.name = "x"
    with pytest.raises(ValueError):
        f.offsets[0, 0] = 5.0
    np.testing.assert_allclose(f.positions([1.0, 2.0]), f.offsets + [1.0, 2.0])


def test_paper_formations():
    forms = paper.formation_set()
    assert list(forms) == ["line", "diamond", "wedge", "rectangle"]
    for name, f in forms.items():
        np.testing.assert_array_equal(f.offsets, paper.formations[name])
        assert f.min_separation() >= 12.0
