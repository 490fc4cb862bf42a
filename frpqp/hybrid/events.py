"""What changes in flight: a keep-out zone appears, a vehicle leaves, a formation is commanded, a vehicle is off plan.

The events of :func:`frpqp.hybrid.inflight.simulate_inflight` (and of the paper's experiment
with ``events=``). Each is a small frozen dataclass with the time it happens (seconds of the
flight); documents give them as dicts (:mod:`frpqp.io.events`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ..arrays import Array
from ..errors import InputError
from ..obstacles import Obstacle
from ..problem import _finite_array, _integer, _number

__all__ = ["ZoneAppears", "VehicleLeaves", "FormationCommanded", "OffPlan", "FlightEvent", "check_events"]


def _time(value: Any) -> float:
    t = _number(value, "time")
    if t < 0:
        raise InputError(f"time: expected seconds >= 0 of the flight, got {t:g}")
    return t


@dataclass(frozen=True, eq=False)
class ZoneAppears:
    """A keep-out zone (a :class:`frpqp.Sphere` or :class:`frpqp.Cylinder`) is known from ``time`` on.

    Parameters
    ----------
    time : float
        When it becomes known (s).
    obstacle : Sphere or Cylinder
        The zone.
    """

    time: float
    obstacle: Obstacle

    def __post_init__(self) -> None:
        object.__setattr__(self, "time", _time(self.time))
        if not isinstance(self.obstacle, Obstacle):
            raise InputError(f"obstacle: expected a frpqp.Sphere or frpqp.Cylinder, got {type(self.obstacle).__name__}")

    def describe(self) -> str:
        """For people."""
        return f"zone appears: {self.obstacle.describe()}"


@dataclass(frozen=True, eq=False)
class VehicleLeaves:
    """Vehicle ``vehicle`` leaves the group at ``time``; the others go on to the formation without it.

    Parameters
    ----------
    time : float
        When it leaves (s).
    vehicle : int
        Its index in the flight.
    """

    time: float
    vehicle: int

    def __post_init__(self) -> None:
        object.__setattr__(self, "time", _time(self.time))
        v = _integer(self.vehicle, "vehicle", "a vehicle index")
        if v < 0:
            raise InputError(f"vehicle: expected a vehicle index >= 0, got {v}")
        object.__setattr__(self, "vehicle", v)

    def describe(self) -> str:
        """For people."""
        return f"vehicle {self.vehicle} leaves"


@dataclass(frozen=True, eq=False)
class FormationCommanded:
    """A new formation is commanded at ``time``: the group goes to ``final`` (N, D) instead, within ``T`` s.

    ``final`` gives every vehicle of the flight (those that left are ignored); ``T`` defaults
    to the time the current reconfiguration has left. ``name`` is for the log.

    Parameters
    ----------
    time : float
        When the formation is commanded (s, flight time).
    final : ndarray, shape (N, D)
        The new goal of every vehicle of the flight.
    T : float, optional
        Seconds to reach it (default: what the current reconfiguration has left).
    name : str, default ""
        A name for the log.
    """

    time: float
    final: Array
    T: float | None = None
    name: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "time", _time(self.time))
        final = _finite_array(self.final, "final")
        if final.ndim != 2:
            raise InputError(f"final: expected positions of shape (N, D), got shape {final.shape}")
        object.__setattr__(self, "final", final)
        if self.T is not None:
            T = _number(self.T, "T")
            if not T > 0:
                raise InputError(f"T: expected a positive time to the new formation, got {T:g}")
            object.__setattr__(self, "T", T)

    def describe(self) -> str:
        """For people."""
        return f"formation {self.name or 'new'} commanded" + (f" within {self.T:g} s" if self.T else "")


@dataclass(frozen=True, eq=False)
class OffPlan:
    """From ``time`` on, a vehicle farther than ``tolerance`` (m) from its reference triggers a replan at once.

    Parameters
    ----------
    tolerance : float
        Distance (m) from the reference beyond which a vehicle is off plan.
    time : float, default 0.0
        From when (s) it is watched.
    """

    tolerance: float
    time: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "time", _time(self.time))
        tol = _number(self.tolerance, "tolerance")
        if not tol > 0:
            raise InputError(f"tolerance: expected a positive distance (m), got {tol:g}")
        object.__setattr__(self, "tolerance", tol)

    def describe(self) -> str:
        """For people."""
        return f"off-plan tolerance {self.tolerance:g} m"


FlightEvent = ZoneAppears | VehicleLeaves | FormationCommanded | OffPlan
"""Any event of a flight."""


def check_events(events: Any, n_vehicles: int, dim: int) -> tuple[FlightEvent, ...]:
    """The events sorted by time, each checked against a flight of ``n_vehicles`` in ``dim`` axes.

    Parameters
    ----------
    events : sequence of FlightEvent
        The events, in any order.
    n_vehicles : int
        Vehicles of the flight.
    dim : int
        Its dimension D.
    """
    out = []
    for k, e in enumerate(events or ()):
        if not isinstance(e, (ZoneAppears, VehicleLeaves, FormationCommanded, OffPlan)):
            raise InputError(
                f"events[{k}]: expected a ZoneAppears, VehicleLeaves, FormationCommanded or OffPlan, "
                f"got {type(e).__name__}"
            )
        try:
            if isinstance(e, ZoneAppears):
                e.obstacle.check_dim(dim)
            elif isinstance(e, VehicleLeaves) and e.vehicle >= n_vehicles:
                raise InputError(f"vehicle: expected an index in 0..{n_vehicles - 1}, got {e.vehicle}")
            elif isinstance(e, FormationCommanded) and e.final.shape != (n_vehicles, dim):
                raise InputError(f"final: expected shape ({n_vehicles}, {dim}), got {e.final.shape}")
        except InputError as exc:
            raise type(exc)(f"events[{k}]: {exc}") from None
        out.append(e)
    return tuple(sorted(out, key=lambda e: e.time))
