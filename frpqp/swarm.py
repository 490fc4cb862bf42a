"""The old name of :mod:`frpqp.instances.swarm` (Luis & Schoellig's random transitions), kept for imports.

``from frpqp.swarm import random_transition`` goes on working; new code imports from
:mod:`frpqp.instances`.
"""

from __future__ import annotations

from .instances.swarm import PROTOCOL, protocol_problem, random_points, random_transition

__all__ = ["PROTOCOL", "protocol_problem", "random_points", "random_transition"]
