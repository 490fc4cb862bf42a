"""A solve spread over several replans: it runs in a worker thread that pauses between its QPs.

A held group (braked, certified at rest for good) whose replan needs more than one period of
solving would otherwise pay it in one long replan. :class:`Sliced` runs the solve in a worker
thread and hands control back at an iteration boundary whenever the next QP would not fit the
current slice; :meth:`Sliced.run_until` resumes it for another slice. The solve keeps everything
it has (rows, penalty, iterate, backend state) from one slice to the next: it is the same loop,
only interleaved with the flight's ticks. A slice ends by its time: a QP still running then (one
longer than the slice, or longer than expected) goes on in the worker while the caller goes on
with the flight, as a flight computer's solver on another core would, and the worker pauses at
its end. The two threads share only the hand-off (under its lock); the solve's objects are the
worker's, its outcome read once it has ended. :meth:`Sliced.cancel` ends a solve that is no longer
wanted (a paused worker unwinds and exits; a running one at its next pause, on its own); a solve
that is dropped without it is cancelled when collected.
"""

from __future__ import annotations

import threading
import time
import weakref
from collections.abc import Callable
from typing import Any

__all__ = ["Sliced"]


class _Cancelled(Exception):
    """Raised inside the worker when its solve is cancelled while paused."""


class _Handoff:
    """What the two threads share: whose turn it is, the slice's end, the outcome."""

    def __init__(self) -> None:
        self.turn = threading.Condition()
        self.worker_runs = False
        self.t_end = 0.0
        self.cancelled = False
        self.done = False
        self.result: Any = None
        self.error: BaseException | None = None


def _cancel(state: _Handoff, thread: threading.Thread) -> None:
    with state.turn:
        if state.done or not thread.is_alive():
            return
        state.cancelled = True
        if state.worker_runs:  # a QP past its slice: the worker unwinds at its next pause, on its own
            return
        state.worker_runs = True
        state.turn.notify_all()
        while state.worker_runs:
            state.turn.wait()
    thread.join()


class Sliced:
    """``solve(pause)`` run in slices; ``pause(step)`` is what the solve calls between its QPs.

    Parameters
    ----------
    solve : callable
        ``solve(pause)``: the whole solve, calling ``pause(step)`` after each QP with the time the
        next one is expected to take (s); its return value or its exception is the outcome.
    """

    def __init__(self, solve: Callable[[Callable[[float], None]], Any]) -> None:
        self._state = state = _Handoff()
        self._thread = threading.Thread(target=self._work, args=(solve, state), daemon=True, name="frpqp-sliced")
        self._started = False
        self._finalizer = weakref.finalize(self, _cancel, state, self._thread)

    @staticmethod
    def _work(solve: Callable[[Callable[[float], None]], Any], state: _Handoff) -> None:
        def pause(step: float) -> None:
            if state.cancelled:
                raise _Cancelled
            if time.perf_counter() + step <= state.t_end:
                return
            # Wait for a slice with time left (a slice of none, a deadline of 0, makes no progress).
            with state.turn:
                while True:
                    state.worker_runs = False
                    state.turn.notify_all()
                    while not state.worker_runs:
                        state.turn.wait()
                    if state.cancelled or time.perf_counter() < state.t_end:
                        break
            if state.cancelled:
                raise _Cancelled

        try:
            state.result = solve(pause)
        except BaseException as exc:  # the outcome, handed to the caller of run_until
            state.error = exc
        with state.turn:
            state.done = True
            state.worker_runs = False
            state.turn.notify_all()

    @property
    def done(self) -> bool:
        """The solve has ended (with a result or an error)."""
        return self._state.done

    def run_until(self, t_end: float) -> bool:
        """Run the solve until ``t_end`` (a ``time.perf_counter()`` time) or its end; True when it has ended.

        Returns by ``t_end``. The solve pauses before a QP that it expects to end after ``t_end``; a
        slice that has time left when it starts runs at least one (the solve's setup and first QP,
        or its next QP), and one still running at ``t_end`` goes on in the worker, pausing at its end
        (or running on into the next slice, if that has begun and the QP after fits it). A slice with
        no time left makes no progress.

        Parameters
        ----------
        t_end : float
            The slice's end, on the ``time.perf_counter()`` clock.
        """
        state = self._state
        if state.done:
            return True
        with state.turn:
            state.t_end = t_end
            state.worker_runs = True
            if not self._started:
                self._started = True
                self._thread.start()
            else:
                state.turn.notify_all()
            while state.worker_runs and not state.done:
                left = t_end - time.perf_counter()
                if left <= 0.0:
                    break
                state.turn.wait(left)
        if state.done:
            self._thread.join()
        return state.done

    def outcome(self) -> Any:
        """The solve's return value (raises its exception); only once :attr:`done`."""
        state = self._state
        if not state.done:
            raise RuntimeError("the solve has not ended")
        if state.error is not None:
            raise state.error
        return state.result

    def cancel(self) -> None:
        """End the solve: a paused worker unwinds (:class:`_Cancelled`) and exits."""
        self._finalizer()
