"""The one rule for numbers, which every boundary of frpqp applies (problem, obstacles, documents, library, api, CLI).

A number is a Python or numpy int or float, or a 0-d array of one; bools, strings (numeric ones
too), complex numbers and other types are not. Each function raises an
:class:`~frpqp.errors.InputError` whose message starts with the argument's name and says what
was expected and what was given: ``"v_max: must be positive and finite, got 0"``.

- :func:`real` (any float, NaN and inf included), :func:`number` (finite), :func:`positive_scalar`
  (finite, > 0), :func:`nonnegative` (finite, >= 0), :func:`probability` (in [0, 1]);
- :func:`integer` (ints only: ``4.0`` is refused), :func:`count` (an integer in a range);
- :func:`flag` (True or False), :func:`finite_array` (arrays of finite real numbers);
- :func:`from_text` reads a command-line string under the same rule (``"nan"`` is NaN, refused
  where the rule refuses it).

A document's loader reads JSON, whose numbers are already ints and floats, through the same
functions (:meth:`frpqp.io.document.Doc.number`).
"""

from __future__ import annotations

import math
import numbers
import reprlib
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .arrays import Array
from .errors import InputError

__all__ = [
    "describe",
    "real",
    "number",
    "positive_scalar",
    "nonnegative",
    "probability",
    "integer",
    "count",
    "flag",
    "finite_array",
    "from_text",
    "first_index",
]


def describe(value: Any) -> str:
    """``value`` for a message: its repr, and what it is when that is the problem.

    Parameters
    ----------
    value : object
        The value a message is about.
    """
    if isinstance(value, np.generic):
        value = value.item()
    text = reprlib.repr(value)
    if isinstance(value, bool):
        return f"{text} (a bool)"
    if isinstance(value, (str, bytes)):
        return f"{text} (a string)"
    if value is None or isinstance(value, (int, float, complex)):
        return text
    return f"{text} (a {type(value).__name__})"


def scalar(value: Any) -> Any:
    """A 0-d numpy array as its element; anything else unchanged."""
    if isinstance(value, np.ndarray) and value.ndim == 0:
        return value[()]
    return value


def real(value: Any, name: str) -> float:
    """``value`` as a float (maybe NaN or inf) under the rule of :func:`number`, finiteness unchecked.

    Parameters
    ----------
    value : object
        What was given.
    name : str
        The argument's name, which starts the message of a refusal.
    """
    x: Any = scalar(value)
    if isinstance(x, (complex, np.complexfloating)):
        raise InputError(f"{name}: expected a real number, got complex {describe(x)}")
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, numbers.Real):
        raise InputError(f"{name}: expected a number, got {describe(x)}")
    big: Any = x  # numbers.Real has no typed comparison
    try:
        return float(x)
    except OverflowError:  # an int (or Fraction) beyond the floats
        return math.inf if big > 0 else -math.inf


def number(value: Any, name: str) -> float:
    """``value`` (an int, float, numpy integer or floating, or a 0-d array of one) as a finite float.

    Bools, strings (numeric ones too), complex numbers and other types raise an :class:`InputError`
    whose message starts with ``name``: "expected a number", "expected a real number" or "must be finite".

    Parameters
    ----------
    value : object
        What was given.
    name : str
        The argument's name, which starts the message of a refusal.
    """
    x = real(value, name)
    if not math.isfinite(x):
        raise InputError(f"{name}: must be finite, got {x}")
    return x


def integer(value: Any, name: str, expected: str = "an integer") -> int:
    """``value`` as an int: Python and numpy integers (and 0-d arrays of them) only.

    Floats (``4.0`` too), bools, strings and complex numbers are refused with
    ``"{name}: expected {expected}, got ..."``; the caller checks the range.

    Parameters
    ----------
    value : object
        What was given.
    name : str
        The argument's name, which starts the message of a refusal.
    expected : str, default "an integer"
        What the message says was expected.
    """
    x = scalar(value)
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, numbers.Integral):
        raise InputError(f"{name}: expected {expected}, got {describe(x)}")
    return int(x)


def flag(value: Any, name: str) -> bool:
    """``value`` as a bool: True, False or a numpy bool; ``"{name}: expected True or False"`` otherwise.

    Parameters
    ----------
    value : object
        What was given.
    name : str
        The argument's name, which starts the message of a refusal.
    """
    x = scalar(value)
    if not isinstance(x, (bool, np.bool_)):
        raise InputError(f"{name}: expected True or False, got {describe(x)}")
    return bool(x)


def first_index(mask: Array) -> tuple[int, ...]:
    """The index of the first True of ``mask``, for messages.

    Parameters
    ----------
    mask : ndarray of bool
        At least one True.
    """
    return tuple(int(b) for b in np.argwhere(mask)[0])


