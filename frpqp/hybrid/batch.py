"""Simulation batches: fly a library's formations through a command sequence, seed after seed.

:func:`fly` is the paper's experiment for any library: the formation graph plans the
commanded sequence, the hybrid automaton switches on its guards, the group
controller time-scales every reconfiguration to the speed and acceleration limits,
and the vectorised simulator flies it, with wind and sensor noise, synchronously or
over a lossy, delayed channel. :func:`simulate_batch` runs :func:`fly` once per seed
through any :class:`concurrent.futures.Executor` (a process pool, a Dask cluster
through :func:`frpqp.executors.dask_executor`) and returns one :class:`RunSummary`
per seed, in seed order: the same seeds give the same summaries wherever they ran.
The library travels to the workers as the object it is (its arrays pickled by the executor).
"""

from __future__ import annotations

import inspect
from collections.abc import Sequence
from concurrent.futures import Executor
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError
from ..executors import map_tasks
from .automaton import HybridAutomaton
from .controller import ReferenceTable, time_scale
from .graph import FormationGraph
from .library import Library
from .simulator import HybridRun, simulate
from .tracking import Wind

__all__ = ["RunSummary", "fly", "summarise", "simulate_batch"]


@dataclass(frozen=True)
class RunSummary:
    """What one simulated run did.

    Attributes
    ----------
    seed : int
        Seed of its gusts, noise and channel.
    status : str
        ``"completed"``, ``"stopped"`` or ``"timeout"``.
    duration : float
        Simulated time until the run ended (s).
    modes : tuple of str
        Group modes visited, in order.
    switch_times : tuple of float
        Time of every group mode switch (s).
    max_error : tuple of float
        Largest distance of every vehicle to its reference (m).
    violations : int
        Invariant violations logged.
    """

    seed: int
    status: str
    duration: float
    modes: tuple[str, ...]
    switch_times: tuple[float, ...]
    max_error: tuple[float, ...]
    violations: int

    def to_json(self) -> dict[str, Any]:
        """Plain-data form (for JSON output)."""
        return {
            "seed": self.seed,
            "status": self.status,
            "duration": self.duration,
            "modes": list(self.modes),
            "switch_times": list(self.switch_times),
            "max_error": list(self.max_error),
            "violations": self.violations,
        }


def fly(
    library: Library,
    sequence: Sequence[str],
    *,
    center: ArrayLike | None = None,
    v_max: float | None = None,
    a_max: float | None = None,
    wind: Sequence[Wind] = (),
    noise: ArrayLike = 0.0,
    communication: str = "sync",
    delay: tuple[float, float] = (0.04, 0.2),
    loss: float = 0.2,
    radius: float | ArrayLike | None = None,
    omega_n: ArrayLike = 10 * np.pi,
    eta: ArrayLike = 0.7,
    dt: float = 0.02,
    hold: float = 5.0,
    timeout: float = 30.0,
    runs: int = 1,
    seed: int | None = 0,
) -> HybridRun:
    """Fly ``sequence`` (formations, the first kept at t = 0) with the library's reconfigurations.

    Parameters
    ----------
    library : Library
        The reconfigurations; commands to a formation that is not adjacent follow the
        cheapest path of its graph.
    sequence : sequence of str
        Formations, the first the initial one; at least two.
    center : array_like, shape (D,), optional
        Group center (default: the library's ``params["center"]``, else the origin).
    v_max, a_max : float, optional
        Limits the controller's time scale keeps (default: the library's; with
        neither, every reconfiguration is flown at tau = 1).
    wind : sequence of Wind
        Disturbances.
    noise : float or array_like (N,)
        Sensor noise standard deviation (m, m/s).
    communication, delay, loss
        See :func:`frpqp.hybrid.simulator.simulate`.
    radius : float or array_like (N,), optional
        Ball radii of guards and invariants (default ``eps / 4``).
    omega_n, eta, dt, hold, timeout, runs, seed
        See :func:`frpqp.hybrid.simulator.simulate`.

    Returns
    -------
    HybridRun
    """
    if isinstance(sequence, str) or len(sequence) < 2:
        raise InputError(f"sequence: expected at least two formation names, got {sequence!r}")
    for name in sequence:
        if name not in library.formations:
            raise InputError(f"sequence: unknown formation {name!r}; the library has {list(library.formations)}")
    params = library.params
    v_max = params.get("v_max") if v_max is None else v_max
    a_max = params.get("a_max") if a_max is None else a_max
    graph = FormationGraph(library)
    steps = graph.plan(sequence[0], list(sequence[1:]))
    names = list(library.formations)
    edges = list(graph.edges)
    if not edges:
        raise InputError("library: no certified reconfiguration to fly")
    n, d = library.formations[names[0]].offsets.shape
    automaton = HybridAutomaton.build(names, edges, n, radius=float(params["eps"]) / 4 if radius is None else radius)
    if v_max is not None or a_max is not None:  # either limit alone scales the flights too
        taus = [time_scale(library.entries[e], v_max, a_max) for e in edges]
    else:
        taus = [1.0] * len(edges)
    coeffs = [library.formations[f].offsets[:, :, None] for f in names]
    coeffs += [library.entries[e].pos_coeffs for e in edges]
    durations = [0.0] * len(names) + [library.entries[e].T for e in edges]
    table = ReferenceTable(coeffs, durations, [1.0] * len(names) + taus)
    if center is None:
        center = np.zeros(d) if params.get("center") is None else params["center"]
    return simulate(
        automaton,
        table,
        initial=sequence[0],
        commands=steps,
        center=center,
        dt=dt,
        omega_n=omega_n,
        eta=eta,
        wind=wind,
        noise=noise,
        communication=communication,
        delay=delay,
        loss=loss,
        hold=hold,
        timeout=timeout,
        runs=runs,
        seed=seed,
    )


