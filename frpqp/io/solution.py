"""Solution documents (``"frpqp.solution"``) and the certificate's encoding, which library edges share."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..arrays import Array
from ..basis import from_paper, to_paper
from ..errors import InputError
from ..plan.certificate import certify
from ..poly import polyval
from ..problem import Problem
from ..solution import Certificate, Solution
from ..trajectory import Trajectory
from .document import (
    VERSION,
    Doc,
    HistoryValue,
    PathLike,
    encode_number,
    history_value,
    json_type,
    read_document,
    tolist,
    write_json_atomic,
)
from .problems import problem_body, problem_to_dict

__all__ = [
    "SOLUTION_FORMAT",
    "CERTIFICATE_SCHEMA",
    "CERTIFICATE_DEFAULTS",
    "solution_to_dict",
    "solution_from_dict",
    "load_solution",
    "dump_solution",
    "certificate_to_dict",
    "certificate_body",
    "check_consistent",
    "coefficients_body",
    "verified_certificate",
]

SOLUTION_FORMAT = "frpqp.solution"


# The certificate's fields and their JSON kinds; tests hold this table to
# frpqp.Certificate so the schema cannot drift from the class.
CERTIFICATE_SCHEMA: dict[str, str] = {
    "min_separation": "extended",
    "pair": "pair",
    "time": "number",
    "max_speed": "number",
    "speed_vehicle": "index",
    "speed_time": "number",
    "max_accel": "number",
    "accel_vehicle": "index",
    "accel_time": "number",
    "region_violation": "extended",
    "region_vehicle": "index",
    "region_time": "number",
    "boundary_error": "number",
    "eps": "number",
    "v_max": "optional",
    "a_max": "optional",
    "holds": "bool",
    "obstacle_clearance": "extended",
    "obstacle_vehicle": "index",
    "obstacle_index": "obstacle",
    "obstacle_time": "number",
    "separation_error_bound": "number",
    "obstacle_error_bound": "number",
}
"""Certificate fields by kind: ``number`` (finite), ``extended`` (finite, or ``"inf"``, ``"-inf"``,
``"nan"`` as :func:`~frpqp.io.document.encode_number` writes them: the minimum separation of
one vehicle, the region excess without regions, the obstacle clearance without obstacles),
``optional`` (number or null), ``index`` (vehicle index, -1 for none), ``obstacle`` (obstacle
index, -1 for none), ``pair`` ([i, j]), ``bool``. The fields of :data:`CERTIFICATE_DEFAULTS`
may be missing (documents written before them): they are read as those values."""

CERTIFICATE_DEFAULTS: dict[str, Any] = {
    "obstacle_clearance": "inf",
    "obstacle_vehicle": -1,
    "obstacle_index": -1,
    "obstacle_time": 0.0,
    "separation_error_bound": 0.0,
    "obstacle_error_bound": 0.0,
}
"""Values of the certificate fields that older documents lack (no obstacles, no rounding bound)."""


def solution_to_dict(solution: Any) -> dict[str, Any]:
    """Return the solution document of a solution.

    Parameters
    ----------
    solution : object
        Anything with ``problem``, ``accel_coeffs``, ``pos_coeffs``, ``cost`` and
        ``certificate`` (``status``, ``iterations`` and ``solve_time`` optional).

    Returns
    -------
    dict
    """
    try:
        problem = solution.problem
        accel = np.asarray(solution.accel_coeffs, dtype=float)
        pos = np.asarray(solution.pos_coeffs, dtype=float)
        cost = float(solution.cost)
        cert = solution.certificate
    except AttributeError as exc:
        raise InputError(f"solution: expected a frpqp solution, missing {exc.name!r}") from None
    n, d, K = problem.n_vehicles, problem.dim, problem.K
    if accel.shape != (n, d, K + 1) or pos.shape != (n, d, K + 3):
        raise InputError(
            f"solution: coefficients of shape {accel.shape} and {pos.shape} do not match the problem "
            f"(expected {(n, d, K + 1)} and {(n, d, K + 3)})"
        )
    if not (np.all(np.isfinite(accel)) and np.all(np.isfinite(pos)) and math.isfinite(cost)):
        raise InputError("solution: coefficients and cost must be finite")
    try:
        certificate = certificate_to_dict(cert)
    except (AttributeError, TypeError, ValueError) as exc:
        raise InputError(f"solution.certificate: not a frpqp certificate ({exc})") from None
    return {
        "format": SOLUTION_FORMAT,
        "version": VERSION,
        "problem": problem_to_dict(problem),
        "accel_coeffs": accel.tolist(),
        "pos_coeffs": pos.tolist(),
        **({"legendre_coeffs": tolist(solution.coef)} if hasattr(solution, "coef") else {}),
        "cost": cost,
        "status": str(getattr(solution, "status", "unknown")),
        "iterations": int(getattr(solution, "iterations", 0)),
        "solve_time": encode_number(getattr(solution, "solve_time", 0.0)),
        "certificate": certificate,
        "history": [{str(k): history_value(v) for k, v in dict(h).items()} for h in getattr(solution, "history", ())],
        "backend": str(getattr(solution, "backend", "") or ""),
        "permutation": _permutation_to_list(getattr(solution, "permutation", None)),
    }


def _permutation_to_list(perm: Any) -> list[int] | None:
    return None if perm is None else [int(i) for i in np.asarray(perm).ravel()]


_SOLUTION_REQUIRED = ("format", "version", "problem", "accel_coeffs", "pos_coeffs", "cost", "certificate", "status")
_SOLUTION_OPTIONAL = ("iterations", "solve_time", "history", "backend", "permutation", "legendre_coeffs")


def certificate_to_dict(cert: Any) -> dict[str, Any]:
    """The JSON object of a certificate, field by field as :data:`CERTIFICATE_SCHEMA` says.

    Parameters
    ----------
    cert : Certificate
        The certificate to write.
    """
    out: dict[str, Any] = {}
    for name, kind in CERTIFICATE_SCHEMA.items():
        value = getattr(cert, name)
        if kind == "pair":
            out[name] = [int(value[0]), int(value[1])]
        elif kind in ("index", "obstacle"):
            out[name] = int(value)
        elif kind == "bool":
            out[name] = bool(value)
        elif kind == "optional":
            out[name] = None if value is None else float(value)
        elif kind == "extended":
            out[name] = encode_number(value)
        else:
            out[name] = float(value)
    return out


def certificate_body(value: Any, ctx: Doc, root: str, n: int, n_obstacles: int | None = None) -> Certificate:
    """Validate the certificate object at ``root`` (of an n-vehicle problem with ``n_obstacles``) and build it.

    Parameters
    ----------
    value : object
        The decoded certificate object.
    ctx : Doc
    root : str
        Where it is in the document.
    n : int
        Number of vehicles of the problem.
    n_obstacles : int, optional
        Number of obstacles of the problem (checks the obstacle index).
    """
    c = ctx.fields(
        value, root, tuple(k for k in CERTIFICATE_SCHEMA if k not in CERTIFICATE_DEFAULTS), tuple(CERTIFICATE_DEFAULTS)
    )
    out: dict[str, Any] = {}
    for name, kind in CERTIFICATE_SCHEMA.items():
        v, path = c.get(name, CERTIFICATE_DEFAULTS.get(name)), f"{root}.{name}"
        if kind == "pair":
            if not isinstance(v, list) or len(v) != 2:
                raise ctx.fail(path, f"expected [i, j], got {json_type(v)}")
            out[name] = tuple(ctx.index(x, f"{path}[{k}]", n) for k, x in enumerate(v))
        elif kind == "index":
            out[name] = ctx.index(v, path, n)
        elif kind == "obstacle":
            i = ctx.integer(v, path, minimum=-1)
            if n_obstacles is not None and i >= n_obstacles:
                raise ctx.fail(path, f"obstacle {i} out of range for {n_obstacles} obstacles")
            out[name] = i
        elif kind == "bool":
            out[name] = ctx.boolean(v, path)
        elif kind == "optional":
            out[name] = ctx.optional_number(v, path)
        elif kind == "extended":
            out[name] = ctx.number(v, path, extended=True)
        else:
            out[name] = ctx.number(v, path)
    return Certificate(**out)


_CHECKED = ("min_separation", "max_speed", "max_accel", "region_violation", "obstacle_clearance")


def verified_certificate(traj: Trajectory, stored: Certificate, ctx: Doc, root: str) -> Certificate:
    """The certificate of ``traj`` computed anew; the stored one must agree with it, else the document is refused.

    A stored certificate is never trusted: a problem edited after solving (eps raised, an obstacle
    added on a path) or a value edited in the file would otherwise claim what the trajectory does
    not have. Agreement means: the bounds it states (eps, v_max, a_max) are the problem's, ``holds``
    is the same, and each extremum (separation, speed, acceleration, region excess, obstacle
    clearance) equals the fresh one to 1e-6 relative (plus the fresh rounding bound).

    Parameters
    ----------
    traj : Trajectory
        The stored trajectories.
    stored : Certificate
        The certificate the document states.
    ctx : Doc
    root : str
        Where the certificate is in the document.
    """
    fresh = certify(traj)
    problem = traj.problem
    for name in ("eps", "v_max", "a_max"):
        want, got = getattr(problem, name), getattr(stored, name)
        if (want is None) != (got is None) or (want is not None and not math.isclose(want, got, rel_tol=1e-12)):
            raise ctx.fail(
                f"{root}.{name}",
                f"the stored certificate was checked against {name} = {got}, the problem has {want}: "
                "the document was edited after it was certified; solve it again",
            )
    for name in _CHECKED:
        want, got = float(getattr(fresh, name)), float(getattr(stored, name))
        slack = 1e-6 * (1.0 + abs(want)) + fresh.separation_error_bound + fresh.obstacle_error_bound
        if not (want == got or (math.isfinite(want) and math.isfinite(got) and abs(want - got) <= slack)):
            raise ctx.fail(
                f"{root}.{name}",
                f"stored {got:.9g}, but the trajectory's is {want:.9g} (re-certified on load): the document was "
                "edited after it was certified; solve it again",
            )
    if stored.holds != fresh.holds:
        raise ctx.fail(
            f"{root}.holds",
            f"stored {str(stored.holds).lower()}, but re-certified on load it is {str(fresh.holds).lower()} "
            f"({_one_line(fresh)}): the document was edited after it was certified; solve it again",
        )
    return fresh


def _one_line(cert: Certificate) -> str:
    return "; ".join(line for line in cert.describe().splitlines() if line not in ("holds", "DOES NOT HOLD"))


def solution_from_dict(doc: Mapping[str, Any], source: str | None = None) -> Solution:
    """Validate a solution document and build its :class:`frpqp.Solution`.

    Besides the schema, the loader checks that ``pos_coeffs`` is the double
    integral of ``accel_coeffs`` from the initial position and velocity, and that it
    reaches the final position at T (to 1e-6 relative): a document whose
    coefficients do not belong to its problem is refused. The certificate is computed
    anew from the coefficients and the problem (:func:`verified_certificate`): the
    solution carries the fresh one, and a stored one that disagrees is refused.

    Parameters
    ----------
    doc : Mapping
        A decoded solution document.
    source : str, optional
        File name, for messages.

    Returns
    -------
    Solution
    """
    ctx = Doc(source)
    d = ctx.obj(dict(doc) if isinstance(doc, Mapping) else doc, "$")
    ctx.header(d, SOLUTION_FORMAT)
    ctx.fields(d, "$", _SOLUTION_REQUIRED, _SOLUTION_OPTIONAL)
    problem = problem_body(d["problem"], ctx, "$.problem")
    n = problem.n_vehicles
    status = ctx.string(d["status"], "$.status")
    iterations = ctx.integer(d.get("iterations", 0), "$.iterations", minimum=0)
    solve_time = ctx.number(d.get("solve_time", 0.0), "$.solve_time", extended=True)
    cert = certificate_body(d["certificate"], ctx, "$.certificate", n, len(problem.obstacles))
    history = _history(d.get("history", []), ctx)
    backend = ctx.string(d.get("backend", ""), "$.backend")
    permutation = _permutation(d.get("permutation"), ctx, n)
    coef = coefficients_body(d, ctx, "$", problem)
    cert = verified_certificate(Trajectory(problem, coef), cert, ctx, "$.certificate")
    solution = Solution(
        problem=problem,
        coef=coef,
        certificate=cert,
        iterations=iterations,
        history=list(history),
        status=status,
        solve_time=solve_time,
        backend=backend,
        permutation=None if permutation is None else np.array(permutation),
    )
    return solution


def coefficients_body(
    d: Mapping[str, Any],
    ctx: Doc,
    root: str,
    problem: Problem,
    *,
    shape_first: bool = False,
    problem_path: str = "$.problem",
) -> Array:
    """The Legendre coefficients (N, D, K+1) of the trajectory fields at ``root``, checked against ``problem``.

    Reads ``accel_coeffs``, ``pos_coeffs``, the optional ``legendre_coeffs`` and ``cost``;
    ``pos_coeffs`` must integrate ``accel_coeffs`` twice from the initial state and reach
    the final position at T (to 1e-6 relative), ``legendre_coeffs`` must give
    ``accel_coeffs``, and ``cost`` must be the energy of the coefficients: a body whose
    coefficients do not belong to its problem is refused. With ``legendre_coeffs`` the
    coefficients are bit for bit the saved ones, without them they are recomputed from
    ``accel_coeffs``. ``shape_first``: a mis-shaped array is named by its whole shape.

    Parameters
    ----------
    d : mapping
        The object that holds the trajectory fields.
    ctx : Doc
    root : str
        Where ``d`` is in the document.
    problem : Problem
        The problem the coefficients must solve.
    shape_first : bool, default False
        Check the shapes of every field before any value (a library entry's order of messages).
    problem_path : str, default "$.problem"
        Where the problem is, for messages.
    """
    n, dim, K = problem.n_vehicles, problem.dim, problem.K

    def array(key: str, shape: tuple[int, int, int]) -> Array:
        if shape_first:
            try:
                got = np.shape(np.asarray(d[key], dtype=float))
            except (TypeError, ValueError):
                got = None
            if got is not None and got != shape:
                raise ctx.fail(f"{root}.{key}", f"expected shape {shape}, got {got}")
        return ctx.array(d[key], f"{root}.{key}", shape)

    accel = array("accel_coeffs", (n, dim, K + 1))
    pos = array("pos_coeffs", (n, dim, K + 3))
    cost = ctx.number(d["cost"], f"{root}.cost")
    if cost < 0:
        raise ctx.fail(f"{root}.cost", f"the input energy cannot be negative, got {cost:g}")
    check_consistent(problem, accel, pos, ctx, root, problem_path)
    if d.get("legendre_coeffs") is not None:
        coef = ctx.array(d["legendre_coeffs"], f"{root}.legendre_coeffs", (n, dim, K + 1))
        again, _ = to_paper(coef, problem.initial.p, problem.initial.v, problem.T)
        # compare in normalised time s = t / T, where every coefficient is an acceleration
        powers = problem.T ** np.arange(K + 1)
        bad = np.abs(again - accel) * powers > 1e-9 * (1.0 + float(np.max(np.abs(accel) * powers)))
        if np.any(bad):
            i, a, c = (int(x) for x in np.argwhere(bad)[0])
            raise ctx.fail(f"{root}.legendre_coeffs[{i}][{a}]", f"does not give {root}.accel_coeffs[{i}][{a}][{c}]")
    else:
        coef = from_paper(accel, problem.T)
    coef.setflags(write=False)
    energy = Trajectory(problem, coef).cost
    if abs(energy - cost) > 1e-8 * max(cost, 1e-12) + 1e-15:
        raise ctx.fail(f"{root}.cost", f"{cost:.12g} is not the energy of the coefficients ({energy:.12g})")
    return coef


def _history(value: Any, ctx: Doc) -> tuple[dict[str, HistoryValue], ...]:
    if not isinstance(value, list):
        raise ctx.fail("$.history", f"expected an array, got {json_type(value)}")
    out = []
    for k, entry in enumerate(value):
        entry = ctx.obj(entry, f"$.history[{k}]")
        for key, v in entry.items():
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                ctx.number(v, f"$.history[{k}].{key}")
            elif not (v is None or isinstance(v, (bool, str))):
                raise ctx.fail(
                    f"$.history[{k}].{key}", f"expected a number, string, boolean or null, got {json_type(v)}"
                )
        out.append(dict(entry))
    return tuple(out)


def _permutation(value: Any, ctx: Doc, n: int) -> tuple[int, ...] | None:
    if value is None:
        return None
    if not isinstance(value, list) or len(value) != n:
        raise ctx.fail("$.permutation", f"expected null or an array of {n} vehicle indices")
    perm = tuple(ctx.vehicle(v, f"$.permutation[{k}]", n) for k, v in enumerate(value))
    if len(set(perm)) != n:
        raise ctx.fail("$.permutation", "expected a permutation (every index once)")
    return perm


def check_consistent(
    problem: Problem, accel: Array, pos: Array, ctx: Doc, root: str = "$", problem_path: str = "$.problem"
) -> None:
    """Refuse ``pos_coeffs`` that do not integrate ``accel_coeffs`` or miss the problem's boundary states.

    Parameters
    ----------
    problem : Problem
        The document's problem.
    accel, pos : ndarray, shape (N, D, K+1) and (N, D, K+3)
        The stored ``accel_coeffs`` and ``pos_coeffs`` (monomial, t in seconds).
    ctx : Doc
    root : str, default "$"
        Where the coefficients are in the document.
    problem_path : str, default "$.problem"
        Where the problem is, for messages.
    """
    scale = 1.0 + float(np.max(np.abs(pos)))
    k = np.arange(accel.shape[2])
    expected = accel / ((k + 1) * (k + 2))
    bad = np.abs(pos[:, :, 2:] - expected) > 1e-9 * (1.0 + np.abs(expected))
    if np.any(bad):
        i, a, c = (int(x) for x in np.argwhere(bad)[0])
        raise ctx.fail(f"{root}.pos_coeffs[{i}][{a}][{c + 2}]", "does not integrate accel_coeffs twice")
    for c, name, target in ((0, "p", problem.initial.p), (1, "v", problem.initial.v)):
        bad = np.abs(pos[:, :, c] - target) > 1e-9 * scale
        if np.any(bad):
            i, a = (int(x) for x in np.argwhere(bad)[0])
            raise ctx.fail(
                f"{root}.pos_coeffs[{i}][{a}][{c}]", f"does not match {problem_path}.initial.{name}[{i}][{a}]"
            )
    end = polyval(pos, problem.T)
    bad = np.abs(end - problem.final.p) > 1e-6 * scale
    if np.any(bad):
        i, a = (int(x) for x in np.argwhere(bad)[0])
        raise ctx.fail(
            f"{root}.pos_coeffs[{i}]", f"p(T) = {end[i, a]:.9g} does not reach {problem_path}.final.p[{i}][{a}]"
        )


def load_solution(path_or_dict: PathLike | Mapping[str, Any]) -> Solution:
    """Load a solution document (file or decoded dict); see :func:`solution_from_dict`.

    Parameters
    ----------
    path_or_dict : str or os.PathLike or dict
        A file, or a document already decoded.

    Returns
    -------
    Solution
        Evaluates without re-solving.
    """
    doc, source = read_document(path_or_dict)
    return solution_from_dict(doc, source)


def dump_solution(solution: Any, path: PathLike) -> Path:
    """Write a solution (solver result or record) as a solution document, atomically; return the path.

    Parameters
    ----------
    solution : Solution
        A solver result (or a record with the same fields).
    path : str or os.PathLike
        The file (its directory is made if missing).

    Returns
    -------
    pathlib.Path
        The file written.
    """
    return write_json_atomic(solution_to_dict(solution), path)
