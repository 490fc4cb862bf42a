import numpy as np
import pytest

from frpqp.errors import InputError
from frpqp.hybrid.automaton import Channel, HybridAutomaton, async_step, keep_mode, reconf_mode, sync_step

FORMS = ["line", "diamond", "wedge"]
EDGES = [("line", "diamond"), ("diamond", "wedge"), ("wedge", "line")]


@pytest.fixture
def aut():
    return HybridAutomaton.build(FORMS, EDGES, 3, radius={"default": 1.0, "keep:line": [2.0, 1.0, 1.0]})


def test_modes_and_tables(aut):
    assert aut.modes == (
        "keep:line",
        "keep:diamond",
        "keep:wedge",
        "reconf:line->diamond",
        "reconf:diamond->wedge",
        "reconf:wedge->line",
    )
    assert keep_mode("a") == "keep:a" and reconf_mode("a", "b") == "reconf:a->b"
    assert aut.next_mode[0, 1] == 3 and aut.next_mode[0, 2] == -1
    assert aut.target[3] == 1 and aut.source[3] == 0
    np.testing.assert_array_equal(aut.radius[0], [2.0, 1.0, 1.0])
    assert ("keep:line", "goto:diamond", "reconf:line->diamond") in aut.transitions()
    assert ("reconf:line->diamond", "done", "keep:diamond") in aut.transitions()
    with pytest.raises(InputError, match="edges"):
        HybridAutomaton.build(FORMS, [("line", "hexagon")], 3)
    with pytest.raises(InputError, match="radius"):
        HybridAutomaton.build(FORMS, EDGES, 3, radius=-1.0)


def test_deltas(aut):
    modes = np.array([[0, 0, 0]])
    d = aut.deltas(modes, np.array([[1.9, 0.5, 1.0]]))
    np.testing.assert_array_equal(d, [[0, 0, -1]])  # open balls: 1.0 is outside radius 1.0
    np.testing.assert_array_equal(aut.deltas(modes, np.array([[1.9, 0.5, 0.1]]), shrink=0.1), [[-1, 0, 0]])


def test_sync_switching(aut):
    keep = np.array([0, 0, 0, 3, 3])
    cmd = np.array([-1, 1, 1, 1, 1])
    inside = np.array([[0, 0, 0], [0, 0, 0], [0, -1, 0], [3, 3, 3], [3, 3, 3]])
    finished = np.array([False, False, False, True, False])
    new, switched, blocked = sync_step(aut, keep, cmd, inside, finished)
    # no command: stay; command and all deltas: switch; a vehicle outside: held;
    # finished reconfiguration with its command: arrive; unfinished: stay (not held).
    np.testing.assert_array_equal(new, [0, 3, 0, 1, 3])
    np.testing.assert_array_equal(switched, [False, True, False, True, False])
    np.testing.assert_array_equal(blocked, [False, False, True, False, False])
    # A command with no edge from here is no event of this mode.
    new, switched, _ = sync_step(aut, np.array([0]), np.array([2]), np.zeros((1, 3), int), np.array([False]))
    assert not switched[0] and new[0] == 0


def test_channel_delay_loss_and_order():
    rng = np.random.default_rng(0)
    ch = Channel(1, 1, 2, (3, 3), 0.0, rng)
    for k in range(6):
        ch.send(k, np.array([[10 + k]]))
        ch.receive(k)
        if k < 3:
            assert np.all(ch.payload == -1)
        else:
            np.testing.assert_array_equal(ch.payload[0, 0], [10 + k - 3] * 2)
            assert np.all(ch.stamp == k - 3)
    lost = Channel(2, 2, 2, (0, 2), 1.0, np.random.default_rng(1))
    for k in range(20):
        lost.send(k, np.ones((2, 2), dtype=np.int64))
        lost.receive(k)
    assert np.all(lost.payload == -1)
    # Random delays: a late old message never replaces a newer one.
    jit = Channel(1, 1, 1, (0, 5), 0.3, np.random.default_rng(2))
    seen = []
    for k in range(200):
        jit.send(k, np.array([[k]]))
        jit.receive(k)
        seen.append(int(jit.payload[0, 0, 0]))
    assert all(b >= a for a, b in zip(seen, seen[1:], strict=False))
    assert seen[-1] >= 190
    with pytest.raises(InputError, match="loss"):
        Channel(1, 1, 1, (0, 1), 1.5, rng)


def test_async_switching(aut):
    modes = np.zeros((1, 3), dtype=np.int64)
    cmd = np.ones((1, 3), dtype=np.int64)
    own = np.zeros((1, 3), dtype=np.int64)
    peer_mode = np.zeros((1, 3, 3), dtype=np.int64)
    peer_delta = np.zeros((1, 3, 3), dtype=np.int64)
    fresh = np.ones((1, 3, 3), dtype=bool)
    fin = np.zeros((1, 3), dtype=bool)
    new, sw, _ = async_step(aut, modes, cmd, own, peer_mode, peer_delta, fresh, fin)
    np.testing.assert_array_equal(new, [[3, 3, 3]])
    # Vehicle 0 has only a stale message from vehicle 2: it waits; the others go.
    stale = fresh.copy()
    stale[0, 0, 2] = False
    new, sw, blocked = async_step(aut, modes, cmd, own, peer_mode, peer_delta, stale, fin)
    np.testing.assert_array_equal(new, [[0, 3, 3]])
    assert blocked[0, 0]
    # ... and follows once it hears that vehicle 2 has switched.
    peer_mode[0, 0, 2] = 3
    peer_delta[0, 0, 2] = 3
    new, _, _ = async_step(aut, new * 0, cmd, own, peer_mode, peer_delta, stale, fin)
    assert new[0, 0] == 3
    # Nobody switches while it is itself outside its ball.
    own_out = own.copy()
    own_out[0, 1] = -1
    new, _, _ = async_step(aut, modes, cmd, own_out, peer_mode * 0, peer_delta * 0, fresh, fin)
    assert new[0, 1] == 0
