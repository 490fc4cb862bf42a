"""Versioned JSON documents: problems, formation sets, solutions and libraries, on one validator and one writer.

Every document is a JSON object with two header fields,

``"format"``
    ``"frpqp.problem"``, ``"frpqp.formations"``, ``"frpqp.solution"`` or ``"frpqp.library"``;
``"version"``
    the integer :data:`VERSION` (a loader refuses any other).

and a body whose schema the loader enforces: unknown fields, missing fields,
wrong types, ragged or mis-shaped arrays, NaN and infinities are refused with a
:class:`DocumentError` whose message starts with the JSON path of the offending
field (``$.initial.p[2]: expected 2 numbers, got 3``). Nothing is ever
unpickled; floats are written with ``repr`` precision, so a save and a load give
back the same numbers bit for bit. Writes are atomic (a temporary file in the
target directory, then :func:`os.replace`), so a reader never sees half a file, and a
written file gets the mode the umask gives new files.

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
     "certificate": {every field of frpqp.Certificate, see CERTIFICATE_SCHEMA},
     "history": [{"cost": .., "violation": .., "rows": ..}, ...],         # optional
     "backend": "osqp", "permutation": null | [slot of each vehicle]}     # optional

The loader also checks that ``pos_coeffs`` integrates ``accel_coeffs`` and meets
the problem's boundary conditions, so a solution cannot be paired with the wrong
problem unnoticed. A loaded solution is a :class:`frpqp.Solution`, as
:func:`frpqp.solve` returns it: it evaluates positions, velocities and
accelerations without re-solving. ``legendre_coeffs`` (optional) are the solver's
own shifted-Legendre input coefficients in s = t / T; with them the loaded solution
is bit for bit the saved one, without them they are recomputed from ``accel_coeffs``.
The stored ``cost`` must be the energy of the coefficients. Non-finite numbers
(the minimum separation of one vehicle, the region excess without regions, an unknown
solve time) are written as the strings ``"inf"``, ``"-inf"`` and ``"nan"`` in every
document (:func:`~frpqp.io.document.encode_number`); non-finite history entries as
``null``. The library document is described in :mod:`frpqp.io.library`.

Modules: :mod:`~frpqp.io.document` (reading, the validator, the atomic writer),
:mod:`~frpqp.io.problems`, :mod:`~frpqp.io.solution`, :mod:`~frpqp.io.library`,
:mod:`~frpqp.io.events` (what happens in a flight that replans);
the exports a fleet flies: :mod:`~frpqp.io.crazyswarm` (with :mod:`~frpqp.io.pieces`,
:mod:`~frpqp.io.sequence`, :mod:`~frpqp.io.memory`), :mod:`~frpqp.io.skybrush` (Skybrush
shows) and :mod:`~frpqp.io.samples`.
"""

from .crazyswarm import CrazyswarmExport, export_crazyswarm, export_crazyswarm_sequence, read_crazyswarm_csv
from .document import (
    VERSION,
    DocumentError,
    DocumentNotFoundError,
    dumps,
    encode_number,
    read_document,
    write_bytes_atomic,
    write_json_atomic,
    write_text_atomic,
)
from .events import dump_events, events_from_dict, events_to_dict, load_events
from .library import (
    LibraryDocumentError,
    LibraryFile,
    LibraryNotFoundError,
    dump_library,
    library_from_dict,
    library_to_dict,
    load_library,
)
from .pieces import CrazyswarmPieces, ExportError, crazyswarm_pieces
from .problems import (
    dump_formations,
    dump_problem,
    formations_from_dict,
    formations_to_dict,
    load_formations,
    load_problem,
    problem_from_dict,
    problem_to_dict,
)
from .samples import export_samples
from .skybrush import SkybrushExport, export_skybrush
from .solution import (
    CERTIFICATE_SCHEMA,
    dump_solution,
    load_solution,
    solution_from_dict,
    solution_to_dict,
)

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
    "load_events",
    "dump_events",
    "events_to_dict",
    "events_from_dict",
    "load_library",
    "dump_library",
    "library_to_dict",
    "library_from_dict",
    "LibraryFile",
    "LibraryDocumentError",
    "LibraryNotFoundError",
    "read_document",
    "write_json_atomic",
    "write_text_atomic",
    "write_bytes_atomic",
    "dumps",
    "encode_number",
    "ExportError",
    "CrazyswarmPieces",
    "CrazyswarmExport",
    "crazyswarm_pieces",
    "export_crazyswarm",
    "export_crazyswarm_sequence",
    "read_crazyswarm_csv",
    "export_samples",
    "export_skybrush",
    "SkybrushExport",
]
