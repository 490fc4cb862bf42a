"""Problem and formation-set documents (``"frpqp.problem"``, ``"frpqp.formations"``)."""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..hybrid.formations import Formation
from ..obstacles import OBSTACLE_KINDS, obstacle_to_dict
from ..problem import Configuration, Problem, Region
from .document import VERSION, Doc, PathLike, json_type, read_document, tolist, write_json_atomic

__all__ = [
    "PROBLEM_FORMAT",
    "FORMATIONS_FORMAT",
    "problem_to_dict",
    "problem_from_dict",
    "load_problem",
    "dump_problem",
    "problem_body",
    "geometry_body",
    "formations_to_dict",
    "formations_from_dict",
    "load_formations",
    "dump_formations",
]

PROBLEM_FORMAT = "frpqp.problem"
FORMATIONS_FORMAT = "frpqp.formations"


def problem_to_dict(problem: Problem) -> dict[str, Any]:
    """Return the problem document of ``problem`` (a JSON-ready dict).

    Parameters
    ----------
    problem : Problem

    Returns
    -------
    dict
    """
    if not isinstance(problem, Problem):
        raise InputError(f"problem: expected a frpqp.Problem, got {type(problem).__name__}")

    def cfg(c: Configuration) -> dict[str, Any]:
        out: dict[str, Any] = {"p": tolist(c.p)}
        # Rest (zero) velocities and accelerations are the default: leave them out.
        if np.any(c.v):
            out["v"] = tolist(c.v)
        if np.any(c.a):
            out["a"] = tolist(c.a)
        return out

    w = np.asarray(problem.W)
    doc: dict[str, Any] = {
        "format": PROBLEM_FORMAT,
        "version": VERSION,
        "initial": cfg(problem.initial),
        "final": cfg(problem.final),
        "T": problem.T,
        "eps": problem.eps,
        "K": problem.K,
        "W": None if np.all(w == 1.0) else tolist(w),
        "a_max": problem.a_max,
        "v_max": problem.v_max,
        "regions": [
            {"vehicle": r.vehicle, "lower": tolist(r.lower), "upper": tolist(r.upper)} for r in problem.regions
        ],
        "samples": problem.samples,
        "ellipsoid": None if problem.ellipsoid is None else list(problem.ellipsoid),
        "obstacles": [obstacle_to_dict(o) for o in problem.obstacles],
    }
    return doc


_PROBLEM_REQUIRED = ("format", "version", "initial", "final", "T", "eps")
_PROBLEM_OPTIONAL = ("K", "W", "a_max", "v_max", "regions", "samples", "ellipsoid", "obstacles")


