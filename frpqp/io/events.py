"""Flight events as documents: what happens in a flight that replans (:mod:`frpqp.hybrid.events`).

An events document::

    {"format": "frpqp.events", "version": 1, "dim": 2, "events": [
        {"kind": "zone", "time": 10.0, "obstacle": {"kind": "cylinder", "center": [60, 62], "radius": 2}},
        {"kind": "leave", "time": 20.0, "vehicle": 2},
        {"kind": "formation", "time": 30.0, "final": [[0, 0], [10, 0]], "T": 20.0, "name": "wedge"},
        {"kind": "off-plan", "time": 0.0, "tolerance": 0.5}]}

``T`` and ``name`` of a formation event are optional (null: the time the leg had left), as is
the ``time`` of an off-plan event (0). Validated field by field (:class:`~frpqp.io.document.Doc`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..hybrid.events import FlightEvent, FormationCommanded, OffPlan, VehicleLeaves, ZoneAppears
from ..obstacles import obstacle_to_dict
from .document import VERSION, Doc, PathLike, json_type, read_document, tolist, write_json_atomic
from .problems import geometry_body

__all__ = ["events_to_dict", "events_from_dict", "load_events", "dump_events", "EVENTS_FORMAT"]

EVENTS_FORMAT = "frpqp.events"


def _event_to_dict(e: FlightEvent) -> dict[str, Any]:
    if isinstance(e, ZoneAppears):
        return {"kind": "zone", "time": e.time, "obstacle": obstacle_to_dict(e.obstacle)}
    if isinstance(e, VehicleLeaves):
        return {"kind": "leave", "time": e.time, "vehicle": e.vehicle}
    if isinstance(e, FormationCommanded):
        return {"kind": "formation", "time": e.time, "final": tolist(e.final), "T": e.T, "name": e.name}
    return {"kind": "off-plan", "time": e.time, "tolerance": e.tolerance}


def events_to_dict(events: Sequence[FlightEvent], dim: int) -> dict[str, Any]:
    """An events document of ``events`` in ``dim`` axes.

    Parameters
    ----------
    events : sequence of FlightEvent
    dim : int
        Axes of the positions in the events.

    Returns
    -------
    dict
        JSON-ready.
    """
    return {"format": EVENTS_FORMAT, "version": VERSION, "dim": int(dim), "events": [_event_to_dict(e) for e in events]}


def events_from_dict(doc: Mapping[str, Any], source: str | None = None) -> list[FlightEvent]:
    """Validate an events document and build its events (in the document's order).

    Parameters
    ----------
    doc : dict
        A decoded events document.
    source : str or None
        The file it came from, for messages.

    Returns
    -------
    list of FlightEvent
    """
    ctx = Doc(source)
    d = ctx.fields(dict(doc) if isinstance(doc, Mapping) else doc, "$", ("format", "version", "dim", "events"))
    ctx.header(d, EVENTS_FORMAT)
    dim = ctx.integer(d["dim"], "$.dim", minimum=1)
    raw = d["events"]
    if not isinstance(raw, list):
        raise ctx.fail("$.events", f"expected an array, got {json_type(raw)}")
    out: list[FlightEvent] = []
    for k, e in enumerate(raw):
        path = f"$.events[{k}]"
        kind = ctx.obj(e, path).get("kind")
        if kind == "zone":
            f = ctx.fields(e, path, ("kind", "time", "obstacle"))
            _, (obstacle,) = geometry_body({"obstacles": [f["obstacle"]]}, ctx, path, dim)
            out.append(ZoneAppears(_time(ctx, f, path), obstacle))
        elif kind == "leave":
            f = ctx.fields(e, path, ("kind", "time", "vehicle"))
            out.append(VehicleLeaves(_time(ctx, f, path), ctx.integer(f["vehicle"], f"{path}.vehicle", minimum=0)))
        elif kind == "formation":
            f = ctx.fields(e, path, ("kind", "time", "final"), ("T", "name"))
            final = ctx.array(f["final"], f"{path}.final", (None, dim))
            T = None if f.get("T") is None else ctx.number(f["T"], f"{path}.T", positive=True)
            name = "" if f.get("name") is None else ctx.string(f["name"], f"{path}.name")
            out.append(FormationCommanded(_time(ctx, f, path), final, T, name))
        elif kind == "off-plan":
            f = ctx.fields(e, path, ("kind", "tolerance"), ("time",))
            tol = ctx.number(f["tolerance"], f"{path}.tolerance", positive=True)
            out.append(OffPlan(tol, _time(ctx, f, path) if "time" in f else 0.0))
        else:
            raise ctx.fail(f"{path}.kind", f"expected one of ['formation', 'leave', 'off-plan', 'zone'], got {kind!r}")
    return out


def _time(ctx: Doc, f: Mapping[str, Any], path: str) -> float:
    t = ctx.number(f["time"], f"{path}.time")
    if t < 0:
        raise ctx.fail(f"{path}.time", f"expected seconds >= 0 of the flight, got {t:g}")
    return t


def load_events(path_or_dict: PathLike | Mapping[str, Any]) -> list[FlightEvent]:
    """Load an events document from a file (or a decoded dict).

    Parameters
    ----------
    path_or_dict : str or os.PathLike or dict
        A file, or a document already decoded.

    Returns
    -------
    list of FlightEvent
    """
    doc, source = read_document(path_or_dict)
    return events_from_dict(doc, source)


def dump_events(events: Sequence[FlightEvent], dim: int, path: PathLike) -> Path:
    """Write ``events`` as an events document, atomically; return the path.

    Parameters
    ----------
    events : sequence of FlightEvent
    dim : int
        Axes of the positions in the events.
    path : str or os.PathLike
        The file (its directory is made if missing).

    Returns
    -------
    pathlib.Path
        The file written.
    """
    return write_json_atomic(events_to_dict(events, dim), path)
