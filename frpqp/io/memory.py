"""The Crazyflie's trajectory memory: bytes counted with cflib's own packing, against its 4 KB."""

from __future__ import annotations

import math
import struct
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError
from .pieces import DEGREE, MAX_PIECES, POLY4D_BYTES, TRAJECTORY_MEMORY_SIZE, CrazyswarmPieces, ExportError

__all__ = ["pack_trajectory"]


# --------------------------------------------------------------------------- memory


def _cflib_version() -> str | None:
    try:
        from importlib.metadata import version

        return version("cflib")
    except Exception:  # noqa: BLE001 - not installed, or no metadata
        return None


def pack_trajectory(coeffs: ArrayLike, durations: ArrayLike) -> bytes:
    """The bytes a Crazyflie's trajectory memory receives for one vehicle's pieces.

    With cflib installed (``pip install frpqp[crazyflie]``) this is cflib's own code:
    the pieces become ``cflib.crazyflie.mem.trajectory_memory.Poly4D`` elements of a
    ``TrajectoryMemory`` and its ``write_data`` packs them (``Poly4D.pack``:
    ``struct.pack('<ffffffff', ...)`` for x, y, z and yaw, then ``struct.pack('<f',
    duration)``), as Crazyswarm2's cflib server uploads them; the memory handler that
    would send them over the radio is replaced by one that keeps them. Without
    cflib, the same ``struct`` layout is packed here.

    Parameters
    ----------
    coeffs : array_like, shape (m, 4, 8)
        x, y, z, yaw coefficients of every piece, ascending powers of local time.
    durations : array_like, shape (m,)
        Piece durations (s).

    Returns
    -------
    bytes
        ``132 * m`` bytes, little-endian float32.

    Raises
    ------
    ExportError
        A coefficient or duration does not fit in a float32.
    """
    c = np.asarray(coeffs, dtype=float)
    d = np.asarray(durations, dtype=float)
    if c.ndim != 3 or c.shape[1:] != (4, DEGREE + 1) or d.shape != (c.shape[0],):
        raise InputError(f"pack_trajectory: expected coeffs (m, 4, 8) and durations (m,), got {c.shape}, {d.shape}")
    rows = [[[float(x) for x in c[j, ax]] for ax in range(4)] for j in range(c.shape[0])]
    try:
        try:
            from cflib.crazyflie.mem.memory_element import MemoryElement
            from cflib.crazyflie.mem.trajectory_memory import Poly4D, TrajectoryMemory
        except ImportError:
            data = bytearray()
            for j, row in enumerate(rows):
                for values in row:
                    data += struct.pack("<ffffffff", *values)
                data += struct.pack("<f", float(d[j]))
            return bytes(data)

        class _Keep:
            """Stands in for cflib's memory handler: keeps what write_data would send."""

            data = b""

            def write(self, mem: Any, addr: int, data: bytes, flush_queue: bool = False) -> None:
                self.data = bytes(data)

        keep = _Keep()
        mem = TrajectoryMemory(id=0, type=MemoryElement.TYPE_TRAJ, size=TRAJECTORY_MEMORY_SIZE, mem_handler=keep)
        mem.trajectory = [Poly4D(float(d[j]), *(Poly4D.Poly(values) for values in row)) for j, row in enumerate(rows)]
        n = mem.write_data(lambda *_: None)
        if n != len(keep.data):  # pragma: no cover - cflib's own bookkeeping
            raise RuntimeError(f"cflib's write_data reported {n} bytes, wrote {len(keep.data)}")
        return keep.data
    except (OverflowError, struct.error) as exc:
        raise ExportError(
            f"a coefficient or duration does not fit in single precision ({exc}): lower scale, or split the flight",
            pieces=int(c.shape[0]),
            max_error=math.nan,
        ) from None


def _packer() -> str:
    """Who packs the bytes: cflib (and its version), or the fallback."""
    try:
        import cflib.crazyflie.mem.trajectory_memory  # noqa: F401
    except ImportError:
        return "frpqp's struct layout of cflib's Poly4D.pack (cflib not installed)"
    return f"cflib {_cflib_version()}: TrajectoryMemory.write_data / Poly4D.pack"


def _memory(pieces: CrazyswarmPieces, what: str, advice: str) -> tuple[int, dict[str, Any]]:
    """Pack every vehicle's pieces, check the memory; return the bytes a vehicle and the summary entry."""
    sizes = [len(pack_trajectory(pieces.coeffs[i], pieces.durations)) for i in range(pieces.coeffs.shape[0])]
    need = max(sizes)
    m = pieces.n_pieces
    if need > TRAJECTORY_MEMORY_SIZE:
        over = need - TRAJECTORY_MEMORY_SIZE
        raise ExportError(
            f"{what} does not fit in a Crazyflie's trajectory memory: it needs {m} pieces = {need} bytes, "
            f"the memory holds {TRAJECTORY_MEMORY_SIZE} bytes ({MAX_PIECES} pieces of {POLY4D_BYTES} bytes), "
            f"{over} bytes ({m - MAX_PIECES} piece{'s' if m - MAX_PIECES != 1 else ''}) over: {advice}",
            pieces=m,
            max_error=float(np.max(pieces.max_error)),
            bytes_needed=need,
            bytes_available=TRAJECTORY_MEMORY_SIZE,
        )
    entry = {
        "bytes": need,
        "capacity": TRAJECTORY_MEMORY_SIZE,
        "pieces": m,
        "max_pieces": MAX_PIECES,
        "free_bytes": TRAJECTORY_MEMORY_SIZE - need,
        "packed_by": _packer(),
        "about": "bytes of one vehicle's trajectory in the Crazyflie's trajectory memory, shared by "
        "everything uploaded to it; upload with piece offset 0",
    }
    return need, entry