def summarise(run: HybridRun, seeds: Sequence[int] | None = None) -> list[RunSummary]:
    """One :class:`RunSummary` per run of ``run`` (``seeds`` labels them; default 0, 1, ...).

    Parameters
    ----------
    run : HybridRun
        A simulation of one or more runs.
    seeds : sequence of int, optional
        The label of each run (default 0, 1, ...).
    """
    runs = run.actual.shape[1]
    labels = list(range(runs)) if seeds is None else list(seeds)
    err = np.linalg.norm(run.actual - run.desired, axis=-1)  # (M, R, N)
    out = []
    for r in range(runs):
        ends = [e.time for e in run.log if e.run == r and e.kind in ("completed", "stopped")]
        out.append(
            RunSummary(
                seed=int(labels[r]),
                status=run.status[r],
                duration=float(ends[0]) if ends else float(run.t[-1]),
                modes=tuple(run.modes(r)),
                switch_times=tuple(float(s[0]) for s in run.switches(r)),
                max_error=tuple(float(x) for x in err[:, r].max(axis=0)),
                violations=sum(1 for e in run.log if e.run == r and e.kind == "invariant-violated"),
            )
        )
    return out


def _fly_seed(seed: int, library: Library, sequence: list[str], options: dict[str, Any]) -> dict[str, Any]:
    # Runs in a worker: fly one seed, send plain data back.

    opts = dict(options)
    winds = [Wind(**w) for w in opts.pop("wind", [])]
    run = fly(library, sequence, wind=winds, seed=seed, **opts)
    return summarise(run, [seed])[0].to_json()


def simulate_batch(
    library: Library,
    sequence: Sequence[str],
    seeds: Sequence[int],
    *,
    executor: Executor | None = None,
    progress: bool | None = None,
    wind: Sequence[Wind] = (),
    **options: Any,
) -> list[RunSummary]:
    """Fly ``sequence`` once per seed, through ``executor`` (inline when ``None``).

    Parameters
    ----------
    library : Library
    sequence : sequence of str
        As for :func:`fly`.
    seeds : sequence of int
        One run per seed.
    executor : concurrent.futures.Executor, optional
        A process pool, ``distributed.Client.get_executor()``, ...
    progress : bool or None
        Progress bar on stderr (``None``: only on a terminal).
    wind : sequence of Wind
        Disturbances.
    **options
        Any other keyword of :func:`fly` (plain values: numbers, strings, lists).

    Returns
    -------
    list of RunSummary
        In the order of ``seeds``.
    """
    seed_list = [int(s) for s in seeds]
    if not seed_list:
        raise InputError("seeds: expected at least one seed")
    if "seed" in options or "runs" in options:
        raise InputError("seeds: give the seeds as `seeds`, one run each (not seed= or runs=)")
    takes = [name for name in inspect.signature(fly).parameters if name not in ("library", "sequence", "wind")]
    unknown = sorted(set(options) - set(takes))
    if unknown:  # refused here, not in a worker process
        raise TypeError(f"simulate_batch() got unexpected keyword argument(s) {unknown}; the others go to fly: {takes}")
    plain = dict(options)
    plain["wind"] = [
        {
            "vehicles": list(w.vehicles),
            "mean": w.mean.tolist(),
            "gust": w.gust,
            "gust_time": w.gust_time,
            "start": w.start,
            "stop": w.stop,
        }
        for w in wind
    ]
    fn = partial(_fly_seed, library=library, sequence=list(sequence), options=plain)
    results = map_tasks(fn, seed_list, executor=executor, progress=progress, desc="simulate")
    return [
        RunSummary(
            **{
                **r,
                "modes": tuple(r["modes"]),
                "switch_times": tuple(r["switch_times"]),
                "max_error": tuple(r["max_error"]),
            }
        )
        for r in results
    ]