def finite_array(value: ArrayLike, name: str) -> Array:
    """``value`` as a read-only float array of finite real numbers (the rule of :func:`number`).

    Parameters
    ----------
    value : array_like
        What was given.
    name : str
        The argument's name, which starts the message of a refusal.
    """
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name}: expected an array of numbers, got {type(value).__name__}") from exc
    if isinstance(value, (list, tuple)) and raw.dtype.kind in "iufcb" and raw.size:
        # Nested lists: numpy makes True among floats 1.0, 1+0j among floats complex; see each entry.
        entries = np.array(value, dtype=object)
        if entries.shape == raw.shape:
            raw = entries
    kind = raw.dtype.kind
    if kind == "O":
        for idx, x in np.ndenumerate(raw):
            if isinstance(x, (complex, np.complexfloating)):
                raise InputError(f"{name}: expected real numbers, got complex (at index {idx})")
            if isinstance(x, (bool, np.bool_)) or not isinstance(x, numbers.Real):
                raise InputError(f"{name}: expected an array of numbers, got {describe(x)} at index {idx}")
    elif kind == "c":
        raise InputError(f"{name}: expected real numbers, got complex")
    elif kind == "b":
        raise InputError(f"{name}: expected an array of numbers, got bools")
    elif kind in "US":
        what = "a string" if isinstance(value, (str, bytes)) else "strings"
        raise InputError(f"{name}: expected an array of numbers, got {what}")
    elif kind not in "iuf":
        raise InputError(f"{name}: expected an array of numbers, got dtype {raw.dtype}")
    try:
        arr = np.array(raw, dtype=float)
    except OverflowError:
        raise InputError(f"{name}: contains a number beyond the floats (must be finite)") from None
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name}: expected an array of numbers, got {type(value).__name__}") from exc
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name}: contains NaN or inf (first at index {first_index(~np.isfinite(arr))})")
    arr.setflags(write=False)
    return arr


def positive_scalar(value: Any, name: str) -> float:
    """``value`` as a float that is positive and finite; an :class:`InputError` naming ``name`` otherwise.

    Numbers follow the rule of :func:`number` (no bools, strings or complex numbers).

    Parameters
    ----------
    value : object
        What was given.
    name : str
        The argument's name, which starts the message of a refusal.
    """
    x = real(value, name)
    if not (math.isfinite(x) and x > 0):
        raise InputError(f"{name}: must be positive and finite, got {value!r}")
    return x


def nonnegative(value: Any, name: str) -> float:
    """``value`` as a finite float >= 0 (the rule of :func:`number`).

    Parameters
    ----------
    value : object
        What was given.
    name : str
        The argument's name, which starts the message of a refusal.
    """
    x = real(value, name)
    if not (math.isfinite(x) and x >= 0):
        raise InputError(f"{name}: must be finite and >= 0, got {describe(value)}")
    return x


def probability(value: Any, name: str) -> float:
    """``value`` as a float in [0, 1] (the rule of :func:`number`).

    Parameters
    ----------
    value : object
        What was given.
    name : str
        The argument's name, which starts the message of a refusal.
    """
    x = real(value, name)
    if not (0.0 <= x <= 1.0):
        raise InputError(f"{name}: must be a probability in [0, 1], got {describe(value)}")
    return x


def count(value: Any, name: str, minimum: int = 0, maximum: int | None = None) -> int:
    """``value`` as an int in [minimum, maximum] (the rule of :func:`integer`).

    Parameters
    ----------
    value : object
        What was given.
    name : str
        The argument's name, which starts the message of a refusal.
    minimum : int, default 0
        The smallest value taken.
    maximum : int, optional
        The largest value taken (default: no bound).
    """
    what = f"an integer >= {minimum}" if maximum is None else f"an integer in [{minimum}, {maximum}]"
    k = integer(value, name, what)
    if k < minimum or (maximum is not None and k > maximum):
        raise InputError(f"{name}: expected {what}, got {k}")
    return k


def from_text(text: str, name: str, kind: str = "number") -> Any:
    """A command-line string as a number of ``kind``, under the rule of this module.

    ``kind`` is ``"real"``, ``"number"``, ``"positive"``, ``"nonnegative"``, ``"probability"``,
    ``"integer"`` or ``"count"`` (an integer >= 0). Text that is no number is refused with the
    same message as a string would be.

    Parameters
    ----------
    text : str
        The command line's text.
    name : str
        The argument's name, which starts the message of a refusal.
    kind : str, default "number"
        The rule the number follows (listed above).
    """
    if kind in ("integer", "count"):
        try:
            k = int(text.strip())
        except ValueError:
            raise InputError(f"{name}: expected an integer, got {text!r}") from None
        return k if kind == "integer" else count(k, name)
    try:
        x = float(text.strip())
    except ValueError:
        raise InputError(f"{name}: expected a number, got {text!r}") from None
    checks = {
        "real": real,
        "number": number,
        "positive": positive_scalar,
        "nonnegative": nonnegative,
        "probability": probability,
    }
    return checks[kind](x, name)
