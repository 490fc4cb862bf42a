import dataclasses

import pytest

import frpqp
from frpqp import paper
from frpqp.hybrid.graph import FormationGraph, UnreachableError
from frpqp.hybrid.library import Library, build_library


@pytest.fixture(scope="module")
def base():
    return build_library(
        paper.formation_set(),
        [("line", "diamond")],
        workers=1,
        T=paper.T,
        eps=paper.eps,
        center=paper.center,
        regions=[paper.region],
    )


@dataclasses.dataclass(frozen=True)
class _Edge:
    """What the graph reads of an edge: its names, cost, duration and certificate."""

    start: str
    goal: str
    cost: float
    T: float
    certificate: frpqp.Certificate


def _library(base, weights, broken=()):
    """A library with the given edges, costs and durations (stand-ins carrying one solved edge's certificate)."""
    rec = base[("line", "diamond")]
    entries = {}
    for (a, b), (cost, T) in weights.items():
        cert = dataclasses.replace(rec.certificate, holds=(a, b) not in broken)
        entries[(a, b)] = _Edge(start=a, goal=b, cost=cost, T=T, certificate=cert)
    return Library(base.formations, base.params, entries, {})


def test_cheapest_path_for_a_non_adjacent_command(base):
    lib = _library(
        base,
        {
            ("line", "diamond"): (1.0, 30.0),
            ("diamond", "wedge"): (1.0, 30.0),
            ("line", "wedge"): (5.0, 10.0),
            ("wedge", "rectangle"): (0.0, 30.0),
        },
    )
    g = FormationGraph(lib)
    assert g.shortest_path("line", "wedge") == (["line", "diamond", "wedge"], 2.0)
    assert g.shortest_path("line", "rectangle") == (["line", "diamond", "wedge", "rectangle"], 2.0)
    assert FormationGraph(lib, "duration").shortest_path("line", "wedge") == (["line", "wedge"], 10.0)
    by_hops = FormationGraph(lib, lambda r: 1.0)
    assert by_hops.shortest_path("line", "wedge")[0] == ["line", "wedge"]
    assert g.shortest_path("line", "line") == (["line"], 0.0)
    assert g.plan("line", ["wedge", "rectangle"]) == ["diamond", "wedge", "rectangle"]
    assert g.neighbours("line") == ["diamond", "wedge"]


def test_uncertified_edges_are_left_out(base):
    lib = _library(
        base,
        {("line", "diamond"): (1.0, 30.0), ("diamond", "wedge"): (1.0, 30.0), ("line", "wedge"): (0.5, 30.0)},
        broken={("line", "wedge")},
    )
    assert FormationGraph(lib).shortest_path("line", "wedge")[0] == ["line", "diamond", "wedge"]


def test_unreachable_is_a_clear_error(base):
    lib = _library(base, {("line", "diamond"): (1.0, 30.0), ("wedge", "line"): (1.0, 30.0)})
    g = FormationGraph(lib)
    msg = r"from 'line' to 'wedge'; reachable from 'line': \['diamond'\]"
    with pytest.raises(UnreachableError, match=msg):
        g.shortest_path("line", "wedge")
    assert issubclass(UnreachableError, frpqp.FrpqpError) and issubclass(UnreachableError, ValueError)
    with pytest.raises(frpqp.InputError, match="unknown formation 'hexagon'"):
        g.shortest_path("line", "hexagon")
    with pytest.raises(frpqp.InputError, match="weight"):
        FormationGraph(lib, "speed")