def problem_body(doc: Any, ctx: Doc, root: str) -> Problem:
    """Validate the problem document at ``root`` (a whole document, or one nested in another).

    Parameters
    ----------
    doc : object
        The decoded problem object.
    ctx : Doc
        The document being read (its source name, for messages).
    root : str
        Where it is in the document (``$``, or e.g. ``$.problem``).
    """
    d = ctx.obj(doc, root)
    ctx.header(d, PROBLEM_FORMAT, root)
    ctx.fields(d, root, _PROBLEM_REQUIRED, _PROBLEM_OPTIONAL)
    shape: tuple[int | None, int | None] = (None, None)
    configs = {}
    for name in ("initial", "final"):
        c = ctx.fields(d[name], f"{root}.{name}", ("p",), ("v", "a"))
        p = ctx.array(c["p"], f"{root}.{name}.p", shape)
        shape = (p.shape[0], p.shape[1])
        va = {k: ctx.array(c[k], f"{root}.{name}.{k}", shape) for k in ("v", "a") if c.get(k) is not None}
        configs[name] = (p, va)
    n, dim = shape
    assert n is not None and dim is not None
    T = ctx.number(d["T"], f"{root}.T", positive=True)
    eps = ctx.number(d["eps"], f"{root}.eps", positive=True)
    K = ctx.integer(d.get("K", 4), f"{root}.K", minimum=4)
    W: Any = d.get("W")
    if W is not None:
        wpath = f"{root}.W"
        if isinstance(W, list) and W and isinstance(W[0], list):
            W = ctx.array(W, wpath, (n, dim))
        elif isinstance(W, list):
            W = ctx.array(W, wpath, (n,))
        else:
            W = ctx.number(W, wpath)
        if np.any(np.asarray(W) <= 0):
            raise ctx.fail(wpath, "weights must be positive")
    a_max = ctx.optional_number(d.get("a_max"), f"{root}.a_max", positive=True)
    v_max = ctx.optional_number(d.get("v_max"), f"{root}.v_max", positive=True)
    regions = []
    raw_regions = d.get("regions")
    if raw_regions is None:
        raw_regions = []
    if not isinstance(raw_regions, list):
        raise ctx.fail(f"{root}.regions", f"expected an array, got {json_type(raw_regions)}")
    for k, r in enumerate(raw_regions):
        rp = f"{root}.regions[{k}]"
        r = ctx.fields(r, rp, ("vehicle", "lower", "upper"))
        vehicle = ctx.vehicle(r["vehicle"], f"{rp}.vehicle", n)
        lower = ctx.array(r["lower"], f"{rp}.lower", (dim,))
        upper = ctx.array(r["upper"], f"{rp}.upper", (dim,))
        bad = np.flatnonzero(upper <= lower)
        if bad.size:
            raise ctx.fail(f"{rp}.upper[{int(bad[0])}]", "every upper bound must exceed its lower bound")
        regions.append(Region(vehicle, lower, upper))
    samples = d.get("samples")
    if samples is not None:
        samples = ctx.integer(samples, f"{root}.samples", minimum=2)
    geo = geometry_body(d, ctx, root, dim)
    try:
        return Problem(
            initial=Configuration(configs["initial"][0], **configs["initial"][1]),
            final=Configuration(configs["final"][0], **configs["final"][1]),
            T=T,
            eps=eps,
            K=K,
            W=W,
            a_max=a_max,
            v_max=v_max,
            regions=tuple(regions),
            samples=samples,
            ellipsoid=geo[0],
            obstacles=tuple(geo[1]),
        )
    except InputError as exc:
        # The problem layer names its argument first ("initial: vehicles 0 and 1 ..."):
        # turn that name into the field's JSON path.
        head, sep, rest = str(exc).partition(": ")
        if sep and head.replace("_", "").isalpha():
            raise ctx.fail(f"{root}.{head}", rest) from exc
        raise ctx.fail(root, str(exc)) from exc


def geometry_body(d: Mapping[str, Any], ctx: Doc, root: str, dim: int) -> tuple[Any, list[Any]]:
    """The optional ``ellipsoid`` (null or D positive scales) and ``obstacles`` fields at ``root``, checked.

    Returns the ellipsoid (a list or None) and the obstacles (their classes' instances).

    Parameters
    ----------
    d : mapping
        The object that holds the fields.
    ctx : Doc
        The document being read (its source name, for messages).
    root : str
        Where ``d`` is in the document.
    dim : int
        The problem's dimension D.
    """
    ellipsoid = d.get("ellipsoid")
    if ellipsoid is not None:
        ellipsoid = ctx.array(ellipsoid, f"{root}.ellipsoid", (dim,)).tolist()
        bad = [k for k, x in enumerate(ellipsoid) if not 1e-3 <= x <= 1e3]
        if bad:
            raise ctx.fail(f"{root}.ellipsoid[{bad[0]}]", "every axis scale must be positive, between 1e-3 and 1e3")
    raw = d.get("obstacles")
    raw = [] if raw is None else raw
    if not isinstance(raw, list):
        raise ctx.fail(f"{root}.obstacles", f"expected an array, got {json_type(raw)}")
    obstacles = []
    for k, o in enumerate(raw):
        op = f"{root}.obstacles[{k}]"
        o = ctx.fields(o, op, ("kind", "center", "radius"))
        kind = OBSTACLE_KINDS.get(o["kind"]) if isinstance(o["kind"], str) else None
        if kind is None:
            raise ctx.fail(f"{op}.kind", f"expected one of {sorted(OBSTACLE_KINDS)}, got {o['kind']!r}")
        size = 2 if o["kind"] == "cylinder" else dim
        center = ctx.array(o["center"], f"{op}.center", (size,))
        radius = ctx.number(o["radius"], f"{op}.radius", positive=True)
        obstacles.append(kind(center, radius))
    return ellipsoid, obstacles


def problem_from_dict(doc: Mapping[str, Any], source: str | None = None) -> Problem:
    """Validate a problem document and build the :class:`Problem`.

    Parameters
    ----------
    doc : Mapping
        A decoded problem document.
    source : str, optional
        File name, for messages.

    Returns
    -------
    Problem

    Raises
    ------
    DocumentError
        The first field that does not follow the schema, by its JSON path.
    """
    ctx = Doc(source)
    return problem_body(dict(doc) if isinstance(doc, Mapping) else doc, ctx, "$")


