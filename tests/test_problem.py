"""frpqp/problem.py: Problem.replace validates what a change touches, and refuses what a new Problem refuses."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import frpqp
from frpqp.errors import SeparationError
from frpqp.problem import Problem, Region

_BASE = dict(
    initial=np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 4.0]]),
    final=np.array([[4.0, 4.0], [0.0, 4.0], [4.0, 0.0]]),
    T=10.0,
    eps=1.0,
    K=6,
    W=[1.0, 2.0, 3.0],
    v_max=5.0,
    regions=[(0, [-1.0, -1.0], [5.0, 5.0])],
    obstacles=[frpqp.Sphere([2.0, 2.0], 0.5)],
)

# Each change: valid, or refused with the error a new Problem raises.
_CHANGES = [
    dict(T=12.0),
    dict(T=-1.0),
    dict(T=1e10),
    dict(eps=0.5),
    dict(eps=3.9),  # the ends are 4 apart
    dict(eps=4.5),  # ... the initial one fails first
    dict(K=5),
    dict(K=3),
    dict(K=17),
    dict(K=6.5),
    dict(initial=np.array([[0.0, 0.5], [4.0, 0.0], [0.0, 4.0]])),
    dict(initial=np.array([[0.0, 0.0], [0.5, 0.0], [0.0, 4.0]])),  # too close
    dict(initial=np.array([[2.0, 2.2], [4.0, 0.0], [0.0, 4.0]])),  # inside the obstacle
    dict(initial=np.array([[-3.0, 0.0], [4.0, 0.0], [0.0, 4.0]])),  # outside vehicle 0's region
    dict(initial=np.array([[np.nan, 0.0], [4.0, 0.0], [0.0, 4.0]])),
    dict(initial=np.array([[2e12, 0.0], [4.0, 0.0], [0.0, 4.0]])),
    dict(initial=np.zeros((3, 3))),  # another D: the final one's shape
    dict(final=np.array([[4.0, 4.0], [0.0, 4.0], [3.5, 4.0]])),  # too close
    dict(final=np.array([[4.0, 4.0], [0.0, 4.0], [2.1, 2.1]])),  # inside the obstacle
    dict(final=np.array([[6.0, 4.0], [0.0, 4.0], [4.0, 0.0]])),  # outside vehicle 0's region
    dict(final=[[4.0, 4.0], [0.0, 4.0], [4.0, True]]),
    dict(initial=np.array([[0.0, 0.0], [4.0, 0.0]]), final=np.array([[4.0, 4.0], [0.0, 4.0]])),  # N: W's shape
    dict(initial=np.array([[0.0, 0.0], [4.0, 0.0]]), final=np.array([[4.0, 4.0], [0.0, 4.0]]), W=None, regions=None),
    dict(W=2.0),
    dict(W=[1.0, -1.0, 1.0]),
    dict(W=np.ones((3, 3))),
    dict(v_max=None),
    dict(v_max=0.0),
    dict(v_max="fast"),
    dict(a_max=2.0),
    dict(regions=None),
    dict(regions=[(2, [-1.0, -1.0], [1.0, 1.0])]),  # vehicle 2 starts at (0, 4)
    dict(regions=[(5, [-1.0, -1.0], [1.0, 1.0])]),
    dict(regions=[Region(1, [-1.0, -1.0], [5.0, 5.0])]),
    dict(samples=30),
    dict(samples=1),
    dict(ellipsoid=(1.0, 2.0)),
    dict(ellipsoid=(1.0, 0.1)),  # the ends 4 apart along y: 40 in this norm; along x 4
    dict(ellipsoid=(9.0, 1.0)),  # 4 / 9 along x < eps
    dict(ellipsoid=(1.0, 2.0, 3.0)),
    dict(obstacles=None),
    dict(obstacles=[frpqp.Sphere([0.2, 0.0], 0.5)]),  # the initial vehicle 0 inside it
    dict(obstacles=[frpqp.Sphere([4.0, 4.2], 0.5)]),  # the final vehicle 0 inside it
    dict(obstacles=[{"kind": "sphere", "center": [2.0, 2.0, 0.0], "radius": 0.5}]),
    dict(T=11.0, eps=0.8, initial=np.array([[0.0, 1.0], [4.0, 0.0], [0.0, 4.0]])),
]


def _equal(x: object, y: object) -> bool:
    """Equal values: arrays by dtype and entries, dataclasses (configurations, regions, obstacles) field by field."""
    if isinstance(x, np.ndarray):
        return isinstance(y, np.ndarray) and x.dtype == y.dtype and np.array_equal(x, y)
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return type(x) is type(y) and all(_equal(getattr(x, f.name), getattr(y, f.name)) for f in dataclasses.fields(x))
    if isinstance(x, tuple):
        return isinstance(y, tuple) and len(x) == len(y) and all(_equal(a, b) for a, b in zip(x, y, strict=True))
    return type(x) is type(y) and x == y


def _same(a: Problem, b: Problem) -> None:
    for f in dataclasses.fields(Problem):
        assert _equal(getattr(a, f.name), getattr(b, f.name)), f.name


@pytest.mark.parametrize("change", _CHANGES, ids=[",".join(c) + f"-{k}" for k, c in enumerate(_CHANGES)])
def test_replace_gives_what_a_new_problem_gives_or_its_error(change):
    base = Problem(**_BASE)
    try:
        want = dataclasses.replace(base, **change)
    except Exception as exc:  # noqa: BLE001 - the refusal is what is compared
        with pytest.raises(type(exc)) as got:
            base.replace(**change)
        assert str(got.value) == str(exc)
        return
    got = base.replace(**change)
    _same(got, want)
    assert got is not base and isinstance(got, Problem)
    _same(base, Problem(**_BASE))  # the original is unchanged


def test_replace_refuses_an_unknown_field_and_changes_nothing_else():
    base = Problem(**_BASE)
    with pytest.raises(TypeError, match="unknown field"):
        base.replace(duration=3.0)
    same = base.replace()
    _same(same, base)
    moved = base.replace(T=20.0)
    assert moved.initial is base.initial and moved.obstacles is base.obstacles  # untouched fields are shared
    assert moved.T == 20.0 and base.T == 10.0


def test_replace_checks_only_what_a_change_touches(monkeypatch):
    from frpqp import problem as problem_module

    base = Problem(**_BASE)
    seen = []
    real = problem_module.pairwise_min_distance
    monkeypatch.setattr(problem_module, "pairwise_min_distance", lambda p: seen.append(p.copy()) or real(p))
    base.replace(T=12.0, v_max=4.0)
    assert not seen  # neither configuration's separation can change
    new = np.array([[0.0, 0.5], [4.0, 0.0], [0.0, 4.0]])
    base.replace(initial=new)
    assert len(seen) == 1 and np.array_equal(seen[0], new)  # the new initial configuration alone
    seen.clear()
    base.replace(eps=0.9)
    assert not seen  # both ends against the new eps, from their closest pairs known already
    with pytest.raises(SeparationError):
        base.replace(eps=float(np.linalg.norm(base.initial.p[0] - base.initial.p[1])) * 1.01)
    scaled = base.replace(ellipsoid=(1.0, 2.0))
    assert len(seen) == 2  # another norm: both ends measured again
    inv = 1.0 / np.array([1.0, 2.0])
    assert scaled.closest_pair("initial") == problem_module.pairwise_min_distance(scaled.initial.p * inv)
