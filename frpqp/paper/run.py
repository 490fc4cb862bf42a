"""The paper's experiment: line -> diamond -> wedge -> rectangle -> line.

One real helicopter (UAV1, vehicle 0) flies in wind with its own, slow position loop
(omega_n = 1 rad/s: a helicopter's position loop, so that wind shows in its track as
in the paper's Figure 5); three virtual ones (UAV2-4) track with the paper's PD gains
(eta = 0.7, omega_n = 10 pi) and stay on their references. The group center is the
paper's (stationary). Each reconfiguration is the certified FRP solution, executed
with the exact time scale that keeps v_max and a_max (:func:`frpqp.time_scale`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..arrays import Array
from ..errors import InputError
from ..hybrid.automaton import HybridAutomaton
from ..hybrid.controller import ReferenceTable, time_scale
from ..hybrid.events import FlightEvent
from ..hybrid.graph import FormationGraph
from ..hybrid.inflight import InflightRun, simulate_inflight
from ..hybrid.legs import library_legs
from ..hybrid.library import Library, build_library
from ..hybrid.simulator import Event, HybridRun, simulate
from ..hybrid.tracking import Wind
from . import instance as paper

__all__ = ["ExperimentRecord", "experiment", "paper_library", "REAL_OMEGA_N", "BALL_RADIUS"]


#: Position-loop bandwidth (rad/s) of the real helicopter.
REAL_OMEGA_N = 1.0
#: Ball radii eps_ji (m) of guards and invariants: UAV1 (real, in wind), UAV2-4 (virtual).
BALL_RADIUS = (2.5, 0.05, 0.05, 0.05)


@dataclass(frozen=True, eq=False)
class ExperimentRecord:
    """What one run of the experiment produced.

    Attributes
    ----------
    t : ndarray, shape (M,)
        Times (s).
    desired, actual : ndarray, shape (M, N, D)
        Reference and true positions (absolute, metres).
    switches : list of (float, str, str)
        Group mode switches (time, from_mode, to_mode).
    modes : list of str
        Modes visited, in order (``"keep:line"``, ``"reconf:line->diamond"``, ...).
    log : list of Event
        Every command, switch, held transition and invariant violation.
    status : str
        ``"completed"``, ``"stopped"`` (with a logged reason) or ``"timeout"``.
    vehicle_modes : ndarray of int, shape (M, N)
        Mode index of every vehicle at every step.
    taus : dict of (str, str) to float
        Time scale of each reconfiguration flown.
    library : Library
        The reconfigurations.
    automaton : HybridAutomaton
    communication : str
        ``"sync"`` or ``"async"``.
    """

    t: Array
    desired: Array
    actual: Array
    switches: list[tuple[float, str, str]]
    modes: list[str]
    log: list[Event]
    status: str
    vehicle_modes: NDArray[np.int64] = field(repr=False)
    taus: dict[tuple[str, str], float] = field(repr=False)
    library: Library = field(repr=False)
    automaton: HybridAutomaton = field(repr=False)
    communication: str = "sync"


def paper_library(pairs: list[tuple[str, str]] | None = None, **kwargs: object) -> Library:
    """Build the library of the paper's formations (default: the experiment's four edges).

    Parameters
    ----------
    pairs : list of (str, str), optional
        Edges; ``None`` gives :func:`frpqp.paper.reconfigurations`.
    **kwargs
        Passed to :func:`frpqp.hybrid.library.build_library` (``store``, ``workers``, ``executor``, ...).
    """
    opts: dict[str, object] = {"workers": 1}
    opts.update(kwargs)
    return build_library(
        paper.formation_set(),
        paper.reconfigurations() if pairs is None else pairs,
        T=paper.T,
        eps=paper.eps,
        K=paper.K,
        center=paper.center,
        regions=[paper.region],
        **opts,  # type: ignore[arg-type]
    )


def experiment(
    seed: int = 0,
    wind: bool = True,
    communication: str = "sync",
    *,
    dt: float = 0.02,
    library: Library | None = None,
    hold: float = 5.0,
    winds: list[Wind] | None = None,
    delay: tuple[float, float] = (0.04, 0.2),
    loss: float = 0.2,
    timeout: float = 30.0,
    noise: float = 0.02,
    events: list[FlightEvent] | None = None,
    replan_hz: float | None = None,
    replan: bool = True,
    replan_from: str = "measured",
    deadline: float | None = None,
) -> ExperimentRecord | InflightRun:
    """Run the paper's four reconfigurations with UAV1 in wind and UAV2-4 virtual.

    With ``events`` or ``replan_hz``, the flight replans in the air
    (:func:`frpqp.hybrid.inflight.simulate_inflight`): the four reconfigurations are its legs
    (shifted by the center, time-scaled to the limits), replanned at ``replan_hz`` (10 by default)
    and after every event, and the result is an :class:`~frpqp.hybrid.inflight.InflightRun`.

    Parameters
    ----------
    seed : int
        Seed of the gusts, sensor noise and channel.
    wind : bool
        Wind on UAV1 (mean 0.15 m/s^2 east, -0.1 north, gusts 0.2 m/s^2 over 3 s).
    communication : {"sync", "async"}
        One group automaton, or one automaton per vehicle exchanging deltas and
        commands over a channel with ``delay`` and ``loss``.
    dt : float
        Simulation step and set-point period (s).
    library : Library, optional
        Reconfigurations to use (default: :func:`paper_library`). Commands to a
        formation that is not adjacent follow the cheapest path of its graph.
    hold : float
        Time kept in each formation before the next command (s).
    winds : list of Wind, optional
        Replace the default wind (``wind`` is then ignored).
    delay, loss, timeout
        See :func:`frpqp.hybrid.simulator.simulate`.
    noise : float
        Standard deviation of UAV1's position and velocity sensors (m, m/s).
    events : list of ZoneAppears, VehicleLeaves, FormationCommanded, OffPlan, optional
        What happens in flight (:mod:`frpqp.hybrid.events`).
    replan_hz, replan, replan_from, deadline
        See :func:`frpqp.hybrid.inflight.simulate_inflight`.

    Returns
    -------
    ExperimentRecord, or InflightRun with events or replan_hz
    """
    if communication not in ("sync", "async"):
        raise InputError(f"communication: expected 'sync' or 'async', got {communication!r}")
    lib = paper_library() if library is None else library
    if winds is None:
        winds = [Wind((0,), np.array([0.15, -0.1]), gust=0.2, gust_time=3.0)] if wind else []
    if events is not None or replan_hz is not None:
        return _inflight(
            lib, winds, events or [], replan_hz or 10.0, replan, replan_from, deadline, dt, hold, noise, seed
        )
    graph = FormationGraph(lib)
    start = paper.sequence[0]
    steps = graph.plan(start, paper.sequence[1:])
    names = list(lib.formations)
    edges = list(graph.edges)
    n = lib.entries[edges[0]].n_vehicles
    automaton = HybridAutomaton.build(names, edges, n, radius=np.asarray(BALL_RADIUS))
    taus = {e: time_scale(lib.entries[e], paper.v_max, paper.a_max) for e in edges}
    coeffs = [lib.formations[f].offsets[:, :, None] for f in names]
    coeffs += [lib.entries[e].pos_coeffs for e in edges]
    durations = [0.0] * len(names) + [lib.entries[e].T for e in edges]
    table = ReferenceTable(coeffs, durations, [1.0] * len(names) + [taus[e] for e in edges])
    omega, noise_std, a_limit = _vehicles(n, noise)
    run: HybridRun = simulate(
        automaton,
        table,
        initial=start,
        commands=steps,
        center=paper.center,
        dt=dt,
        omega_n=omega,
        eta=paper.eta,
        a_max=a_limit,
        wind=winds,
        noise=noise_std,
        communication=communication,
        delay=delay,
        loss=loss,
        hold=hold,
        timeout=timeout,
        seed=seed,
    )
    return ExperimentRecord(
        t=run.t,
        desired=run.desired[:, 0],
        actual=run.actual[:, 0],
        switches=run.switches(0),
        modes=run.modes(0),
        log=[e for e in run.log if e.run == 0],
        status=run.status[0],
        vehicle_modes=run.vehicle_modes[:, 0],
        taus={e: taus[e] for e in edges},
        library=lib,
        automaton=automaton,
        communication=communication,
    )


def _vehicles(n: int, noise: float) -> tuple[Array, Array, Array]:
    """UAV1's slow loop, sensor noise and actuator limit; the virtual vehicles' paper gains."""
    omega = np.full(n, paper.omega_n)
    omega[0] = REAL_OMEGA_N
    noise_std = np.zeros(n)
    noise_std[0] = noise
    a_limit = np.full(n, np.inf)
    a_limit[0] = 4.0 * paper.a_max  # the real vehicle's actuators; the virtual ones have none
    return omega, noise_std, a_limit


def _inflight(
    lib: Library,
    winds: list[Wind],
    events: list[FlightEvent],
    replan_hz: float,
    replan: bool,
    replan_from: str,
    deadline: float | None,
    dt: float,
    hold: float,
    noise: float,
    seed: int,
) -> InflightRun:
    """The experiment flown leg by leg, replanning in the air."""
    legs, modes = library_legs(lib, paper.sequence, center=paper.center, v_max=paper.v_max, a_max=paper.a_max)
    omega, noise_std, a_limit = _vehicles(legs[0].n_vehicles, noise)
    return simulate_inflight(
        legs,
        events,
        replan_hz=replan_hz,
        replan=replan,
        replan_from=replan_from,
        deadline=deadline,
        dt=dt,
        hold=hold,
        omega_n=omega,
        eta=paper.eta,
        a_max=a_limit,
        wind=winds,
        noise=noise_std,
        modes=modes,
        seed=seed,
    )
