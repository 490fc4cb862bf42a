"""The records of a flight that replans (:func:`frpqp.hybrid.inflight.simulate_inflight`): its replans and its run."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..arrays import Array
from ..obstacles import Obstacle
from .simulator import Event

__all__ = ["ReplanRecord", "InflightRun"]


@dataclass(frozen=True)
class ReplanRecord:
    """One replan of a flight.

    Attributes
    ----------
    time : float
        Flight time (s).
    latency : float
        Wall time of the replan (s).
    status : str
        ``"kept"``, ``"replanned"``, ``"fallback"``, or ``"failed"`` (not even a brake and hold
        certified, or the state admits no plan; the reference stays).
    trigger : str
        ``"rate"``, ``"event"``, ``"off-plan"`` or ``"leg"`` (the start of a leg).
    min_separation, clearance, cost : float
        Of the certified solution (nan when failed; clearance inf without zones).
    reason : str
        For people.
    deadline : float
        The replan's deadline (s; inf without one): ``latency - deadline`` is what it overran by.
    """

    time: float
    latency: float
    status: str
    trigger: str
    min_separation: float
    clearance: float
    cost: float
    reason: str
    deadline: float = np.inf


@dataclass(frozen=True, eq=False)
class InflightRun:
    """Result of :func:`simulate_inflight`.

    Attributes
    ----------
    t : ndarray, shape (M,)
    desired, actual : ndarray, shape (M, N, D)
        Reference and true positions (nan once a vehicle has left).
    separation : ndarray, shape (M,)
        Flown minimum separation over the vehicles still there (in the ellipsoid's norm).
    clearance : ndarray, shape (M,)
        Flown minimum over vehicles and appeared zones of distance - radius (inf before any zone).
    replans : list of ReplanRecord
    log : list of Event
        Events, switches, replans and incursions, for people.
    zones : list of (float, Obstacle)
        The zones that appeared, and when.
    eps : float
    incursions : int
        How many times a vehicle entered a zone that had appeared.
    tracking_error : float
        Largest distance of a vehicle from its reference (m).
    """

    t: Array
    desired: Array
    actual: Array
    separation: Array
    clearance: Array
    replans: list[ReplanRecord]
    log: list[Event]
    zones: list[tuple[float, Obstacle]]
    eps: float
    incursions: int
    tracking_error: float

    @property
    def min_separation(self) -> float:
        """Flown minimum separation over the whole flight."""
        return float(np.min(self.separation))

    @property
    def min_clearance(self) -> float:
        """Flown minimum clearance to the appeared zones (inf without zones)."""
        return float(np.min(self.clearance))

    @property
    def tracking_bound(self) -> float:
        """Twice the largest tracking error: how far below the planned separation two vehicles can fly."""
        return 2.0 * self.tracking_error

    def latencies(self) -> Array:
        """Replan latencies (s)."""
        return np.array([r.latency for r in self.replans])

    def statuses(self) -> dict[str, int]:
        """How many replans had each status."""
        out: dict[str, int] = {}
        for r in self.replans:
            out[r.status] = out.get(r.status, 0) + 1
        return out
