"""The reference instance of the paper, as package data (re-exported by :mod:`frpqp.paper`).

"Hybrid System Design for Formations of Autonomous Vehicles": 1 real and 3 virtual
helicopters, four planar formations around a stationary group center, switched
line -> diamond -> wedge -> rectangle -> line.

Attributes
----------
name : str
formations : dict of str to ndarray, shape (4, 2)
    Offsets of the four vehicles around the group center (metres).
sequence : list of str
    The formations visited, in order.
center : ndarray, shape (2,)
    The (stationary) group center.
T, eps : float
    Reconfiguration time (s) and minimum separation (m).
K : int
    Order of the input polynomial.
region : frpqp.Region
    The safety rectangle (absolute coordinates) that UAV1 (vehicle 0) must not leave.
v_max, a_max : float
    Speed and acceleration limits of the vehicles (used by the group controller).
eta, omega_n : float
    PD tracking gains of the virtual navigation computers.
vehicles : list of str
    Names of the vehicles.
"""

from __future__ import annotations

import json
from importlib import resources
from typing import Any

import numpy as np

from ..errors import InputError
from ..hybrid.formations import Formation
from ..problem import Problem, Region

__all__ = [
    "name",
    "formations",
    "sequence",
    "center",
    "T",
    "eps",
    "K",
    "region",
    "v_max",
    "a_max",
    "eta",
    "omega_n",
    "vehicles",
    "data",
    "problem",
    "reconfigurations",
    "formation_set",
]


def _load() -> dict[str, Any]:
    with resources.files("frpqp.paper").joinpath("paper.json").open("r", encoding="utf-8") as fh:
        return json.load(fh)


data: dict[str, Any] = _load()
name: str = data["name"]
formations: dict[str, np.ndarray] = {k: np.asarray(v, dtype=float) for k, v in data["formations"].items()}
for _arr in formations.values():
    _arr.setflags(write=False)
sequence: list[str] = list(data["sequence"])
center: np.ndarray = np.asarray(data["center"], dtype=float)
T: float = float(data["T"])
eps: float = float(data["eps"])
K: int = int(data["K"])
region: Region = Region(data["region"]["vehicle"], data["region"]["lower"], data["region"]["upper"])
v_max: float = float(data["limits"]["v_max"])
a_max: float = float(data["limits"]["a_max"])
eta: float = float(data["controller"]["eta"])
omega_n: float = float(data["controller"]["omega_n"])
vehicles: list[str] = list(data["vehicles"])


def problem(start: str, goal: str, **overrides: Any) -> Problem:
    """The FRP problem of one reconfiguration of the paper, in absolute coordinates.

    Parameters
    ----------
    start, goal : str
        Formation names (keys of :data:`formations`).
    **overrides
        Replace any :class:`frpqp.Problem` field (``T``, ``eps``, ``K``, ``regions``, ...).

    Returns
    -------
    Problem
        Rest-to-rest, with UAV1's safety rectangle as a region.
    """
    for f in (start, goal):
        if f not in formations:
            raise InputError(f"unknown formation {f!r}; the paper has {sorted(formations)}")
    kwargs: dict[str, Any] = dict(
        initial=center + formations[start],
        final=center + formations[goal],
        T=T,
        eps=eps,
        K=K,
        regions=(region,),
    )
    kwargs.update(overrides)
    return Problem(**kwargs)


def formation_set() -> dict[str, Formation]:
    """The paper's four formations (line, diamond, wedge, rectangle), by name."""
    return {k: Formation(k, v) for k, v in formations.items()}


def reconfigurations() -> list[tuple[str, str]]:
    """The four (from, to) reconfigurations of the experiment, in order."""
    return list(zip(sequence[:-1], sequence[1:], strict=True))
