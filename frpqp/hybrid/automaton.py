"""The hybrid automaton H = (Q x X, Sigma, f, I, G) of a vehicle group.

Modes ``Q``: a keeping mode ``"keep:<formation>"`` per formation and a reconfiguration
mode ``"reconf:<a>-><b>"`` per library edge. Events ``Sigma``: commands, each naming
the formation the group is asked to take. Guards and invariants are products of open
balls ``B_ji`` of radius ``eps_ji`` around the reference of vehicle i in mode j;
vehicle i emits ``delta_i = j`` while its state is in ``B_ji`` (and -1 otherwise).

Transitions:

- ``keep:a -> reconf:a->b`` on command ``b`` when every delta equals ``keep:a``;
- ``reconf:a->b -> keep:b`` once the set point has reached the end of the stored
  trajectory, the command ``b`` still stands, and every delta equals ``reconf:a->b``.

Synchronous switching (:func:`sync_step`): one group automaton sees all deltas.
Asynchronous switching (:func:`async_step`): one automaton per vehicle, which
knows the others' deltas only from messages over a :class:`Channel` with delay and
loss. A vehicle outside its ball (an invariant violation) holds the group in its
mode until it is back; the simulator logs both moments.

Everything is vectorised over runs (and vehicles): modes are integer arrays.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..arrays import Array
from ..errors import InputError

__all__ = ["keep_mode", "reconf_mode", "HybridAutomaton", "Channel", "sync_step", "async_step"]

IntArray = NDArray[np.int64]


def keep_mode(formation: str) -> str:
    """Name of the keeping mode of ``formation``.

    Parameters
    ----------
    formation : str
        A formation's name.
    """
    return f"keep:{formation}"


def reconf_mode(start: str, goal: str) -> str:
    """Name of the reconfiguration mode of edge ``start -> goal``.

    Parameters
    ----------
    start, goal : str
        The formations of the edge.
    """
    return f"reconf:{start}->{goal}"


@dataclass(frozen=True, eq=False)
class HybridAutomaton:
    """Modes, events and transition tables of the group.

    Attributes
    ----------
    formations : tuple of str
        Formation names; keeping mode q = formation index q.
    edges : tuple of (str, str)
        Library edges; reconfiguration mode ``F + e`` for edge e.
    modes : tuple of str
        Mode names, keeping modes first.
    radius : ndarray, shape (Q, N)
        ``eps_ji``: ball radius of vehicle i in mode j (guards and invariants).
    next_mode : ndarray of int, shape (F, F)
        ``next_mode[a, b]``: the reconfiguration mode entered from ``keep:a`` on command b, or -1.
    source, target : ndarray of int, shape (Q,)
        Formation a mode starts from and ends in (equal for a keeping mode).
    """

    formations: tuple[str, ...]
    edges: tuple[tuple[str, str], ...]
    modes: tuple[str, ...]
    radius: Array
    next_mode: IntArray
    source: IntArray
    target: IntArray

    @classmethod
    def build(
        cls,
        formations: Sequence[str],
        edges: Sequence[tuple[str, str]],
        n_vehicles: int,
        radius: float | ArrayLike | Mapping[str, float | ArrayLike] = 1.0,
    ) -> HybridAutomaton:
        """Make the automaton of a formation set and its edges.

        Parameters
        ----------
        formations : sequence of str
            Formation names.
        edges : sequence of (str, str)
            Reconfigurations available (e.g. a library's pairs).
        n_vehicles : int
            N.
        radius : float, array_like (N,), or mapping of mode name to float or (N,)
            Ball radii ``eps_ji`` (> 0); a mapping gives them per mode and needs the
            key ``"default"`` for the modes it does not name.
        """
        forms = tuple(formations)
        if len(set(forms)) != len(forms) or not forms:
            raise InputError(f"formations: expected distinct names, got {list(forms)}")
        index = {f: k for k, f in enumerate(forms)}
        edge_list: list[tuple[str, str]] = []
        for a, b in edges:
            if a not in index or b not in index or a == b:
                raise InputError(f"edges: ({a!r}, {b!r}) is not an edge between two known formations")
            if (a, b) not in edge_list:
                edge_list.append((a, b))
        modes = tuple(keep_mode(f) for f in forms) + tuple(reconf_mode(a, b) for a, b in edge_list)
        f_count = len(forms)
        next_mode = np.full((f_count, f_count), -1, dtype=np.int64)
        source = np.arange(len(modes), dtype=np.int64)
        target = np.arange(len(modes), dtype=np.int64)
        for e, (a, b) in enumerate(edge_list):
            next_mode[index[a], index[b]] = f_count + e
            source[f_count + e] = index[a]
            target[f_count + e] = index[b]
        rad = np.empty((len(modes), n_vehicles))
        if isinstance(radius, Mapping):
            if "default" not in radius:
                raise InputError("radius: a mapping needs a 'default' entry")
            unknown = sorted(set(radius) - set(modes) - {"default"})
            if unknown:
                raise InputError(f"radius: unknown mode {unknown[0]!r}")
            for q, m in enumerate(modes):
                rad[q] = radius.get(m, radius["default"])
        else:
            rad[:] = np.asarray(radius, dtype=float)
        if not np.all(np.isfinite(rad)) or np.any(rad <= 0):
            raise InputError("radius: every ball radius must be positive and finite")
        rad.setflags(write=False)
        return cls(forms, tuple(edge_list), modes, rad, next_mode, source, target)

    @property
    def n_formations(self) -> int:
        """Number of formations F (= number of keeping modes)."""
        return len(self.formations)

    def mode_index(self, name: str) -> int:
        """Index of a mode given its name.

        Parameters
        ----------
        name : str
            A mode's name (:func:`keep_mode`, :func:`reconf_mode`).
        """
        try:
            return self.modes.index(name)
        except ValueError:
            raise InputError(f"mode: unknown mode {name!r}; known {list(self.modes)}") from None

    def formation_index(self, name: str) -> int:
        """Index of a formation (= of its keeping mode).

        Parameters
        ----------
        name : str
            A formation's name.
        """
        try:
            return self.formations.index(name)
        except ValueError:
            known = list(self.formations)
            raise InputError(f"formation: unknown formation {name!r}; known {known}") from None

    def transitions(self) -> list[tuple[str, str, str]]:
        """Every transition as (from mode, event, to mode); the event of an arrival is ``"done"``."""
        out = []
        for a, b in self.edges:
            out.append((keep_mode(a), f"goto:{b}", reconf_mode(a, b)))
            out.append((reconf_mode(a, b), "done", keep_mode(b)))
        return out

    def deltas(self, modes: IntArray, distance: Array, shrink: float = 0.0) -> IntArray:
        """delta_i: the mode index where vehicle i is inside its ball, else -1.

        Parameters
        ----------
        modes : ndarray of int, shape (R, N)
            Mode of every vehicle.
        distance : ndarray, shape (R, N)
            ``||x_i - reference_i||``.
        shrink : float
            Report only inside a ball shrunk by this fraction (a safety margin for
            messages that arrive late).
        """
        inside = distance < self.radius[modes, np.arange(modes.shape[1])] * (1.0 - shrink)
        return np.where(inside, modes, -1)

    def candidate(self, modes: IntArray, command: IntArray, finished: ArrayLike) -> IntArray:
        """Mode each automaton would switch to if its guard held, else -1.

        Parameters
        ----------
        modes : ndarray of int
            Current modes.
        command : ndarray of int, same shape
            Commanded formation index (-1: no command).
        finished : ndarray of bool, same shape
            Whether the set point of a reconfiguration mode has reached T.
        """
        f_count = self.n_formations
        keeping = modes < f_count
        has_cmd = command >= 0
        from_keep = np.where(
            keeping & has_cmd, self.next_mode[np.minimum(modes, f_count - 1), np.maximum(command, 0)], -1
        )
        arrive = ~keeping & np.asarray(finished, dtype=bool) & (command == self.target[modes])
        return np.where(keeping, from_keep, np.where(arrive, self.target[modes], -1))


def sync_step(
    automaton: HybridAutomaton, modes: IntArray, command: IntArray, deltas: IntArray, finished: ArrayLike
) -> tuple[IntArray, NDArray[np.bool_], NDArray[np.bool_]]:
    """One synchronous decision of the group automaton of every run.

    Parameters
    ----------
    automaton : HybridAutomaton
    modes : ndarray of int, shape (R,)
        Group mode per run.
    command : ndarray of int, shape (R,)
        Commanded formation per run (-1: none).
    deltas : ndarray of int, shape (R, N)
        delta_i of every vehicle (see :meth:`HybridAutomaton.deltas`).
    finished : ndarray of bool, shape (R,)
        Whether each run's set point has reached the end of its reconfiguration.

    Returns
    -------
    new_modes : ndarray of int, shape (R,)
    switched : ndarray of bool, shape (R,)
    blocked : ndarray of bool, shape (R,)
        A transition is enabled by the event but held by a vehicle outside its ball.
    """
    cand = automaton.candidate(modes, command, finished)
    agree = np.all(deltas == modes[:, None], axis=1)
    switched = (cand >= 0) & agree
    blocked = (cand >= 0) & ~agree
    return np.where(switched, cand, modes), switched, blocked


class Channel:
    """Broadcast messages from S senders to C receivers with random delay and loss, per run.

    Every message from sender s to receiver c is lost with probability ``loss`` and
    otherwise delivered after a delay drawn uniformly from ``delay`` (whole steps).
    A receiver keeps, per sender, the newest message it has received and its send step.

    Parameters
    ----------
    runs, senders, receivers : int
        Array sizes R, S, C.
    delay : (int, int)
        Smallest and largest delay in steps (0 delivers in the step it is sent).
    loss : float
        Probability in [0, 1] that one message is lost.
    rng : numpy.random.Generator
        Source of delays and losses.
    """

    def __init__(
        self,
        runs: int,
        senders: int,
        receivers: int,
        delay: tuple[int, int],
        loss: float,
        rng: np.random.Generator,
    ) -> None:
        lo, hi = int(delay[0]), int(delay[1])
        if lo < 0 or hi < lo:
            raise InputError(f"delay: expected 0 <= min <= max steps, got {delay}")
        if not 0.0 <= loss <= 1.0:
            raise InputError(f"loss: expected a probability in [0, 1], got {loss}")
        self.lo, self.hi, self.loss, self.rng = lo, hi, float(loss), rng
        self.depth = hi + 1
        shape = (runs, senders, receivers)
        self._slot_payload = np.full((self.depth,) + shape, -1, dtype=np.int64)
        self._slot_stamp = np.full((self.depth,) + shape, -1, dtype=np.int64)
        self.payload = np.full(shape, -1, dtype=np.int64)
        self.stamp = np.full(shape, -1, dtype=np.int64)
        self._grid = np.indices(shape)

    def send(self, step: int, payload: IntArray) -> None:
        """Broadcast ``payload`` (R, S) from every sender to every receiver at ``step``.

        Parameters
        ----------
        step : int
            The simulation step.
        payload : ndarray of int, shape (R, S)
            Each run's message of each sender.
        """
        shape = self.payload.shape
        delay = self.rng.integers(self.lo, self.hi + 1, size=shape)
        kept = self.rng.random(shape) >= self.loss
        slot = (step + delay) % self.depth
        r, s, c = (g[kept] for g in self._grid)
        self._slot_payload[slot[kept], r, s, c] = np.broadcast_to(payload[:, :, None], shape)[kept]
        self._slot_stamp[slot[kept], r, s, c] = step

    def receive(self, step: int) -> None:
        """Deliver the messages due at ``step`` (a newer message replaces an older one).

        Parameters
        ----------
        step : int
            The simulation step.
        """
        k = step % self.depth
        stamp = self._slot_stamp[k]
        newer = stamp > self.stamp
        self.payload = np.where(newer, self._slot_payload[k], self.payload)
        self.stamp = np.where(newer, stamp, self.stamp)
        self._slot_stamp[k] = -1


def async_step(
    automaton: HybridAutomaton,
    modes: IntArray,
    command: IntArray,
    own_delta: IntArray,
    peer_mode: IntArray,
    peer_delta: IntArray,
    peer_fresh: NDArray[np.bool_],
    finished: NDArray[np.bool_],
) -> tuple[IntArray, NDArray[np.bool_], NDArray[np.bool_]]:
    """One decision of every vehicle's own automaton, from what it knows.

    Vehicle i switches from mode q to q' when its guard holds locally (its own
    ``delta_i == q``) and, for every other vehicle j, the newest fresh message from j
    says ``delta_j == q``, or j already reports being in q' (j saw the guard hold).

    Parameters
    ----------
    automaton : HybridAutomaton
    modes : ndarray of int, shape (R, N)
        Local mode of every vehicle.
    command : ndarray of int, shape (R, N)
        Command as each vehicle last received it (-1: none).
    own_delta : ndarray of int, shape (R, N)
        delta_i measured by vehicle i itself.
    peer_mode, peer_delta : ndarray of int, shape (R, N, N)
        ``[r, i, j]``: mode and delta of j as vehicle i last heard (-1: nothing heard).
    peer_fresh : ndarray of bool, shape (R, N, N)
        Whether that message is recent enough to rely on.
    finished : ndarray of bool, shape (R, N)
        Whether each vehicle's set point has reached the end of its reconfiguration.

    Returns
    -------
    new_modes : ndarray of int, shape (R, N)
    switched, blocked : ndarray of bool, shape (R, N)
    """
    n = modes.shape[1]
    cand = automaton.candidate(modes, command, finished)
    ready_peer = peer_fresh & (peer_delta == modes[:, :, None])
    ahead_peer = (peer_mode == cand[:, :, None]) & (cand[:, :, None] >= 0)
    self_mask = np.eye(n, dtype=bool)[None]
    agree = np.all(ready_peer | ahead_peer | self_mask, axis=2) & (own_delta == modes)
    switched = (cand >= 0) & agree
    blocked = (cand >= 0) & ~agree
    return np.where(switched, cand, modes), switched, blocked
