"""Reconfiguration library: FRP solutions between ordered pairs of formations, computed off line.

A library is built once (in parallel through any :class:`concurrent.futures.Executor`),
stored as one JSON document, and loaded with validation by the group controller and
the formation graph. Nothing is ever pickled.

Trajectories are stored *relative to the group center*: edge ``a -> b`` solves the FRP
from the offsets of ``a`` to the offsets of ``b``; a region given in absolute
coordinates around ``center`` is shifted into that frame before solving (FRP is
invariant under translation), and the controller adds the (possibly moving) group
center back.

File schema (``"format": "frpqp.library"``, ``"version": 1``)::

    {"format": "frpqp.library", "version": 1,
     "params": {"T": 30.0, "eps": 10.0, "K": 4,
                "W": null | [[w_id, ...], ...],          # (N, D) weights, null = identity
                "a_max": null | number, "v_max": null | number,
                "center": null | [x, y],                 # the frame of "regions"
                "regions": [{"vehicle": 0, "lower": [..], "upper": [..]}],   # absolute
                "backend": "osqp", "tol": 1e-06, "max_iter": 100},
     "formations": {"line": [[x, y], ...], ...},          # offsets (N, D), in build order
     "edges": [                                           # sorted by (from, to) formation order
        {"from": "line", "to": "diamond", "status": "ok",
         "T": 30.0, "cost": 0.123,
         "accel_coeffs": [[[a_0, ..., a_K], ...], ...],  # (N, D, K+1), ascending powers of t (s)
         "pos_coeffs":   [[[p_0, ..., p_K+2], ...], ...],  # (N, D, K+3), relative to the center
         "certificate": {"min_separation": .., "pair": [i, j], "time": .., "max_speed": .., ...,
                         "holds": true},                  # every field of frpqp.certificate.Certificate;
                                                          # non-finite numbers as "inf", "-inf", "nan"
         "iterations": 3, "solve_time": 0.004, "solver_status": "solved"},
        {"from": "line", "to": "wedge", "status": "infeasible",
         "kind": "separation", "message": "..."}]}

Formations are at rest, so edge ``b -> a`` is edge ``a -> b`` run backwards in time;
by default the build solves one of the two and obtains the other by that reversal,
certified anew (``mirror=False`` solves both).

The file is rewritten atomically (temporary file, then :func:`os.replace`) after every
completed edge, so an interrupted build leaves a valid library holding what it
finished, and building again with the same arguments solves only the rest.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import tempfile
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..basis import from_paper
from ..errors import InfeasibleError, InputError
from ..plan.certificate import certify
from ..poly import derivative, polyval
from ..problem import Problem, Region
from ..progress import Progress
from ..solution import Certificate
from ..trajectory import Trajectory
from .formations import Formation

__all__ = [
    "FORMAT",
    "VERSION",
    "LibraryError",
    "Reconfiguration",
    "Library",
    "build_library",
    "load_library",
]

Array = NDArray[np.float64]
FORMAT = "frpqp.library"
VERSION = 1


class LibraryError(InputError):
    """A library file or its arguments are invalid; the message starts with the offending field."""


class LibraryNotFoundError(LibraryError, FileNotFoundError):
    """A library file that does not exist."""


def _finite_json(x: float) -> float | str:
    return x if math.isfinite(x) else ("nan" if math.isnan(x) else ("inf" if x > 0 else "-inf"))


def _certificate_to_json(cert: Certificate) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for f in dataclasses.fields(Certificate):
        v = getattr(cert, f.name)
        if isinstance(v, (bool, np.bool_)):
            out[f.name] = bool(v)
        elif isinstance(v, (int, np.integer)):
            out[f.name] = int(v)
        elif isinstance(v, (float, np.floating)):
            out[f.name] = _finite_json(float(v))
        elif isinstance(v, tuple):
            out[f.name] = [int(x) for x in v]
        else:
            out[f.name] = v
    return out


def _certificate_from_json(d: Any, where: str) -> Certificate:
    if not isinstance(d, dict):
        raise LibraryError(f"{where}: expected an object, got {type(d).__name__}")
    names = [f.name for f in dataclasses.fields(Certificate)]
    missing = [n for n in names if n not in d]
    if missing:
        raise LibraryError(f"{where}.{missing[0]}: missing certificate field")
    unknown = sorted(set(d) - set(names))
    if unknown:
        raise LibraryError(f"{where}.{unknown[0]}: unknown certificate field")
    kwargs: dict[str, Any] = {}
    for n in names:
        v = d[n]
        if n == "pair":
            if not (isinstance(v, list) and len(v) == 2 and all(isinstance(x, int) for x in v)):
                raise LibraryError(f"{where}.pair: expected two integers, got {v!r}")
            kwargs[n] = (v[0], v[1])
        elif n == "holds":
            if not isinstance(v, bool):
                raise LibraryError(f"{where}.holds: expected true or false, got {v!r}")
            kwargs[n] = v
        elif n.endswith("_vehicle"):
            if isinstance(v, bool) or not isinstance(v, int):
                raise LibraryError(f"{where}.{n}: expected an integer, got {v!r}")
            kwargs[n] = v
        elif v is None and n in ("v_max", "a_max"):
            kwargs[n] = None
        else:
            kwargs[n] = _number(v, f"{where}.{n}", allow_nonfinite=True)
    return Certificate(**kwargs)


def _number(v: Any, where: str, allow_nonfinite: bool = False) -> float:
    if allow_nonfinite and v in ("inf", "-inf", "nan"):
        return float(v)
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise LibraryError(f"{where}: expected a number, got {v!r}")
    x = float(v)
    if not math.isfinite(x):
        raise LibraryError(f"{where}: expected a finite number, got {v!r}")
    return x


def _array(v: Any, shape: tuple[int | None, ...], where: str) -> Array:
    try:
        arr = np.array(v, dtype=float)
    except (TypeError, ValueError):
        raise LibraryError(f"{where}: expected a (ragged-free) array of numbers") from None
    if arr.ndim != len(shape) or any(s is not None and s != a for s, a in zip(shape, arr.shape, strict=True)):
        want = "(" + ", ".join("*" if s is None else str(s) for s in shape) + ")"
        raise LibraryError(f"{where}: expected shape {want}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise LibraryError(f"{where}: contains NaN or inf")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class Reconfiguration:
    """One stored reconfiguration, with the evaluation API of a solution.

    Parameters
    ----------
    start, goal : str
        Formation names.
    T : float
        Duration (s).
    accel_coeffs : ndarray, shape (N, D, K+1)
        ``a_i(t) = sum_k accel_coeffs[i, :, k] t**k``, t in seconds.
    pos_coeffs : ndarray, shape (N, D, K+3)
        ``p_i(t)`` likewise, relative to the group center.
    cost : float
        J of the solution.
    certificate : Certificate
        The solver's continuous-time certificate.
    iterations : int
        Sequential-convexification iterations of the solve.
    solve_time : float
        Wall time of the solve (s).
    solver_status : str
        The solver's status string.
    """

    start: str
    goal: str
    T: float
    accel_coeffs: Array = field(repr=False)
    pos_coeffs: Array = field(repr=False)
    cost: float
    certificate: Certificate = field(repr=False)
    iterations: int = 0
    solve_time: float = float("nan")
    solver_status: str = ""

    @property
    def n_vehicles(self) -> int:
        """Number of vehicles N."""
        return int(self.pos_coeffs.shape[0])

    @property
    def dim(self) -> int:
        """Spatial dimension D."""
        return int(self.pos_coeffs.shape[1])

    @property
    def vel_coeffs(self) -> Array:
        """ndarray, shape (N, D, K+2): ascending coefficients of ``v_i(t)``."""
        return derivative(self.pos_coeffs)

    @property
    def name(self) -> str:
        """Edge name ``"start->goal"``."""
        return f"{self.start}->{self.goal}"

    def _check_t(self, t: ArrayLike) -> Array:
        t_arr = np.asarray(t, dtype=float)
        if t_arr.ndim > 1:
            raise InputError(f"t: expected a scalar or a 1-D array of times, got shape {t_arr.shape}")
        tol = 1e-9 * self.T
        if not np.all(np.isfinite(t_arr)) or np.any(t_arr < -tol) or np.any(t_arr > self.T + tol):
            raise InputError(f"t: times must lie in [0, T] = [0, {self.T:g}]")
        return t_arr

    def position(self, t: ArrayLike) -> Array:
        """Positions at time(s) t (s): a scalar gives (N, D), an array of M times (M, N, D)."""
        return polyval(self.pos_coeffs, self._check_t(t))

    def velocity(self, t: ArrayLike) -> Array:
        """Velocities at time(s) t: (N, D) or (M, N, D)."""
        return polyval(self.vel_coeffs, self._check_t(t))

    def acceleration(self, t: ArrayLike) -> Array:
        """Accelerations at time(s) t: (N, D) or (M, N, D)."""
        return polyval(self.accel_coeffs, self._check_t(t))

    @classmethod
    def from_solution(cls, sol: Any, start: str, goal: str) -> Reconfiguration:
        """Record of a solution of :func:`frpqp.solve` (its coefficients copied)."""
        acc = np.array(sol.accel_coeffs, dtype=float)
        pos = np.array(sol.pos_coeffs, dtype=float)
        acc.setflags(write=False)
        pos.setflags(write=False)
        return cls(
            start=start,
            goal=goal,
            T=float(sol.T),
            accel_coeffs=acc,
            pos_coeffs=pos,
            cost=float(sol.cost),
            certificate=sol.certificate,
            iterations=int(getattr(sol, "iterations", 0)),
            solve_time=float(getattr(sol, "solve_time", float("nan"))),
            solver_status=str(getattr(sol, "status", "")),
        )

    def to_json(self) -> dict[str, Any]:
        """Return the edge object of the file schema."""
        return {
            "from": self.start,
            "to": self.goal,
            "status": "ok",
            "T": self.T,
            "cost": self.cost,
            "accel_coeffs": self.accel_coeffs.tolist(),
            "pos_coeffs": self.pos_coeffs.tolist(),
            "certificate": _certificate_to_json(self.certificate),
            "iterations": self.iterations,
            "solve_time": _finite_json(self.solve_time),
            "solver_status": self.solver_status,
        }

    @classmethod
    def from_json(cls, d: Mapping[str, Any], where: str, n: int, dim: int) -> Reconfiguration:
        """Validate an edge object (see the module docstring) and build the record."""
        known = {"from", "to", "status", "T", "cost", "accel_coeffs", "pos_coeffs", "certificate",
                 "iterations", "solve_time", "solver_status"}
        for key in sorted(known - {"solve_time", "solver_status", "iterations"}):
            if key not in d:
                raise LibraryError(f"{where}.{key}: missing field")
        unknown = sorted(set(d) - known)
        if unknown:
            raise LibraryError(f"{where}.{unknown[0]}: unknown field")
        T = _number(d["T"], f"{where}.T")
        if T <= 0:
            raise LibraryError(f"{where}.T: must be positive, got {T}")
        acc = _array(d["accel_coeffs"], (n, dim, None), f"{where}.accel_coeffs")
        k1 = acc.shape[2]
        if k1 < 5:
            raise LibraryError(f"{where}.accel_coeffs: expected K+1 >= 5 coefficients, got {k1}")
        pos = _array(d["pos_coeffs"], (n, dim, k1 + 2), f"{where}.pos_coeffs")
        iterations = d.get("iterations", 0)
        if isinstance(iterations, bool) or not isinstance(iterations, int):
            raise LibraryError(f"{where}.iterations: expected an integer, got {iterations!r}")
        status = d.get("solver_status", "")
        if not isinstance(status, str):
            raise LibraryError(f"{where}.solver_status: expected a string, got {status!r}")
        return cls(
            start=d["from"],
            goal=d["to"],
            T=T,
            accel_coeffs=acc,
            pos_coeffs=pos,
            cost=_number(d["cost"], f"{where}.cost"),
            certificate=_certificate_from_json(d["certificate"], f"{where}.certificate"),
            iterations=iterations,
            solve_time=_number(d.get("solve_time", "nan"), f"{where}.solve_time", allow_nonfinite=True),
            solver_status=status,
        )


def _weights(W: ArrayLike | None, n: int, dim: int) -> list[list[float]] | None:
    if W is None:
        return None
    w = np.asarray(W, dtype=float)
    if w.ndim == 1 and w.shape == (n,):
        w = w[:, None]
    try:
        return np.broadcast_to(w, (n, dim)).tolist()
    except ValueError:
        raise InputError(f"W: expected a scalar, shape ({n},) or ({n}, {dim}), got {w.shape}") from None


def _params(
    T: float,
    eps: float,
    K: int,
    W: ArrayLike | None,
    a_max: float | None,
    v_max: float | None,
    center: ArrayLike | None,
    regions: Iterable[Region] | None,
    backend: str,
    tol: float,
    max_iter: int,
    n: int,
    dim: int,
) -> dict[str, Any]:
    """Normalised, JSON-ready build parameters (the same whether given or loaded)."""
    out: dict[str, Any] = {
        "T": _number(T, "T"),
        "eps": _number(eps, "eps"),
        "K": int(K),
        "W": _weights(W, n, dim),
        "a_max": None if a_max is None else _number(a_max, "a_max"),
        "v_max": None if v_max is None else _number(v_max, "v_max"),
        "center": None if center is None else _array(center, (dim,), "center").tolist(),
        "regions": [],
        "backend": str(backend),
        "tol": _number(tol, "tol"),
        "max_iter": int(max_iter),
    }
    for r in regions or ():
        if not isinstance(r, Region):
            r = Region(r["vehicle"], r["lower"], r["upper"]) if isinstance(r, dict) else Region(*r)
        out["regions"].append({"vehicle": r.vehicle, "lower": r.lower.tolist(), "upper": r.upper.tolist()})
    return out


def _problem(params: Mapping[str, Any], initial: Array, final: Array) -> Problem:
    center = np.zeros(initial.shape[1]) if params["center"] is None else np.asarray(params["center"])
    regions = [Region(r["vehicle"], np.asarray(r["lower"]) - center, np.asarray(r["upper"]) - center)
               for r in params["regions"]]
    return Problem(initial, final, T=params["T"], eps=params["eps"], K=params["K"],  # type: ignore[arg-type]
                   W=params["W"], a_max=params["a_max"], v_max=params["v_max"], regions=tuple(regions))


def _solve_edge(task: dict[str, Any], solve: Callable[..., Any] | None = None,
                plain: bool = True) -> dict[str, Any] | Reconfiguration:
    """Solve one edge; in a worker process it takes and returns plain data (``plain``).

    Inline (``plain=False``) a solved edge comes back as its :class:`Reconfiguration`,
    without the round trip through the file schema.
    """
    if solve is None:
        from ..api import solve_problem

        solve = solve_problem
    params = task["params"]
    problem = _problem(params, np.asarray(task["initial"]), np.asarray(task["final"]))
    try:
        sol = solve(problem, backend=params["backend"], tol=params["tol"], max_iter=params["max_iter"])
    except InfeasibleError as exc:
        return {"from": task["from"], "to": task["to"], "status": "infeasible",
                "kind": exc.kind, "message": str(exc)}
    rec = Reconfiguration.from_solution(sol, task["from"], task["to"])
    return rec.to_json() if plain else rec


def _mirror_edge(forward: Reconfiguration, params: Mapping[str, Any], initial: Array,
                 final: Array) -> Reconfiguration | None:
    """The edge from ``initial`` to ``final`` as ``forward`` (``final`` to ``initial``) run backwards in time.

    a(t) -> a(T - t) flips the sign of every odd shifted-Legendre coefficient; positions
    are integrated from the new initial state, and the result is certified anew. None
    when it does not certify (or the durations differ).
    """
    t0 = time.perf_counter()
    problem = _problem(params, np.asarray(initial, dtype=float), np.asarray(final, dtype=float))
    if forward.T != problem.T:
        return None
    coef = from_paper(forward.accel_coeffs, forward.T)
    coef = coef * (-1.0) ** np.arange(coef.shape[-1])
    traj = Trajectory(problem, coef)
    cert = certify(traj)
    if not cert.holds:
        return None
    acc, pos = np.array(traj.accel_coeffs), np.array(traj.pos_coeffs)
    acc.setflags(write=False)
    pos.setflags(write=False)
    return Reconfiguration(start=forward.goal, goal=forward.start, T=problem.T, accel_coeffs=acc,
                           pos_coeffs=pos, cost=traj.cost, certificate=cert, iterations=0,
                           solve_time=time.perf_counter() - t0,
                           solver_status=f"time reversal of {forward.start}->{forward.goal}")


@dataclass(frozen=True, eq=False)
class Library:
    """Reconfigurations between ordered pairs of formations.

    Attributes
    ----------
    formations : dict of str to Formation
        The formations, in build order.
    params : dict
        The build parameters (see the module docstring).
    entries : dict of (str, str) to Reconfiguration
        Solved edges.
    failures : dict of (str, str) to str
        Edges with no certified solution, and why.
    """

    formations: dict[str, Formation]
    params: dict[str, Any]
    entries: dict[tuple[str, str], Reconfiguration]
    failures: dict[tuple[str, str], str] = field(default_factory=dict)

    def __getitem__(self, pair: tuple[str, str]) -> Reconfiguration:
        try:
            return self.entries[pair]
        except KeyError:
            why = self.failures.get(pair)
            msg = f"no reconfiguration {pair[0]!r} -> {pair[1]!r} in the library"
            raise KeyError(msg + (f" (infeasible: {why})" if why else "")) from None

    def __contains__(self, pair: object) -> bool:
        return pair in self.entries

    def __len__(self) -> int:
        return len(self.entries)

    @property
    def pairs(self) -> list[tuple[str, str]]:
        """Solved edges, in (from, to) formation order."""
        return list(self.entries)

    def to_json(self) -> dict[str, Any]:
        """Return the whole document of the file schema."""
        order = {name: k for k, name in enumerate(self.formations)}
        edges: list[dict[str, Any]] = [e.to_json() for e in self.entries.values()]
        for (a, b), why in self.failures.items():
            kind, _, message = why.partition(": ")
            edges.append({"from": a, "to": b, "status": "infeasible", "kind": kind, "message": message})
        edges.sort(key=lambda e: (order[e["from"]], order[e["to"]]))
        return {
            "format": FORMAT,
            "version": VERSION,
            "params": self.params,
            "formations": {k: f.offsets.tolist() for k, f in self.formations.items()},
            "edges": edges,
        }

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the library atomically to ``path`` (JSON); returns the path."""
        return _write_atomic(Path(path), self.to_json())

    @classmethod
    def from_json(cls, doc: Any) -> Library:
        """Validate a document (see the module docstring) and build the library."""
        if not isinstance(doc, dict):
            raise LibraryError(f"$: expected a JSON object, got {type(doc).__name__}")
        if doc.get("format") != FORMAT:
            raise LibraryError(f"$.format: expected {FORMAT!r}, got {doc.get('format')!r}")
        if doc.get("version") != VERSION:
            raise LibraryError(f"$.version: this frpqp reads version {VERSION}, got {doc.get('version')!r}")
        for key in ("params", "formations", "edges"):
            if key not in doc:
                raise LibraryError(f"$.{key}: missing field")
        unknown = sorted(set(doc) - {"format", "version", "params", "formations", "edges"})
        if unknown:
            raise LibraryError(f"$.{unknown[0]}: unknown field")
        if not isinstance(doc["formations"], dict) or not doc["formations"]:
            raise LibraryError("$.formations: expected a non-empty object of name -> offsets")
        forms: dict[str, Formation] = {}
        for name, off in doc["formations"].items():
            arr = _array(off, (None, None), f"$.formations.{name}")
            try:
                forms[name] = Formation(name, arr)
            except InputError as exc:
                raise LibraryError(f"$.formations.{name}: {exc}") from None
        shapes = {f.offsets.shape for f in forms.values()}
        if len(shapes) != 1:
            raise LibraryError(f"$.formations: every formation needs the same (N, D), got {sorted(shapes)}")
        n, dim = shapes.pop()
        params = _validate_params(doc["params"], n, dim)
        if not isinstance(doc["edges"], list):
            raise LibraryError("$.edges: expected a list")
        entries: dict[tuple[str, str], Reconfiguration] = {}
        failures: dict[tuple[str, str], str] = {}
        for k, e in enumerate(doc["edges"]):
            where = f"$.edges[{k}]"
            if not isinstance(e, dict):
                raise LibraryError(f"{where}: expected an object")
            for key in ("from", "to"):
                if not isinstance(e.get(key), str) or e.get(key) not in forms:
                    raise LibraryError(f"{where}.{key}: expected one of {list(forms)}, got {e.get(key)!r}")
            pair = (e["from"], e["to"])
            if pair[0] == pair[1]:
                raise LibraryError(f"{where}.to: an edge needs two different formations, got {pair}")
            if pair in entries or pair in failures:
                raise LibraryError(f"{where}: duplicate edge {pair[0]!r} -> {pair[1]!r}")
            status = e.get("status")
            if status == "ok":
                entries[pair] = Reconfiguration.from_json(e, where, n, dim)
            elif status == "infeasible":
                if set(e) != {"from", "to", "status", "kind", "message"}:
                    raise LibraryError(f"{where}: an infeasible edge holds from, to, status, kind, message")
                failures[pair] = f"{e['kind']}: {e['message']}"
            else:
                raise LibraryError(f"{where}.status: expected 'ok' or 'infeasible', got {status!r}")
        return cls(forms, params, entries, failures)