def load_problem(path_or_dict: PathLike | Mapping[str, Any]) -> Problem:
    """Load a problem document from a file (or a decoded dict).

    Parameters
    ----------
    path_or_dict : str, os.PathLike or Mapping

    Returns
    -------
    Problem

    Raises
    ------
    DocumentError
        Unreadable, malformed or truncated JSON, a wrong format or version, or a
        field that does not follow the schema (named by its JSON path).
    """
    doc, source = read_document(path_or_dict)
    return problem_from_dict(doc, source)


def dump_problem(problem: Problem, path: PathLike) -> Path:
    """Write ``problem`` as a problem document, atomically; return the path.

    Parameters
    ----------
    problem : Problem
    path : str or os.PathLike
        The file (its directory is made if missing).

    Returns
    -------
    pathlib.Path
        The file written.
    """
    return write_json_atomic(problem_to_dict(problem), path)


# --------------------------------------------------------------------------- formation sets


def _as_formations(formations: Any) -> list[Formation]:
    if isinstance(formations, Formation):
        return [formations]
    if isinstance(formations, Mapping):
        out = []
        for name, f in formations.items():
            if isinstance(f, Formation):
                if f.name != name:
                    raise InputError(f"formations[{name!r}]: the formation is named {f.name!r}")
                out.append(f)
            else:
                out.append(Formation(str(name), f))
        return out
    if isinstance(formations, Sequence) and all(isinstance(f, Formation) for f in formations):
        return list(formations)
    raise InputError(
        "formations: expected a Formation, a sequence of them or a mapping name -> offsets, "
        f"got {type(formations).__name__}"
    )


def formations_to_dict(formations: Any) -> dict[str, Any]:
    """Return the formation-set document of a set of formations.

    Parameters
    ----------
    formations : Mapping of str to Formation or array_like (N, D), or sequence of Formation
        The set; every formation has the same shape (N, D).

    Returns
    -------
    dict
    """
    forms = _as_formations(formations)
    if not forms:
        raise InputError("formations: expected at least one formation")
    names = [f.name for f in forms]
    if len(set(names)) != len(names):
        raise InputError(f"formations: names must be unique, got {names}")
    shapes = sorted({f.offsets.shape for f in forms})
    if len(shapes) != 1:
        raise InputError(f"formations: every formation needs the same shape (N, D), got {shapes}")
    return {
        "format": FORMATIONS_FORMAT,
        "version": VERSION,
        "dimension": int(shapes[0][1]),
        "formations": {f.name: tolist(f.offsets) for f in forms},
    }


def formations_from_dict(doc: Mapping[str, Any], source: str | None = None) -> dict[str, Formation]:
    """Validate a formation-set document.

    Parameters
    ----------
    doc : Mapping
        A decoded formation-set document.
    source : str, optional
        File name, for messages.

    Returns
    -------
    dict of str to Formation
        The formations by name, in document order.
    """
    ctx = Doc(source)
    d = ctx.obj(dict(doc) if isinstance(doc, Mapping) else doc, "$")
    ctx.header(d, FORMATIONS_FORMAT)
    ctx.fields(d, "$", ("format", "version", "dimension", "formations"))
    dim = ctx.integer(d["dimension"], "$.dimension", minimum=1)
    forms = ctx.obj(d["formations"], "$.formations")
    if not forms:
        raise ctx.fail("$.formations", "expected at least one formation")
    n: int | None = None
    out: dict[str, Formation] = {}
    for name, value in forms.items():
        path = f"$.formations.{name}" if name.isidentifier() else f"$.formations[{json.dumps(name)}]"
        arr = ctx.array(value, path, (n, dim))
        n = arr.shape[0]
        try:
            out[name] = Formation(name, arr)
        except InputError as exc:
            raise ctx.fail(path, str(exc)) from exc
    return out


def load_formations(path_or_dict: PathLike | Mapping[str, Any]) -> dict[str, Formation]:
    """Load a formation-set document; see :func:`formations_from_dict`.

    Parameters
    ----------
    path_or_dict : str or os.PathLike or dict
        A file, or a document already decoded.

    Returns
    -------
    dict of str to Formation
        In the document's order.
    """
    doc, source = read_document(path_or_dict)
    return formations_from_dict(doc, source)


def dump_formations(formations: Any, path: PathLike) -> Path:
    """Write a formation set atomically (see :func:`formations_to_dict`); return the path.

    Parameters
    ----------
    formations : dict of str to Formation, or sequence of Formation
    path : str or os.PathLike
        The file (its directory is made if missing).

    Returns
    -------
    pathlib.Path
        The file written.
    """
    return write_json_atomic(formations_to_dict(formations), path)
