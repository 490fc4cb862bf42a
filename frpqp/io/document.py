"""The base of every document: reading, the one validator, the one atomic writer, one number encoding.

A document is a JSON object with the header fields ``"format"`` and ``"version"`` (the
integer :data:`VERSION`; a loader refuses any other) and a body whose schema its loader
enforces through :class:`Doc`: unknown, missing or mistyped fields, ragged or mis-shaped
arrays, NaN and infinities are refused with a :class:`DocumentError` whose message
starts with the JSON path of the offending field. Numbers that may be non-finite (a
certificate's minimum separation of one vehicle, a region excess without regions, an
unknown solve time) are written as the strings ``"inf"``, ``"-inf"`` and ``"nan"``
(:func:`encode_number`, read back by :meth:`Doc.number` with ``extended=True``).
Writes are atomic (a temporary file in the target directory, then :func:`os.replace`)
and the file gets the mode the umask gives new files.

Longer than 500 lines: the validator's dozen checks, each with its numpydoc Parameters, stay
beside the reading and writing they serve (457 lines before those sections).
"""

from __future__ import annotations

import errno
import json
import math
import os
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..arrays import Array
from ..errors import DocumentError, DocumentNotFoundError, InputError
from ..numbers import real

__all__ = [
    "VERSION",
    "DocumentError",
    "DocumentNotFoundError",
    "Doc",
    "read_document",
    "write_json_atomic",
    "write_text_atomic",
    "write_bytes_atomic",
    "remove_stale_temporaries",
    "dumps",
    "encode_number",
    "json_type",
    "tolist",
    "history_value",
    "HistoryValue",
    "PathLike",
]

VERSION = 1
"""Schema version written into, and required of, every document."""

PathLike = str | os.PathLike[str]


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
        raise DocumentError("$", f"expected a file path or a dict, got {type(path_or_dict).__name__}")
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
        raise DocumentError("$", f"expected a JSON object, got {json_type(doc)}", source)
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

    Parameters
    ----------
    doc : dict
        A JSON-ready document.

    Returns
    -------
    str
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
    """Write ``text`` (UTF-8) to ``path`` atomically, as :func:`write_json_atomic` does.

    Parameters
    ----------
    text : str
    path : str or os.PathLike
        The file (its directory is made if missing).

    Returns
    -------
    pathlib.Path
        The file written.
    """
    return write_bytes_atomic(text.encode("utf-8"), path)


def write_bytes_atomic(data: bytes, path: PathLike) -> Path:
    """Write ``data`` to ``path`` atomically, as :func:`write_json_atomic` does.

    Parameters
    ----------
    data : bytes
    path : str or os.PathLike
        The file (its directory is made if missing).

    Returns
    -------
    pathlib.Path
        The file written.
    """
    target = Path(path)
    if target.is_dir():  # say so of the user's path, before a temporary name can be the one named
        raise IsADirectoryError(errno.EISDIR, os.strerror(errno.EISDIR), str(target))
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        # mkstemp makes the file 0600; a written file gets what the umask gives new files.
        os.fchmod(fd, 0o666 & ~_umask())
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        try:
            os.replace(tmp, target)
        except OSError as exc:  # name the user's path, never the temporary file
            raise type(exc)(exc.errno, exc.strerror or str(exc), str(target)) from None
    except BaseException:
        with _suppress_os_error():
            os.unlink(tmp)
        raise
    return target


