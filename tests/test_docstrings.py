"""Every public function of frpqp documents each of its parameters (numpydoc).

After python-control's ``control/tests/docstrings_test.py``: the public API is every name in
the ``__all__`` of every module of frpqp (:data:`PUBLIC`: the package walked), each function,
each class (its constructor's parameters, under "Parameters" or "Attributes") and each public
method of a class; a parameter counts as documented when a ``name : type`` line (or
``a, b : type``) under "Parameters", "Other Parameters" or "Attributes" names it.
"""

from __future__ import annotations

import importlib
import inspect
import re

import pytest


def _walk() -> list[str]:
    import pkgutil

    import frpqp

    names = [m.name for m in pkgutil.walk_packages(frpqp.__path__, "frpqp.") if not m.name.endswith("__main__")]
    return ["frpqp", *sorted(names)]


PUBLIC = _walk()

_SECTION = re.compile(
    r"^(Parameters|Other Parameters|Attributes)\n-{3,}\n(.*?)(?=^\S[^\n]*\n-{3,}\n|\Z)",
    re.M | re.S,
)


def documented(doc: str | None) -> set[str]:
    """The names a numpydoc docstring documents under its parameter-like sections."""
    names = set()
    for match in _SECTION.finditer(inspect.cleandoc(doc or "")):
        for line in match.group(2).splitlines():
            if line and not line[0].isspace():
                names |= {n.strip().lstrip("*") for n in line.split(" : ")[0].split(",")}
    return names


def _parameters(fn) -> list[str]:
    try:
        sig = inspect.signature(fn)
    except (TypeError, ValueError):  # builtins without a signature
        return []
    return [p.name for p in sig.parameters.values() if p.name not in ("self", "cls") and not p.name.startswith("_")]


def _public():
    seen = set()
    for modname in PUBLIC:
        module = importlib.import_module(modname)
        for name in getattr(module, "__all__", ()):
            obj = getattr(module, name)
            if not (inspect.isfunction(obj) or inspect.isclass(obj)) or id(obj) in seen:
                continue
            seen.add(id(obj))
            qual = f"{obj.__module__}.{obj.__qualname__}"
            if inspect.isclass(obj):
                if issubclass(obj, BaseException) and "__init__" not in vars(obj):
                    continue  # the built-in's message argument
                if getattr(obj, "_is_protocol", False):
                    for mname, method in vars(obj).items():
                        if inspect.isfunction(method) and not mname.startswith("_"):
                            yield f"{qual}.{mname}", method, method.__doc__
                    continue  # a Protocol has no constructor of its own
                yield qual, obj, obj.__doc__
                for mname, method in vars(obj).items():
                    if inspect.isfunction(method) and not mname.startswith("_"):
                        yield f"{qual}.{mname}", method, method.__doc__
            else:
                yield qual, obj, obj.__doc__


CASES = sorted(_public(), key=lambda c: c[0])


def test_the_walk_finds_the_api():
    names = {q for q, _, _ in CASES}
    assert {"frpqp.api.solve", "frpqp.api.solve_problem", "frpqp.io.library.load_library"} <= names
    assert {"frpqp.plan.scp.run_scp", "frpqp.qp.select.auto_backend", "frpqp.poly.horner"} <= names
    assert len(CASES) > 350


@pytest.mark.parametrize("qual, obj, doc", CASES, ids=[c[0] for c in CASES])
def test_every_parameter_is_documented(qual, obj, doc):
    assert doc, f"{qual} has no docstring"
    missing = [p for p in _parameters(obj) if p not in documented(doc)]
    assert not missing, f"{qual} does not document {missing} (numpydoc 'Parameters' or 'Attributes')"


def test_documented_reads_numpydoc():
    doc = """Summary.

    Parameters
    ----------
    a, b : int
        Two.
    *args : float
    c

    Returns
    -------
    d : float
    """
    assert documented(doc) == {"a", "b", "args", "c"}