def _validate_params(p: Any, n: int, dim: int) -> dict[str, Any]:
    names = ("T", "eps", "K", "W", "a_max", "v_max", "center", "regions", "backend", "tol", "max_iter")
    if not isinstance(p, dict):
        raise LibraryError("$.params: expected an object")
    for key in names:
        if key not in p:
            raise LibraryError(f"$.params.{key}: missing field")
    unknown = sorted(set(p) - set(names))
    if unknown:
        raise LibraryError(f"$.params.{unknown[0]}: unknown field")
    for key in ("K", "max_iter"):
        if isinstance(p[key], bool) or not isinstance(p[key], int):
            raise LibraryError(f"$.params.{key}: expected an integer, got {p[key]!r}")
    for key in ("T", "eps", "tol"):
        _number(p[key], f"$.params.{key}")
    for key in ("a_max", "v_max"):
        if p[key] is not None:
            _number(p[key], f"$.params.{key}")
    if p["W"] is not None:
        _array(p["W"], (n, dim), "$.params.W")
    if p["center"] is not None:
        _array(p["center"], (dim,), "$.params.center")
    if not isinstance(p["regions"], list):
        raise LibraryError("$.params.regions: expected a list")
    for k, r in enumerate(p["regions"]):
        if not isinstance(r, dict) or set(r) != {"vehicle", "lower", "upper"}:
            raise LibraryError(f"$.params.regions[{k}]: expected an object with vehicle, lower, upper")
        _array(r["lower"], (dim,), f"$.params.regions[{k}].lower")
        _array(r["upper"], (dim,), f"$.params.regions[{k}].upper")
    if not isinstance(p["backend"], str):
        raise LibraryError(f"$.params.backend: expected a string, got {p['backend']!r}")
    return dict(p)


