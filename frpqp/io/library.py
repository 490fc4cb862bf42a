"""Library documents (``"frpqp.library"``) and the file a library build keeps its progress in.

Schema (``"format": "frpqp.library"``, ``"version": 1``)::

    {"format": "frpqp.library", "version": 1,
     "params": {"T": 30.0, "eps": 10.0, "K": 4,
                "W": null | [[w_id, ...], ...],          # (N, D) weights, null = identity
                "a_max": null | number, "v_max": null | number,
                "center": null | [x, y],                 # the frame of "regions"
                "regions": [{"vehicle": 0, "lower": [..], "upper": [..]}],   # absolute
                "backend": "auto", "tol": 1e-04, "max_iter": 100,
                "ellipsoid": null | [s_1, ..., s_D],          # separation norm ||(p_i - p_j) / s|| (optional)
                "obstacles": [{"kind": "sphere", "center": [..], "radius": r},   # absolute, like "regions"
                              {"kind": "cylinder", "center": [x, y], "radius": r}]},  # (optional)
     "formations": {"line": [[x, y], ...], ...},          # offsets (N, D), in build order
     "edges": [                                           # sorted by (from, to) formation order
        {"from": "line", "to": "diamond", "status": "ok",
         "T": 30.0, "cost": 0.123,
         "accel_coeffs": [[[a_0, ..., a_K], ...], ...],  # (N, D, K+1), ascending powers of t (s)
         "pos_coeffs":   [[[p_0, ..., p_K+2], ...], ...],  # (N, D, K+3), relative to the center
         "legendre_coeffs": [[[...]]],                    # optional, as in a solution document
         "certificate": {...},                            # as in a solution document
         "iterations": 3, "solve_time": 0.004, "solver_status": "converged"},
        {"from": "line", "to": "wedge", "status": "infeasible",
         "kind": "separation", "message": "..."}]}

An edge's body is checked like a solution's (:func:`~frpqp.io.solution.coefficients_body`)
against the problem its formations and the parameters give
(:func:`~frpqp.hybrid.library.edge_problem`).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..errors import InputError, LibraryDocumentError, LibraryNotFoundError
from ..hybrid.formations import Formation
from ..hybrid.library import Library, Reconfiguration, edge_problem
from ..obstacles import obstacle_to_dict
from ..trajectory import Trajectory
from .document import (
    VERSION,
    Doc,
    DocumentError,
    DocumentNotFoundError,
    PathLike,
    encode_number,
    read_document,
    remove_stale_temporaries,
    tolist,
    write_json_atomic,
)
from .problems import geometry_body
from .solution import certificate_body, certificate_to_dict, coefficients_body, verified_certificate

__all__ = [
    "LIBRARY_FORMAT",
    "LibraryDocumentError",
    "LibraryNotFoundError",
    "library_to_dict",
    "library_from_dict",
    "load_library",
    "dump_library",
    "LibraryFile",
]

LIBRARY_FORMAT = "frpqp.library"


def _edge_to_dict(rec: Reconfiguration) -> dict[str, Any]:
    return {
        "from": rec.start,
        "to": rec.goal,
        "status": "ok",
        "T": rec.T,
        "cost": rec.cost,
        "accel_coeffs": tolist(rec.accel_coeffs),
        "pos_coeffs": tolist(rec.pos_coeffs),
        "legendre_coeffs": tolist(rec.coef),
        "certificate": certificate_to_dict(rec.certificate),
        "iterations": rec.iterations,
        "solve_time": encode_number(rec.solve_time),
        "solver_status": rec.status,
    }


def library_to_dict(library: Library) -> dict[str, Any]:
    """Return the library document of ``library`` (a JSON-ready dict).

    Parameters
    ----------
    library : Library

    Returns
    -------
    dict
        JSON-ready.
    """
    if not isinstance(library, Library):
        raise InputError(f"library: expected a frpqp Library, got {type(library).__name__}")
    order = {name: k for k, name in enumerate(library.formations)}
    edges: list[dict[str, Any]] = [_edge_to_dict(e) for e in library.entries.values()]
    for (a, b), why in library.failures.items():
        kind, _, message = why.partition(": ")
        edges.append({"from": a, "to": b, "status": "infeasible", "kind": kind, "message": message})
    edges.sort(key=lambda e: (order[e["from"]], order[e["to"]]))
    return {
        "format": LIBRARY_FORMAT,
        "version": VERSION,
        "params": library.params,
        "formations": {k: tolist(f.offsets) for k, f in library.formations.items()},
        "edges": edges,
    }


_PARAMS = ("T", "eps", "K", "W", "a_max", "v_max", "center", "regions", "backend", "tol", "max_iter")
_PARAMS_OPTIONAL = ("ellipsoid", "obstacles")  # libraries written before them have neither: read as null and []
_EDGE_REQUIRED = ("from", "to", "status", "T", "cost", "accel_coeffs", "pos_coeffs", "certificate")
_EDGE_OPTIONAL = ("iterations", "solve_time", "solver_status", "legendre_coeffs")


def _params(ctx: Doc, p: Any, n: int, dim: int) -> dict[str, Any]:
    p = ctx.fields(p, "$.params", _PARAMS, _PARAMS_OPTIONAL)
    for key in ("K", "max_iter"):
        if isinstance(p[key], bool) or not isinstance(p[key], int):
            raise ctx.fail(f"$.params.{key}", f"expected an integer, got {p[key]!r}")
    for key in ("T", "eps", "tol"):
        ctx.number(p[key], f"$.params.{key}", positive=True)
    for key in ("a_max", "v_max"):
        ctx.optional_number(p[key], f"$.params.{key}", positive=True)
    if p["W"] is not None:
        ctx.array(p["W"], "$.params.W", (n, dim))
    if p["center"] is not None:
        ctx.array(p["center"], "$.params.center", (dim,))
    if not isinstance(p["regions"], list):
        raise ctx.fail("$.params.regions", "expected a list")
    for k, r in enumerate(p["regions"]):
        r = ctx.fields(r, f"$.params.regions[{k}]", ("vehicle", "lower", "upper"))
        ctx.vehicle(r["vehicle"], f"$.params.regions[{k}].vehicle", n)
        ctx.array(r["lower"], f"$.params.regions[{k}].lower", (dim,))
        ctx.array(r["upper"], f"$.params.regions[{k}].upper", (dim,))
    ctx.string(p["backend"], "$.params.backend")
    out = dict(p)
    ellipsoid, obstacles = geometry_body(p, ctx, "$.params", dim)
    out["ellipsoid"], out["obstacles"] = ellipsoid, [obstacle_to_dict(o) for o in obstacles]
    return out


def _edge(
    ctx: Doc, e: dict[str, Any], where: str, forms: dict[str, Formation], params: dict[str, Any]
) -> Reconfiguration:
    e = ctx.fields(e, where, _EDGE_REQUIRED, _EDGE_OPTIONAL)
    T = ctx.number(e["T"], f"{where}.T", positive=True)
    a, b = e["from"], e["to"]
    try:
        problem = edge_problem(params, forms[a].offsets, forms[b].offsets, T=T)
    except InputError as exc:
        raise ctx.fail(where, f"the edge's problem is invalid: {exc}") from None
    coef = coefficients_body(e, ctx, where, problem, shape_first=True, problem_path=f"$.formations.{a}->{b}")
    stored = certificate_body(e["certificate"], ctx, f"{where}.certificate", problem.n_vehicles, len(problem.obstacles))
    return Reconfiguration(
        problem=problem,
        coef=coef,
        certificate=verified_certificate(Trajectory(problem, coef), stored, ctx, f"{where}.certificate"),
        iterations=ctx.integer(e.get("iterations", 0), f"{where}.iterations", minimum=0),
        status=ctx.string(e.get("solver_status", ""), f"{where}.solver_status"),
        solve_time=ctx.number(e.get("solve_time", "nan"), f"{where}.solve_time", extended=True),
        backend=str(params["backend"]),
        start=a,
        goal=b,
    )


def library_from_dict(doc: Mapping[str, Any], source: str | None = None) -> Library:
    """Validate a library document and build the :class:`~frpqp.hybrid.library.Library`.

    Parameters
    ----------
    doc : dict
        A decoded library document.
    source : str or None
        The file it came from, for messages.

    Returns
    -------
    Library

    Raises
    ------
    LibraryDocumentError
        The first field that does not follow the schema, by its JSON path.
    """
    ctx = Doc(source, error=LibraryDocumentError)
    d = ctx.obj(dict(doc) if isinstance(doc, Mapping) else doc, "$")
    ctx.header(d, LIBRARY_FORMAT)
    ctx.fields(d, "$", ("format", "version", "params", "formations", "edges"))
    raw = ctx.obj(d["formations"], "$.formations")
    if not raw:
        raise ctx.fail("$.formations", "expected a non-empty object of name -> offsets")
    forms: dict[str, Formation] = {}
    shape: tuple[int | None, int | None] = (None, None)
    for name, off in raw.items():
        arr = ctx.array(off, f"$.formations.{name}", shape)
        shape = (arr.shape[0], arr.shape[1])
        try:
            forms[name] = Formation(name, arr)
        except InputError as exc:
            raise ctx.fail(f"$.formations.{name}", str(exc)) from None
    n, dim = shape
    assert n is not None and dim is not None
    params = _params(ctx, d["params"], n, dim)
    if not isinstance(d["edges"], list):
        raise ctx.fail("$.edges", "expected a list")
    entries: dict[tuple[str, str], Reconfiguration] = {}
    failures: dict[tuple[str, str], str] = {}
    for k, e in enumerate(d["edges"]):
        where = f"$.edges[{k}]"
        e = ctx.obj(e, where)
        for key in ("from", "to"):
            if not isinstance(e.get(key), str) or e.get(key) not in forms:
                raise ctx.fail(f"{where}.{key}", f"expected one of {list(forms)}, got {e.get(key)!r}")
        pair = (e["from"], e["to"])
        if pair[0] == pair[1]:
            raise ctx.fail(f"{where}.to", f"an edge needs two different formations, got {pair}")
        if pair in entries or pair in failures:
            raise ctx.fail(where, f"duplicate edge {pair[0]!r} -> {pair[1]!r}")
        status = e.get("status")
        if status == "ok":
            entries[pair] = _edge(ctx, e, where, forms, params)
        elif status == "infeasible":
            e = ctx.fields(e, where, ("from", "to", "status", "kind", "message"))
            kind, message = ctx.string(e["kind"], f"{where}.kind"), ctx.string(e["message"], f"{where}.message")
            failures[pair] = f"{kind}: {message}"
        else:
            raise ctx.fail(f"{where}.status", f"expected 'ok' or 'infeasible', got {status!r}")
    return Library(forms, params, entries, failures)


def load_library(path_or_dict: PathLike | Mapping[str, Any]) -> Library:
    """Read and validate a library document (file or decoded dict); see :func:`library_from_dict`.

    Parameters
    ----------
    path_or_dict : str or os.PathLike or dict
        A file, or a document already decoded.

    Returns
    -------
    Library

    Raises
    ------
    LibraryNotFoundError
        No such file.
    LibraryDocumentError
        The file is not valid JSON or breaks the schema; the message names the field.
    """
    try:
        doc, source = read_document(path_or_dict)
    except DocumentNotFoundError:
        raise LibraryNotFoundError("$", "no such file", str(path_or_dict)) from None
    except DocumentError as exc:
        raise LibraryDocumentError("$", f"{path_or_dict} is not valid JSON ({exc})", exc.source) from None
    return library_from_dict(doc, source)


def dump_library(library: Library, path: PathLike) -> Path:
    """Write a library as a library document, atomically; return the path.

    Parameters
    ----------
    library : Library
    path : str or os.PathLike
        The file (its directory is made if missing).

    Returns
    -------
    pathlib.Path
        The file written.
    """
    return write_json_atomic(library_to_dict(library), path)


class LibraryFile:
    """A library build's store: one library document, rewritten atomically after every edge.

    Parameters
    ----------
    path : str or os.PathLike
        The file. When it exists, :meth:`load` gives the library to resume from; the
        temporary files an interrupted (even SIGKILLed) write left beside it are removed
        then.

    Examples
    --------
    >>> from frpqp.hybrid.library import build_library          # doctest: +SKIP
    >>> lib = build_library(forms, store=LibraryFile("lib.json"))  # doctest: +SKIP
    """

    def __init__(self, path: PathLike) -> None:
        self.path = Path(path)

    def load(self) -> Library | None:
        """The library in the file, or None when there is no file."""
        remove_stale_temporaries(self.path)
        if not self.path.exists():
            return None
        return load_library(self.path)

    def save(self, library: Library) -> Path:
        """Rewrite the file with ``library``.

        Parameters
        ----------
        library : Library

        Returns
        -------
        pathlib.Path
            The file written.
        """
        return dump_library(library, self.path)

    def __repr__(self) -> str:
        return f"LibraryFile({str(self.path)!r})"
