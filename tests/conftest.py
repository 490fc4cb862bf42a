"""Shared test problems."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import pytest  # noqa: E402

import frpqp  # noqa: E402
from frpqp import paper  # noqa: E402


@pytest.fixture(scope="session")
def paper_solutions() -> dict[tuple[str, str], frpqp.Solution]:
    """The paper's four reconfigurations, solved once with the default backend."""
    return {(a, b): frpqp.solve_problem(paper.problem(a, b)) for a, b in paper.reconfigurations()}
