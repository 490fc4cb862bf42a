"""QP backends: "auto" (the default), persistent OSQP, Clarabel and DAQP, and any solver qpsolvers knows.

``make_backend(name)`` returns a fresh backend; an unknown name is a
:class:`~frpqp.errors.BackendError`, a known one whose package is missing a
:class:`~frpqp.errors.BackendNotInstalledError` that says what to install.
"""

from __future__ import annotations

import importlib.util
import sys

from ..errors import BackendError, BackendNotInstalledError
from .base import QPBackend, QPResult

__all__ = ["QPBackend", "QPResult", "make_backend", "available_backends", "persistent_backends", "QPSOLVERS_PACKAGES"]

# qpsolvers solver name -> the pip package that provides it.
QPSOLVERS_PACKAGES: dict[str, str] = {
    "clarabel": "clarabel",
    "cvxopt": "cvxopt",
    "daqp": "daqp",
    "ecos": "ecos",
    "gurobi": "gurobipy",
    "highs": "highspy",
    "hpipm": "hpipm_python",
    "jaxopt_osqp": "jaxopt",
    "kvxopt": "kvxopt",
    "mosek": "mosek",
    "osqp": "osqp",
    "pdhcg": "pdhcg",
    "piqp": "piqp",
    "proxqp": "proxsuite",
    "qpalm": "qpalm",
    "qpax": "qpax",
    "qpoases": "qpoases",
    "qpswift": "qpSWIFT",
    "quadprog": "quadprog",
    "scs": "scs",
    "sip": "sip-python",
}
_PERSISTENT = {
    "osqp": ("osqp", "osqp_", "OSQPBackend"),
    "clarabel": ("clarabel", "clarabel_", "ClarabelBackend"),
    "daqp": ("daqp", "daqp_", "DAQPBackend"),
    "auto": ("osqp", "auto", "AutoBackend"),
}


def _installed(module: str) -> bool:
    """Whether ``module`` can be imported; a module found once is remembered (a search costs more than a small QP)."""
    if module in _FOUND or module in sys.modules:
        return True
    if importlib.util.find_spec(module) is None:
        return False  # not remembered: a package installed later is found then
    _FOUND.add(module)
    return True


_FOUND: set[str] = set()
_CLASSES: dict[str, type[QPBackend]] = {}  # persistent backend classes, by name, once imported


def persistent_backends() -> list[str]:
    """Names of the persistent backends installed on this machine (what "auto" and the fallbacks choose from)."""
    return [n for n, (mod, _, _) in _PERSISTENT.items() if _installed(mod)]


def available_backends() -> list[str]:
    """Names that :func:`make_backend` accepts on this machine (persistent ones first)."""
    names = persistent_backends()
    if _installed("qpsolvers"):
        import qpsolvers

        names += [f"qpsolvers:{s}" for s in qpsolvers.available_solvers]
    return names


def make_backend(name: str, **settings: object) -> QPBackend:
    """A new backend.

    Parameters
    ----------
    name : str
        ``"osqp"``, ``"clarabel"`` or ``"daqp"`` (persistent: set up once, values updated), or any
        solver name qpsolvers knows, optionally written ``"qpsolvers:<name>"`` (also for
        osqp/clarabel through the generic path).
    **settings
        The solver's own settings, given to the backend's constructor (:class:`~frpqp.qp.osqp_.OSQPBackend`:
        OSQP's, :class:`~frpqp.qp.clarabel_.ClarabelBackend`: Clarabel's, DAQP and ``"auto"``: none);
        a setting the solver does not take is a TypeError.
    """
    if not isinstance(name, str):
        raise BackendError(f"backend: expected a solver name, got {name!r}")
    key = name.strip().lower()
    generic = key.startswith("qpsolvers:")
    if generic:
        key = key.split(":", 1)[1]
    if not generic and key in _PERSISTENT:
        module, file, cls = _PERSISTENT[key]
        if not _installed(module):
            raise BackendNotInstalledError(f"backend {name!r} needs the {module} package: pip install {module}")
        kind = _CLASSES.get(key)
        if kind is None:  # imported once (an import lookup costs about as much as a small QP)
            kind = _CLASSES[key] = getattr(importlib.import_module(f".{file}", __name__), cls)
        return kind(**settings)  # type: ignore[no-any-return]
    if key not in QPSOLVERS_PACKAGES:
        known = ", ".join(sorted(set(_PERSISTENT) | set(QPSOLVERS_PACKAGES)))
        raise BackendError(f"backend: unknown QP solver {name!r}; known: {known}")
    if not _installed("qpsolvers"):
        raise BackendNotInstalledError(f"backend {name!r} goes through qpsolvers: pip install qpsolvers")
    import qpsolvers

    if key not in qpsolvers.available_solvers:
        pkg = QPSOLVERS_PACKAGES[key]
        raise BackendNotInstalledError(
            f"backend {name!r} is not installed: pip install {pkg} (or pip install 'qpsolvers[{key}]')"
        )
    from .generic import QpsolversBackend

    return QpsolversBackend(key, **settings)
