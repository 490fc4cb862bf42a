"""JSON documents: problems, formation sets and solutions, versioned and validated.

Every document is a JSON object with two header fields,

``"format"``
    ``"frpqp.problem"``, ``"frpqp.formations"`` or ``"frpqp.solution"``;
``"version"``
    the integer :data:`VERSION` (a loader refuses any other).

and a body whose schema the loader enforces: unknown fields, missing fields,
wrong types, ragged or mis-shaped arrays, NaN and infinities are refused with a
:class:`DocumentError` whose message starts with the JSON path of the offending
field (``$.initial.p[2]: expected 2 numbers, got 3``). Nothing is ever
unpickled; floats are written with ``repr`` precision, so a save and a load give
back the same numbers bit for bit. Writes are atomic (a temporary file in the
target directory, then :func:`os.replace`), so a reader never sees half a file.

Problem document (``"frpqp.problem"``)::

    {"format": "frpqp.problem", "version": 1,
     "initial": {"p": [[x, y], ...], "v": [[...]], "a": [[...]]},   # v, a optional (rest)
     "final":   {"p": [[x, y], ...]},
     "T": 30.0, "eps": 10.0,
     "K": 4,                                   # optional, default 4
     "W": null | w | [w_i, ...] | [[w_id, ...], ...],   # optional, default identity
     "a_max": null | number, "v_max": null | number,    # optional
     "regions": [{"vehicle": 0, "lower": [..], "upper": [..]}],  # optional
     "samples": null | integer}                # optional

Formation-set document (``"frpqp.formations"``)::

    {"format": "frpqp.formations", "version": 1, "dimension": 2,
     "formations": {"line": [[dx, dy], ...], ...}}   # offsets around the group center

Every formation of a set has the same number of vehicles and ``dimension``
columns.

Solution document (``"frpqp.solution"``)::

    {"format": "frpqp.solution", "version": 1,
     "problem": {... a problem document ...},
     "accel_coeffs": [N][D][K+1], "pos_coeffs": [N][D][K+3],   # ascending powers of t (s)
     "legendre_coeffs": [N][D][K+1],                          # optional, see below
     "cost": J, "status": "...", "iterations": n, "solve_time": seconds,
     "certificate": {every field of frpqp.certificate.Certificate, see CERTIFICATE_SCHEMA},
     "history": [{"cost": .., "violation": .., "rows": ..}, ...],         # optional
     "backend": "osqp", "permutation": null | [slot of each vehicle]}     # optional

The loader also checks that ``pos_coeffs`` integrates ``accel_coeffs`` and meets
the problem's boundary conditions, so a solution cannot be paired with the wrong
problem unnoticed. A loaded solution is a :class:`frpqp.Solution`, as
:func:`frpqp.solve` returns it: it evaluates positions, velocities and
accelerations without re-solving. ``legendre_coeffs`` (optional) are the solver's
own shifted-Legendre input coefficients in s = t / T; with them the loaded solution
is bit for bit the saved one, without them they are recomputed from ``accel_coeffs``.
The stored ``cost`` must be the energy of the coefficients. The certificate's
infinities (minimum separation of one vehicle, region excess without regions)
are written as the strings ``"inf"`` and ``"-inf"``; non-finite history entries
as ``null``.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .basis import from_paper, to_paper
from .errors import InputError
from .hybrid.formations import Formation
from .poly import polyval
from .problem import Configuration, Problem, Region
from .solution import Certificate, Solution

__all__ = [
    "VERSION",
    "DocumentError",
    "DocumentNotFoundError",
    "CERTIFICATE_SCHEMA",
    "load_problem",
    "dump_problem",
    "problem_to_dict",
    "problem_from_dict",
    "load_formations",
    "dump_formations",
    "formations_to_dict",
    "formations_from_dict",
    "load_solution",
    "dump_solution",
    "solution_to_dict",
    "solution_from_dict",
    "read_document",
    "write_json_atomic",
    "write_text_atomic",
    "dumps",
]

VERSION = 1
"""Schema version written into, and required of, every document."""

PROBLEM_FORMAT = "frpqp.problem"
FORMATIONS_FORMAT = "frpqp.formations"
SOLUTION_FORMAT = "frpqp.solution"

Array = NDArray[np.float64]
PathLike = str | os.PathLike[str]


class DocumentError(InputError):
    """A document that cannot be read or does not follow its schema.

    Attributes
    ----------
    path : str
        JSON path of the offending field (``"$"`` for the whole document).
    source : str or None
        The file it came from, if any.
    """

    def __init__(self, path: str, message: str, source: str | None = None) -> None:
        self.path = path
        self.source = source
        where = f"{source}: " if source else ""
        super().__init__(f"{where}{path}: {message}")


class DocumentNotFoundError(DocumentError, FileNotFoundError):
    """The document's file does not exist."""


