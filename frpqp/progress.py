"""A tiny, dependency-free progress bar on stderr.

Used by long builds (the reconfiguration library). It draws only when the
stream is a terminal, unless forced, so logs and test output stay clean::

    with Progress(total=12, desc="library") as bar:
        for _ in range(12):
            ...
            bar.update()
"""

from __future__ import annotations

import sys
import time
from types import TracebackType
from typing import TextIO

__all__ = ["Progress"]


class Progress:
    """Progress bar over ``total`` steps, redrawn in place on ``stream``.

    Parameters
    ----------
    total : int
        Number of steps expected (>= 0).
    desc : str
        Label printed before the bar.
    enable : bool or None
        ``False`` never draws, ``True`` always draws (forced, even when the
        stream is not a terminal), ``None`` draws only on a terminal.
    stream : file-like, optional
        Where to draw (default ``sys.stderr``, looked up when the bar is made).
    width : int
        Width of the bar in characters.
    min_interval : float
        Smallest time (s) between two redraws; the final state is always drawn.
    """

    def __init__(
        self,
        total: int,
        desc: str = "",
        *,
        enable: bool | None = None,
        stream: TextIO | None = None,
        width: int = 30,
        min_interval: float = 0.1,
    ) -> None:
        if total < 0:
            raise ValueError(f"total: expected a count >= 0, got {total}")
        self.total = int(total)
        self.desc = desc
        self.n = 0
        self.stream = sys.stderr if stream is None else stream
        if enable is None:
            isatty = getattr(self.stream, "isatty", None)
            enable = bool(isatty and isatty())
        self.enabled = enable
        self.width = width
        self.min_interval = min_interval
        self._start = time.perf_counter()
        self._last_draw = -float("inf")
        self._closed = False

    def update(self, n: int = 1) -> None:
        """Advance by ``n`` steps and redraw if enough time has passed."""
        self.n += n
        now = time.perf_counter()
        if self.n >= self.total or now - self._last_draw >= self.min_interval:
            self._draw(now)

    def close(self) -> None:
        """Draw the final state and end the line (idempotent)."""
        if self._closed:
            return
        self._closed = True
        if self.enabled:
            self._draw(time.perf_counter())
            self.stream.write("\n")
            self.stream.flush()

    def _draw(self, now: float) -> None:
        self._last_draw = now
        if not self.enabled:
            return
        frac = 1.0 if self.total == 0 else min(self.n / self.total, 1.0)
        filled = int(round(frac * self.width))
        bar = "#" * filled + "-" * (self.width - filled)
        elapsed = now - self._start
        label = f"{self.desc}: " if self.desc else ""
        self.stream.write(f"\r{label}[{bar}] {self.n}/{self.total} {elapsed:6.1f}s")
        self.stream.flush()

    def __enter__(self) -> Progress:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