def _umask() -> int:
    """The process's umask (read by setting it and setting it back)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def remove_stale_temporaries(path: PathLike) -> list[Path]:
    """Remove the temporary files that an interrupted atomic write of ``path`` left beside it.

    A write killed between :func:`tempfile.mkstemp` and :func:`os.replace` (SIGKILL, a
    power cut) leaves ``.<name>.<random>.tmp``; the owner of ``path`` calls this before
    writing it again. Returns the files removed.

    Parameters
    ----------
    path : str or os.PathLike
        The file whose temporaries go.
    """
    target = Path(path)
    removed = []
    for stale in target.parent.glob(f".{target.name}.*.tmp"):
        with _suppress_os_error():
            stale.unlink()
            removed.append(stale)
    return removed


def encode_number(x: float) -> float | str:
    """A float for JSON: itself when finite, else ``"inf"``, ``"-inf"`` or ``"nan"`` (JSON has neither).

    Parameters
    ----------
    x : float

    Returns
    -------
    float or str
    """
    x = float(x)
    if math.isfinite(x):
        return x
    return "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")


class _suppress_os_error:
    def __enter__(self) -> None:
        return None

    def __exit__(self, et: type[BaseException] | None, *rest: object) -> bool:
        return et is not None and issubclass(et, OSError)


# --------------------------------------------------------------------------- schema helpers


def json_type(value: Any) -> str:
    """The JSON kind of a decoded value, for messages ("a number", "an array", ...).

    Parameters
    ----------
    value : object
        A decoded JSON value.
    """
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


class Doc:
    """The one validator: the source file, and checks that raise with JSON paths.

    Parameters
    ----------
    source : str or None
        File name, for messages.
    error : type, default DocumentError
        The :class:`DocumentError` subclass raised (a library document's is a
        :class:`~frpqp.hybrid.library.LibraryError` too).
    """

    def __init__(self, source: str | None, error: type[DocumentError] = DocumentError) -> None:
        self.source = source
        self.error = error

    def fail(self, path: str, message: str) -> DocumentError:
        """The :class:`DocumentError` for ``path`` (raise it).

        Parameters
        ----------
        path : str
            Where in the document.
        message : str
            What is wrong there.
        """
        return self.error(path, message, self.source)

    def obj(self, value: Any, path: str) -> dict[str, Any]:
        """An object with string keys.

        Parameters
        ----------
        value : object
            The decoded JSON value.
        path : str
            Where it is in the document (``$.initial.p[2]``), which starts the message of a refusal.
        """
        if not isinstance(value, dict):
            raise self.fail(path, f"expected an object, got {json_type(value)}")
        for key in value:
            if not isinstance(key, str):
                raise self.fail(path, f"keys must be strings, got {key!r}")
        return value

    def fields(self, value: Any, path: str, required: Sequence[str], optional: Sequence[str] = ()) -> dict[str, Any]:
        """An object with every ``required`` field and no field outside ``required`` and ``optional``.

        Parameters
        ----------
        value : object
            The decoded JSON value (an object, else refused).
        path : str
            Where it is in the document.
        required : sequence of str
            Fields it must have.
        optional : sequence of str, default ()
            Fields it may have besides.
        """
        obj = self.obj(value, path)
        for key in required:
            if key not in obj:
                raise self.fail(f"{path}.{key}", "missing required field")
        allowed = set(required) | set(optional)
        for key in obj:
            if key not in allowed:
                raise self.fail(f"{path}.{key}", f"unknown field; allowed fields are {sorted(allowed)}")
        return obj

    def header(self, doc: dict[str, Any], fmt: str, root: str = "$") -> None:
        """The ``format`` and ``version`` header fields of a document of format ``fmt``.

        Parameters
        ----------
        doc : dict
            The decoded document (or the object at ``root``).
        fmt : str
            The format it must name (``"frpqp.problem"``, ...).
        root : str, default "$"
            Where the object is in the document.
        """
        if "format" not in doc:
            raise self.fail(f"{root}.format", f"missing required field (expected {fmt!r})")
        if doc["format"] != fmt:
            raise self.fail(f"{root}.format", f"expected {fmt!r}, got {doc['format']!r}")
        if "version" not in doc:
            raise self.fail(f"{root}.version", f"missing required field (expected {VERSION})")
        version = doc["version"]
        if isinstance(version, bool) or not isinstance(version, int):
            raise self.fail(f"{root}.version", f"expected the integer {VERSION}, got {json_type(version)}")
        if version != VERSION:
            raise self.fail(
                f"{root}.version", f"unsupported version {version}; this frpqp reads version {VERSION}, got {version}"
            )

    def number(self, value: Any, path: str, *, positive: bool = False, extended: bool = False) -> float:
        """A finite number (``extended``: also ``"inf"``, ``"-inf"``, ``"nan"``, see :func:`encode_number`).

        Parameters
        ----------
        value : object
            The decoded JSON value.
        path : str
            Where it is in the document (``$.initial.p[2]``), which starts the message of a refusal.
        positive : bool, default False
            Refuse values <= 0.
        extended : bool, default False
            Also take the strings ``"inf"``, ``"-inf"`` and ``"nan"``.
        """
        if extended and value in ("inf", "-inf", "nan"):
            return float(value)
        try:  # the rule of frpqp.numbers, in JSON's words
            x = real(value, path)
        except InputError:
            raise self.fail(path, f"expected a number, got {json_type(value)}") from None
        if isinstance(value, int) and not math.isfinite(x):
            raise self.fail(path, "number too large to be finite")
        if not math.isfinite(x):
            raise self.fail(path, f"expected a finite number, got {value!r}")
        if positive and x <= 0:
            raise self.fail(path, f"must be positive, got {x:g}")
        return x

    def optional_number(self, value: Any, path: str, *, positive: bool = False) -> float | None:
        """A number, or None for null.

        Parameters
        ----------
        value : object
            The decoded JSON value.
        path : str
            Where it is in the document (``$.initial.p[2]``), which starts the message of a refusal.
        positive : bool, default False
            Refuse values <= 0.
        """
        return None if value is None else self.number(value, path, positive=positive)

    def integer(self, value: Any, path: str, *, minimum: int | None = None) -> int:
        """An integer (a float with an integral value passes), at least ``minimum``.

        Parameters
        ----------
        value : object
            The decoded JSON value.
        path : str
            Where it is in the document (``$.initial.p[2]``), which starts the message of a refusal.
        minimum : int, optional
            The smallest value taken.
        """
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer():
                value = int(value)
            else:
                raise self.fail(path, f"expected an integer, got {json_type(value)} {value!r}")
        if minimum is not None and value < minimum:
            raise self.fail(path, f"must be >= {minimum}, got {value}")
        return int(value)

    def vehicle(self, value: Any, path: str, n: int) -> int:
        """A vehicle index in [0, n).

        Parameters
        ----------
        value : object
            The decoded JSON value.
        path : str
            Where it is in the document (``$.initial.p[2]``), which starts the message of a refusal.
        n : int
            Number of vehicles.
        """
        i = self.integer(value, path, minimum=0)
        if i >= n:
            raise self.fail(path, f"vehicle {i} out of range for {n} vehicles")
        return i

    def index(self, value: Any, path: str, n: int) -> int:
        """A vehicle index in [-1, n): certificates use -1 for "no such vehicle".

        Parameters
        ----------
        value : object
            The decoded JSON value.
        path : str
            Where it is in the document (``$.initial.p[2]``), which starts the message of a refusal.
        n : int
            Number of vehicles.
        """
        # Certificates use -1 for "no such vehicle" (one vehicle, no regions).
        i = self.integer(value, path, minimum=-1)
        if i >= n:
            raise self.fail(path, f"vehicle {i} out of range for {n} vehicles")
        return i

    def string(self, value: Any, path: str) -> str:
        """A string.

        Parameters
        ----------
        value : object
            The decoded JSON value.
        path : str
            Where it is in the document (``$.initial.p[2]``), which starts the message of a refusal.
        """
        if not isinstance(value, str):
            raise self.fail(path, f"expected a string, got {json_type(value)}")
        return value

    def boolean(self, value: Any, path: str) -> bool:
        """A boolean (JSON true or false).

        Parameters
        ----------
        value : object
            The decoded JSON value.
        path : str
            Where it is in the document (``$.initial.p[2]``), which starts the message of a refusal.
        """
        if not isinstance(value, bool):
            raise self.fail(path, f"expected true or false, got {json_type(value)}")
        return value

    def array(self, value: Any, path: str, shape: tuple[int | None, ...]) -> Array:
        """Check a nested list of finite numbers of the given shape (``None``: any length >= 1).

        Parameters
        ----------
        value : object
            The decoded JSON value.
        path : str
            Where it is in the document (``$.initial.p[2]``), which starts the message of a refusal.
        shape : tuple of int or None
            The shape wanted; ``None`` for an axis of any length >= 1.
        """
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
            raise self.fail(path, f"expected {want}, got {json_type(value)}")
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


def tolist(arr: ArrayLike) -> Any:
    """Nested lists of floats (repr precision survives the JSON round trip).

    Parameters
    ----------
    arr : array_like
        Numbers of any shape.
    """
    return np.asarray(arr, dtype=float).tolist()


HistoryValue = float | int | bool | str | None


def history_value(value: Any) -> HistoryValue:
    """A history entry for JSON: the scalars of the solve's log, non-finite numbers as null.

    Parameters
    ----------
    value : object
        One value of a solve's history entry.
    """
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