def _write_atomic(path: Path, doc: dict[str, Any]) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            json.dump(doc, fh, allow_nan=False)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def load_library(path: str | os.PathLike[str]) -> Library:
    """Read and validate a library file.

    Raises
    ------
    LibraryError
        The file is not valid JSON or breaks the schema; the message names the field.
    """
    try:
        with open(path, encoding="utf-8") as fh:
            doc = json.load(fh)
    except FileNotFoundError:
        raise LibraryNotFoundError(f"$: no library file at {path}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise LibraryError(f"$: {path} is not valid JSON ({exc})") from None
    return Library.from_json(doc)


def _coerce_formations(formations: Mapping[str, Any] | Sequence[Formation]) -> dict[str, Formation]:
    if isinstance(formations, Mapping):
        forms = {k: v if isinstance(v, Formation) else Formation(k, v) for k, v in formations.items()}
    else:
        forms = {}
        for f in formations:
            if not isinstance(f, Formation):
                kind = type(f).__name__
                raise InputError(f"formations: expected Formation objects or a mapping, got {kind}")
            forms[f.name] = f
    if len(forms) < 2:
        raise InputError(f"formations: a library needs at least 2 formations, got {len(forms)}")
    shapes = {f.offsets.shape for f in forms.values()}
    if len(shapes) != 1:
        raise InputError(f"formations: every formation needs the same (N, D), got {sorted(shapes)}")
    return forms


def build_library(
    formations: Mapping[str, Any] | Sequence[Formation],
    pairs: Iterable[tuple[str, str]] | None = None,
    *,
    path: str | os.PathLike[str] | None = None,
    T: float = 30.0,
    eps: float = 10.0,
    K: int = 4,
    W: ArrayLike | None = None,
    a_max: float | None = None,
    v_max: float | None = None,
    center: ArrayLike | None = None,
    regions: Iterable[Region] | None = None,
    backend: str = "auto",
    tol: float = 1e-4,
    max_iter: int = 100,
    executor: Executor | None = None,
    workers: int | None = None,
    progress: bool | None = None,
    solve: Callable[..., Any] | None = None,
    mirror: bool = True,
) -> Library:
    """Solve the FRP of every ordered pair of formations (or of ``pairs``).

    Parameters
    ----------
    formations : mapping of str to Formation or array_like (N, D), or sequence of Formation
        The formations (all with the same N and D).
    pairs : iterable of (str, str), optional
        The edges to solve; default every ordered pair of different formations.
    path : path-like, optional
        Library file. When it exists the build resumes: its finished edges are kept
        (its parameters and formations must match) and only the missing ones are solved.
        It is rewritten atomically after every completed edge.
    T, eps, K, W, a_max, v_max
        FRP parameters shared by every edge (see :class:`frpqp.Problem`).
    center : array_like, shape (D,), optional
        The group center that ``regions`` (absolute coordinates) refer to.
    regions : iterable of Region, optional
        Boxes, absolute, that given vehicles must not leave (e.g. the paper's safety
        rectangle of UAV1).
    backend, tol, max_iter
        Passed to :func:`frpqp.solve_problem`. The default ``"auto"`` solves formation-size
        edges with DAQP (a library's QPs are small and dense; there DAQP's active set is
        faster end to end than OSQP's ADMM: about twice on the paper's instance, 7 times
        at N = 16, benchmarks/RESULTS.md) and larger ones with OSQP.
    executor : concurrent.futures.Executor, optional
        Where to solve; it is not shut down here. Default: a process pool of ``workers``
        processes, or inline in this process when ``workers == 1``.
    workers : int, optional
        Size of the default process pool (default ``os.cpu_count()``).
    progress : bool or None
        Progress bar on stderr: ``None`` only on a terminal.
    solve : callable, optional
        ``solve(problem, backend=, tol=, max_iter=) -> solution`` replacing
        :func:`frpqp.solve_problem` (must be picklable for a process pool).
    mirror : bool, default True
        Obtain an edge ``b -> a`` whose reverse ``a -> b`` is solved by time reversal,
        ``p(t) -> p(T - t)``, instead of a second SCP. Formations are at rest, so the
        reversed trajectory meets the boundary conditions of ``b -> a`` and keeps the
        same cost, separation, limits and regions; it is certified anew (continuous
        time, every pair) and solved by the SCP after all should that fail. Its
        ``solver_status`` says ``"time reversal of a->b"``. ``False``: every edge is solved.

    Returns
    -------
    Library
        Edges without a certified solution are in ``failures``, not ``entries``.
    """
    forms = _coerce_formations(formations)
    n, dim = next(iter(forms.values())).offsets.shape
    params = _params(T, eps, K, W, a_max, v_max, center, regions, backend, tol, max_iter, n, dim)
    if pairs is None:
        todo = [(a, b) for a in forms for b in forms if a != b]
    else:
        todo = []
        for a, b in pairs:
            for name in (a, b):
                if name not in forms:
                    raise InputError(f"pairs: unknown formation {name!r}; known {list(forms)}")
            if a == b:
                raise InputError(f"pairs: an edge needs two different formations, got ({a!r}, {b!r})")
            if (a, b) not in todo:
                todo.append((a, b))
    lib = Library(forms, params, {}, {})
    target = None if path is None else Path(path)
    if target is not None and target.exists():
        old = load_library(target)
        _check_resumable(old, forms, params)
        lib = Library(forms, params, dict(old.entries), dict(old.failures))
    todo = [p for p in todo if p not in lib.entries and p not in lib.failures]
    mirrored: list[tuple[str, str]] = []
    if mirror:  # the reverse of an edge solved here, or already in the file, is mirrored
        solved = set(lib.entries)
        for a, b in todo:
            if (b, a) in solved:
                mirrored.append((a, b))
            else:
                solved.add((a, b))
    def task_of(a: str, b: str) -> dict[str, Any]:
        return {"from": a, "to": b, "initial": forms[a].offsets.tolist(), "final": forms[b].offsets.tolist(),
                "params": params}

    tasks = [task_of(a, b) for a, b in todo if (a, b) not in mirrored]
    fn = partial(_solve_edge, solve=solve)

    def record(result: dict[str, Any] | Reconfiguration) -> None:
        if isinstance(result, Reconfiguration):
            lib.entries[(result.start, result.goal)] = result
        elif result["status"] == "ok":
            pair = (result["from"], result["to"])
            lib.entries[pair] = Reconfiguration.from_json(result, f"edge {pair}", n, dim)
        else:
            lib.failures[(result["from"], result["to"])] = f"{result['kind']}: {result['message']}"
        if target is not None:
            lib.save(target)

    with Progress(len(todo), "library", enable=progress) as bar:
        if executor is None and workers == 1:
            for task in tasks:
                record(fn(task, plain=False))
                bar.update()
        else:
            own = executor is None
            pool = ProcessPoolExecutor(max_workers=workers) if executor is None else executor
            try:
                futures: list[Future[dict[str, Any] | Reconfiguration]] = [pool.submit(fn, task) for task in tasks]
                error: BaseException | None = None
                try:
                    for fut in as_completed(futures):
                        if fut.cancelled():
                            continue
                        exc = fut.exception()
                        if exc is None:
                            record(fut.result())
                            bar.update()
                        elif error is None:
                            # Keep every edge that did finish; stop starting new ones; raise at the end.
                            error = exc
                            for other in futures:
                                other.cancel()
                finally:
                    for fut in futures:
                        fut.cancel()
                if error is not None:
                    raise error
            finally:
                if own:
                    pool.shutdown(wait=True, cancel_futures=True)
        for a, b in mirrored:
            forward = lib.entries.get((b, a))
            rec = None if forward is None else _mirror_edge(forward, params, forms[a].offsets, forms[b].offsets)
            record(rec if rec is not None else fn(task_of(a, b), plain=False))
            bar.update()
    if target is not None and not todo:
        lib.save(target)
    return _sorted(lib)


def _sorted(lib: Library) -> Library:
    order = {name: k for k, name in enumerate(lib.formations)}

    def key(p: tuple[str, str]) -> tuple[int, int]:
        return order[p[0]], order[p[1]]

    return Library(
        lib.formations,
        lib.params,
        {p: lib.entries[p] for p in sorted(lib.entries, key=key)},
        {p: lib.failures[p] for p in sorted(lib.failures, key=key)},
    )


def _check_resumable(old: Library, forms: dict[str, Formation], params: dict[str, Any]) -> None:
    for key, value in params.items():
        if json.dumps(old.params.get(key)) != json.dumps(value):
            raise LibraryError(
                f"params.{key}: the library file was built with {old.params.get(key)!r}, asked {value!r}; "
                "use another path or the same parameters to resume"
            )
    for name, f in forms.items():
        if name in old.formations and not np.array_equal(old.formations[name].offsets, f.offsets):
            raise LibraryError(f"formations.{name}: offsets differ from the library file's; cannot resume")
    extra = [name for name in old.formations if name not in forms]
    if extra:
        raise LibraryError(f"formations.{extra[0]}: in the library file but not asked for; cannot resume")

