"""A replan's time budget (frpqp.hybrid.budget): one key, measured times, estimates for sizes never measured."""

import numpy as np
import pytest

import frpqp
from frpqp.hybrid import budget
from frpqp.hybrid.rest import rest_problem


@pytest.fixture(scope="module")
def plan():
    return frpqp.solve_problem(frpqp.paper.problem("line", "diamond"))


@pytest.fixture
def times(monkeypatch):
    table = {}
    monkeypatch.setattr(budget, "_TIMES", table)
    return table


def _problem(plan, state=None, zones=(), rows=None):
    rows = np.arange(plan.n_vehicles) if rows is None else np.asarray(rows)
    return rest_problem(plan, 8.0, rows, state, None, None, zones)[0]


def test_the_key_tells_zones_and_rest_apart(plan):
    moving = _problem(plan)
    rest = _problem(plan, frpqp.Configuration(plan.position(8.0)))
    zoned = _problem(plan, zones=[frpqp.Cylinder([0.0, -50.0], 1.0)])
    assert budget.size(moving) == (4, 2, plan.problem.K, False, False)
    assert budget.size(rest)[3:] == (False, True)
    assert budget.size(zoned)[3:] == (True, False)


def test_an_estimate_is_the_size_s_own_then_its_like_then_the_nearest_scaled(plan, times):
    moving = _problem(plan)
    zoned = _problem(plan, zones=[frpqp.Cylinder([0.0, -50.0], 1.0)])
    two = _problem(plan, rows=[0, 1])
    assert budget.estimate("brake", moving) is None  # nothing of the kind measured
    budget.record("brake", moving, 0.004)
    budget.record("certify", two, 0.001)
    assert budget.measured("brake", moving) == budget.estimate("brake", moving) == 0.004
    assert budget.measured("brake", zoned) is None
    assert budget.estimate("brake", zoned) == 0.004  # the same vehicles, axes and K: the largest of them
    budget.record("brake", _problem(plan, frpqp.Configuration(plan.position(8.0))), 0.009)
    assert budget.estimate("brake", zoned) == 0.009
    assert budget.estimate("brake", moving) == 0.004  # its own first
    # another number of vehicles: the nearest measured, scaled by max(r, r**2)
    assert budget.estimate("certify", moving) == pytest.approx(0.001 * 4.0)  # 2 -> 4 vehicles: r = 2
    assert budget.estimate("brake", two) == pytest.approx(0.009 * 0.5)  # 4 -> 2 vehicles: r = 1/2
    assert budget.estimate("screen", two) is None