# --------------------------------------------------------------------------- reading


def _refuse_constant(name: str) -> float:
    raise ValueError(f"{name} is not valid JSON (non-finite numbers are refused)")


def _parse(text: str, source: str | None) -> Any:
    try:
        return json.loads(text, parse_constant=_refuse_constant)
    except json.JSONDecodeError as exc:
        truncated = exc.pos >= len(text.rstrip())
        what = "truncated JSON (the document ends early)" if truncated else "malformed JSON"
        where = f"line {exc.lineno} column {exc.colno}"
        raise DocumentError("$", f"{what}: {exc.msg} at {where}", source) from None
    except ValueError as exc:
        raise DocumentError("$", str(exc), source) from None
    except RecursionError:
        raise DocumentError("$", "nested too deeply to be a frpqp document", source) from None


def read_document(path_or_dict: PathLike | Mapping[str, Any]) -> tuple[dict[str, Any], str | None]:
    """Read a JSON object from a file, or take a mapping as already parsed.

    Parameters
    ----------
    path_or_dict : str, os.PathLike or Mapping
        A file path, or the decoded document.

    Returns
    -------
    doc : dict
        The document.
    source : str or None
        The file name (for messages), ``None`` for a mapping.

    Raises
    ------
    DocumentNotFoundError
        The file does not exist.
    DocumentError
        The file cannot be read, is not UTF-8, is not JSON, or is not a JSON object.
    """
    if isinstance(path_or_dict, Mapping):
        return dict(path_or_dict), None
    if not isinstance(path_or_dict, (str, os.PathLike)):
        raise DocumentError(
            "$", f"expected a file path or a dict, got {type(path_or_dict).__name__}"
        )
    source = os.fspath(path_or_dict)
    try:
        text = Path(source).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise DocumentNotFoundError("$", "no such file", source) from None
    except UnicodeDecodeError as exc:
        raise DocumentError("$", f"not UTF-8 text (byte {exc.start})", source) from None
    except OSError as exc:
        raise DocumentError("$", f"cannot read the file: {exc.strerror or exc}", source) from None
    doc = _parse(text, source)
    if not isinstance(doc, dict):
        raise DocumentError("$", f"expected a JSON object, got {_json_type(doc)}", source)
    return doc, source


def write_json_atomic(doc: Mapping[str, Any], path: PathLike) -> Path:
    """Write ``doc`` as JSON to ``path`` atomically.

    The text goes to a temporary file in the same directory, is flushed to disk,
    and replaces ``path`` in one :func:`os.replace`: a reader sees the old file or
    the new one, never a part.

    Parameters
    ----------
    doc : Mapping
        A JSON-serialisable document (finite numbers only).
    path : str or os.PathLike
        Destination file; missing parent directories are created.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    return write_text_atomic(dumps(doc) + "\n", path)


def dumps(doc: Any) -> str:
    """Format a document as JSON that people can read and diff.

    Objects are indented one key a line; an array of numbers stays on one line, so
    an (N, D) array is N lines. Numbers keep ``repr`` precision; NaN and infinities
    are refused (``ValueError``).
    """
    return _format(doc, "")


def _format(value: Any, indent: str) -> str:
    inner = indent + "  "
    if isinstance(value, Mapping):
        if not value:
            return "{}"
        items = [f"{inner}{json.dumps(str(k))}: {_format(v, inner)}" for k, v in value.items()]
        return "{\n" + ",\n".join(items) + "\n" + indent + "}"
    if isinstance(value, (list, tuple)):
        if not value or not any(isinstance(v, (list, tuple, Mapping)) for v in value):
            return json.dumps(list(value), allow_nan=False, separators=(", ", ": "))
        return "[\n" + ",\n".join(inner + _format(v, inner) for v in value) + "\n" + indent + "]"
    return json.dumps(value, allow_nan=False)


def write_text_atomic(text: str, path: PathLike) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically, as :func:`write_json_atomic` does."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException:
        with _suppress_os_error():
            os.unlink(tmp)
        raise
    return target


class _suppress_os_error:
    def __enter__(self) -> None:
        return None

    def __exit__(self, et: type[BaseException] | None, *rest: object) -> bool:
        return et is not None and issubclass(et, OSError)


# --------------------------------------------------------------------------- schema helpers


def _json_type(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, (int, float)):
        return "a number"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, (list, tuple)):
        return "an array"
    if isinstance(value, dict):
        return "an object"
    return type(value).__name__


class _Doc:
    """Validation context: the source file and helpers that raise with JSON paths."""

    def __init__(self, source: str | None) -> None:
        self.source = source

    def fail(self, path: str, message: str) -> DocumentError:
        return DocumentError(path, message, self.source)

    def obj(self, value: Any, path: str) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise self.fail(path, f"expected an object, got {_json_type(value)}")
        for key in value:
            if not isinstance(key, str):
                raise self.fail(path, f"keys must be strings, got {key!r}")
        return value

    def fields(
        self, value: Any, path: str, required: Sequence[str], optional: Sequence[str] = ()
    ) -> dict[str, Any]:
        obj = self.obj(value, path)
        for key in required:
            if key not in obj:
                raise self.fail(f"{path}.{key}", "missing required field")
        allowed = set(required) | set(optional)
        for key in obj:
            if key not in allowed:
                raise self.fail(
                    f"{path}.{key}", f"unknown field; allowed fields are {sorted(allowed)}"
                )
        return obj

    def header(self, doc: dict[str, Any], fmt: str, root: str = "$") -> None:
        if "format" not in doc:
            raise self.fail(f"{root}.format", f"missing required field (expected {fmt!r})")
        if doc["format"] != fmt:
            raise self.fail(f"{root}.format", f"expected {fmt!r}, got {doc['format']!r}")
        if "version" not in doc:
            raise self.fail(f"{root}.version", f"missing required field (expected {VERSION})")
        version = doc["version"]
        if isinstance(version, bool) or not isinstance(version, int):
            raise self.fail(f"{root}.version", f"expected the integer {VERSION}, got {_json_type(version)}")
        if version != VERSION:
            raise self.fail(
                f"{root}.version", f"unsupported version {version}; this frpqp reads version {VERSION}"
            )

    def number(self, value: Any, path: str, *, positive: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(path, f"expected a number, got {_json_type(value)}")
        try:
            x = float(value)
        except OverflowError:
            raise self.fail(path, "number too large to be finite") from None
        if not math.isfinite(x):
            raise self.fail(path, f"expected a finite number, got {value!r}")
        if positive and x <= 0:
            raise self.fail(path, f"must be positive, got {x:g}")
        return x

    def optional_number(self, value: Any, path: str, *, positive: bool = False) -> float | None:
        return None if value is None else self.number(value, path, positive=positive)

    def integer(self, value: Any, path: str, *, minimum: int | None = None) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer():
                value = int(value)
            else:
                raise self.fail(path, f"expected an integer, got {_json_type(value)} {value!r}")
        if minimum is not None and value < minimum:
            raise self.fail(path, f"must be >= {minimum}, got {value}")
        return int(value)

    def vehicle(self, value: Any, path: str, n: int) -> int:
        i = self.integer(value, path, minimum=0)
        if i >= n:
            raise self.fail(path, f"vehicle {i} out of range for {n} vehicles")
        return i

    def index(self, value: Any, path: str, n: int) -> int:
        # Certificates use -1 for "no such vehicle" (one vehicle, no regions).
        i = self.integer(value, path, minimum=-1)
        if i >= n:
            raise self.fail(path, f"vehicle {i} out of range for {n} vehicles")
        return i

    def string(self, value: Any, path: str) -> str:
        if not isinstance(value, str):
            raise self.fail(path, f"expected a string, got {_json_type(value)}")
        return value

    def boolean(self, value: Any, path: str) -> bool:
        if not isinstance(value, bool):
            raise self.fail(path, f"expected true or false, got {_json_type(value)}")
        return value

    def array(self, value: Any, path: str, shape: tuple[int | None, ...]) -> Array:
        """Check a nested list of finite numbers of the given shape (``None``: any length >= 1)."""
        dims = list(shape)
        self._walk(value, path, dims, 0)
        return np.array(value, dtype=float)

    def _walk(self, value: Any, path: str, dims: list[int | None], level: int) -> None:
        if level == len(dims):
            self.number(value, path)
            return
        if not isinstance(value, list):
            depth = len(dims) - level
            want = "an array of numbers" if depth == 1 else f"a {depth}-D array (nested arrays)"
            raise self.fail(path, f"expected {want}, got {_json_type(value)}")
        n = dims[level]
        if n is None:
            if len(value) == 0:
                raise self.fail(path, "expected a non-empty array")
            dims[level] = n = len(value)
        if len(value) != n:
            inner = "numbers" if level == len(dims) - 1 else "entries"
            raise self.fail(path, f"expected {n} {inner}, got {len(value)}")
        for k, item in enumerate(value):
            self._walk(item, f"{path}[{k}]", dims, level + 1)


def _tolist(arr: ArrayLike) -> Any:
    return np.asarray(arr, dtype=float).tolist()


HistoryValue = float | int | bool | str | None


def _history_value(value: Any) -> HistoryValue:
    # History entries are scalars of the solve's log; JSON has no infinities: null.
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        x = float(value)
        return x if math.isfinite(x) else None
    return str(value)


# --------------------------------------------------------------------------- problems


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
        out: dict[str, Any] = {"p": _tolist(c.p)}
        # Rest (zero) velocities and accelerations are the default: leave them out.
        if np.any(c.v):
            out["v"] = _tolist(c.v)
        if np.any(c.a):
            out["a"] = _tolist(c.a)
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
        "W": None if np.all(w == 1.0) else _tolist(w),
        "a_max": problem.a_max,
        "v_max": problem.v_max,
        "regions": [
            {"vehicle": r.vehicle, "lower": _tolist(r.lower), "upper": _tolist(r.upper)}
            for r in problem.regions
        ],
        "samples": problem.samples,
    }
    return doc


_PROBLEM_REQUIRED = ("format", "version", "initial", "final", "T", "eps")
_PROBLEM_OPTIONAL = ("K", "W", "a_max", "v_max", "regions", "samples")


def _problem(doc: Any, ctx: _Doc, root: str) -> Problem:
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
        raise ctx.fail(f"{root}.regions", f"expected an array, got {_json_type(raw_regions)}")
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
        )
    except InputError as exc:
        # The problem layer names its argument first ("initial: vehicles 0 and 1 ..."):
        # turn that name into the field's JSON path.
        head, sep, rest = str(exc).partition(": ")
        if sep and head.replace("_", "").isalpha():
            raise ctx.fail(f"{root}.{head}", rest) from exc
        raise ctx.fail(root, str(exc)) from exc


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
    ctx = _Doc(source)
    return _problem(dict(doc) if isinstance(doc, Mapping) else doc, ctx, "$")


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
    """Write ``problem`` as a problem document, atomically; return the path."""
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
        "formations": {f.name: _tolist(f.offsets) for f in forms},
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
    ctx = _Doc(source)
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
    """Load a formation-set document; see :func:`formations_from_dict`."""
    doc, source = read_document(path_or_dict)
    return formations_from_dict(doc, source)


def dump_formations(formations: Any, path: PathLike) -> Path:
    """Write a formation set atomically (see :func:`formations_to_dict`); return the path."""
    return write_json_atomic(formations_to_dict(formations), path)


# --------------------------------------------------------------------------- solutions


# The certificate's fields and their JSON kinds; tests hold this table to
# frpqp.certificate.Certificate so the schema cannot drift from the class.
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
}
"""Certificate fields by kind: ``number`` (finite), ``extended`` (finite, ``"inf"`` or
``"-inf"``: the minimum separation of one vehicle, the region excess without regions),
``optional`` (number or null), ``index`` (integer, -1 for none), ``pair`` ([i, j]),
``bool``."""


def _extended(x: float) -> float | str:
    # JSON has no infinities; the certificate uses them for "nothing to check".
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return x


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
        certificate = _certificate_to_dict(cert)
    except (AttributeError, TypeError, ValueError) as exc:
        raise InputError(f"solution.certificate: not a frpqp certificate ({exc})") from None
    return {
        "format": SOLUTION_FORMAT,
        "version": VERSION,
        "problem": problem_to_dict(problem),
        "accel_coeffs": accel.tolist(),
        "pos_coeffs": pos.tolist(),
        **({"legendre_coeffs": _tolist(solution.coef)} if hasattr(solution, "coef") else {}),
        "cost": cost,
        "status": str(getattr(solution, "status", "unknown")),
        "iterations": int(getattr(solution, "iterations", 0)),
        "solve_time": float(getattr(solution, "solve_time", 0.0)),
        "certificate": certificate,
        "history": [
            {str(k): _history_value(v) for k, v in dict(h).items()} for h in getattr(solution, "history", ())
        ],
        "backend": str(getattr(solution, "backend", "") or ""),
        "permutation": _permutation_to_list(getattr(solution, "permutation", None)),
    }


def _permutation_to_list(perm: Any) -> list[int] | None:
    return None if perm is None else [int(i) for i in np.asarray(perm).ravel()]


_SOLUTION_REQUIRED = ("format", "version", "problem", "accel_coeffs", "pos_coeffs", "cost", "certificate",
                      "status")
_SOLUTION_OPTIONAL = ("iterations", "solve_time", "history", "backend", "permutation", "legendre_coeffs")
def _certificate_to_dict(cert: Any) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name, kind in CERTIFICATE_SCHEMA.items():
        value = getattr(cert, name)
        if kind == "pair":
            out[name] = [int(value[0]), int(value[1])]
        elif kind == "index":
            out[name] = int(value)
        elif kind == "bool":
            out[name] = bool(value)
        elif kind == "optional":
            out[name] = None if value is None else float(value)
        elif kind == "extended":
            out[name] = _extended(float(value))
        else:
            out[name] = float(value)
    return out


def _certificate(value: Any, ctx: _Doc, root: str, n: int) -> Certificate:
    c = ctx.fields(value, root, tuple(CERTIFICATE_SCHEMA))
    out: dict[str, Any] = {}
    for name, kind in CERTIFICATE_SCHEMA.items():
        v, path = c[name], f"{root}.{name}"
        if kind == "pair":
            if not isinstance(v, list) or len(v) != 2:
                raise ctx.fail(path, f"expected [i, j], got {_json_type(v)}")
            out[name] = tuple(ctx.index(x, f"{path}[{k}]", n) for k, x in enumerate(v))
        elif kind == "index":
            out[name] = ctx.index(v, path, n)
        elif kind == "bool":
            out[name] = ctx.boolean(v, path)
        elif kind == "optional":
            out[name] = ctx.optional_number(v, path)
        elif kind == "extended" and v in ("inf", "-inf"):
            out[name] = float(v)
        else:
            out[name] = ctx.number(v, path)
    return Certificate(**out)


def solution_from_dict(doc: Mapping[str, Any], source: str | None = None) -> Solution:
    """Validate a solution document and build its :class:`frpqp.Solution`.

    Besides the schema, the loader checks that ``pos_coeffs`` is the double
    integral of ``accel_coeffs`` from the initial position and velocity, and that it
    reaches the final position at T (to 1e-6 relative): a document whose
    coefficients do not belong to its problem is refused.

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
    ctx = _Doc(source)
    d = ctx.obj(dict(doc) if isinstance(doc, Mapping) else doc, "$")
    ctx.header(d, SOLUTION_FORMAT)
    ctx.fields(d, "$", _SOLUTION_REQUIRED, _SOLUTION_OPTIONAL)
    problem = _problem(d["problem"], ctx, "$.problem")
    n, dim, K = problem.n_vehicles, problem.dim, problem.K
    accel = ctx.array(d["accel_coeffs"], "$.accel_coeffs", (n, dim, K + 1))
    pos = ctx.array(d["pos_coeffs"], "$.pos_coeffs", (n, dim, K + 3))
    cost = ctx.number(d["cost"], "$.cost")
    if cost < 0:
        raise ctx.fail("$.cost", f"the input energy cannot be negative, got {cost:g}")
    status = ctx.string(d["status"], "$.status")
    iterations = ctx.integer(d.get("iterations", 0), "$.iterations", minimum=0)
    solve_time = ctx.number(d.get("solve_time", 0.0), "$.solve_time")
    cert = _certificate(d["certificate"], ctx, "$.certificate", n)
    history = _history(d.get("history", []), ctx)
    backend = ctx.string(d.get("backend", ""), "$.backend")
    permutation = _permutation(d.get("permutation"), ctx, n)
    _check_consistent(problem, accel, pos, ctx)
    if d.get("legendre_coeffs") is not None:
        coef = ctx.array(d["legendre_coeffs"], "$.legendre_coeffs", (n, dim, K + 1))
        again, _ = to_paper(coef, problem.initial.p, problem.initial.v, problem.T)
        # compare in normalised time s = t / T, where every coefficient is an acceleration
        powers = problem.T ** np.arange(K + 1)
        bad = np.abs(again - accel) * powers > 1e-9 * (1.0 + float(np.max(np.abs(accel) * powers)))
        if np.any(bad):
            i, a, c = (int(x) for x in np.argwhere(bad)[0])
            raise ctx.fail(f"$.legendre_coeffs[{i}][{a}]", f"does not give $.accel_coeffs[{i}][{a}][{c}]")
    else:
        coef = from_paper(accel, problem.T)
    coef.setflags(write=False)
    solution = Solution(
        problem=problem, coef=coef, certificate=cert, iterations=iterations, history=list(history),
        status=status, solve_time=solve_time, backend=backend,
        permutation=None if permutation is None else np.array(permutation),
    )
    if abs(solution.cost - cost) > 1e-8 * max(cost, 1e-12) + 1e-15:
        raise ctx.fail("$.cost", f"{cost:.12g} is not the energy of the coefficients ({solution.cost:.12g})")
    return solution


def _history(value: Any, ctx: _Doc) -> tuple[dict[str, HistoryValue], ...]:
    if not isinstance(value, list):
        raise ctx.fail("$.history", f"expected an array, got {_json_type(value)}")
    out = []
    for k, entry in enumerate(value):
        entry = ctx.obj(entry, f"$.history[{k}]")
        for key, v in entry.items():
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                ctx.number(v, f"$.history[{k}].{key}")
            elif not (v is None or isinstance(v, (bool, str))):
                raise ctx.fail(f"$.history[{k}].{key}", f"expected a number, string, boolean or null, "
                                                        f"got {_json_type(v)}")
        out.append(dict(entry))
    return tuple(out)


def _permutation(value: Any, ctx: _Doc, n: int) -> tuple[int, ...] | None:
    if value is None:
        return None
    if not isinstance(value, list) or len(value) != n:
        raise ctx.fail("$.permutation", f"expected null or an array of {n} vehicle indices")
    perm = tuple(ctx.vehicle(v, f"$.permutation[{k}]", n) for k, v in enumerate(value))
    if len(set(perm)) != n:
        raise ctx.fail("$.permutation", "expected a permutation (every index once)")
    return perm


def _check_consistent(problem: Problem, accel: Array, pos: Array, ctx: _Doc) -> None:
    scale = 1.0 + float(np.max(np.abs(pos)))
    k = np.arange(accel.shape[2])
    expected = accel / ((k + 1) * (k + 2))
    bad = np.abs(pos[:, :, 2:] - expected) > 1e-9 * (1.0 + np.abs(expected))
    if np.any(bad):
        i, a, c = (int(x) for x in np.argwhere(bad)[0])
        raise ctx.fail(f"$.pos_coeffs[{i}][{a}][{c + 2}]", "does not integrate accel_coeffs twice")
    for c, name, target in ((0, "p", problem.initial.p), (1, "v", problem.initial.v)):
        bad = np.abs(pos[:, :, c] - target) > 1e-9 * scale
        if np.any(bad):
            i, a = (int(x) for x in np.argwhere(bad)[0])
            raise ctx.fail(
                f"$.pos_coeffs[{i}][{a}][{c}]", f"does not match $.problem.initial.{name}[{i}][{a}]"
            )
    end = polyval(pos, problem.T)
    bad = np.abs(end - problem.final.p) > 1e-6 * scale
    if np.any(bad):
        i, a = (int(x) for x in np.argwhere(bad)[0])
        raise ctx.fail(
            f"$.pos_coeffs[{i}]", f"p(T) = {end[i, a]:.9g} does not reach $.problem.final.p[{i}][{a}]"
        )


def load_solution(path_or_dict: PathLike | Mapping[str, Any]) -> Solution:
    """Load a solution document (file or decoded dict); see :func:`solution_from_dict`."""
    doc, source = read_document(path_or_dict)
    return solution_from_dict(doc, source)


def dump_solution(solution: Any, path: PathLike) -> Path:
    """Write a solution (solver result or record) as a solution document, atomically; return the path."""
    return write_json_atomic(solution_to_dict(solution), path)
