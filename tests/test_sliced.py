"""A solve run in slices (frpqp.hybrid.sliced): paused between its steps, resumed, cancelled, its outcome."""

import math
import threading
import time

import pytest

from frpqp.hybrid.sliced import Sliced, _Cancelled


def _counting(n_steps, seen, fail_at=None):
    """A fake solve of ``n_steps`` steps that says each next one takes forever: it pauses after every step."""

    def solve(pause):
        for k in range(n_steps):
            seen.append(k)
            if k == fail_at:
                raise ValueError(f"step {k} failed")
            pause(math.inf)
        return "answer"

    return solve


def test_each_slice_runs_one_step_and_the_outcome_comes_at_the_end():
    seen = []
    s = Sliced(_counting(3, seen))
    assert not s.run_until(time.perf_counter() + 10.0) and seen == [0]
    with pytest.raises(RuntimeError, match="has not ended"):
        s.outcome()
    assert not s.run_until(time.perf_counter() + 10.0) and seen == [0, 1]
    assert not s.run_until(time.perf_counter() + 10.0) and seen == [0, 1, 2]
    assert s.run_until(time.perf_counter() + 10.0) and s.done
    assert s.outcome() == "answer"
    assert s.run_until(time.perf_counter()) and seen == [0, 1, 2]  # ended: nothing more runs


def test_a_slice_without_time_makes_no_progress():
    seen = []
    s = Sliced(_counting(3, seen))
    assert not s.run_until(time.perf_counter() + 10.0) and seen == [0]
    for _ in range(3):
        assert not s.run_until(time.perf_counter() - 1.0)  # already over: the worker waits again
    assert seen == [0]
    s.cancel()


def test_steps_that_fit_run_in_one_slice():
    def solve(pause):
        for _ in range(5):
            pause(0.0)
        return 5

    s = Sliced(solve)
    assert s.run_until(time.perf_counter() + 60.0) and s.outcome() == 5


def test_the_solve_s_error_is_its_outcome():
    seen = []
    s = Sliced(_counting(5, seen, fail_at=1))
    assert not s.run_until(time.perf_counter() + 10.0)
    assert s.run_until(time.perf_counter() + 10.0)
    with pytest.raises(ValueError, match="step 1 failed"):
        s.outcome()


def test_cancel_ends_a_paused_worker():
    seen, caught = [], []

    def solve(pause):
        try:
            _counting(100, seen)(pause)
        except _Cancelled:
            caught.append(threading.current_thread().name)
            raise

    before = threading.active_count()
    s = Sliced(solve)
    s.run_until(time.perf_counter() + 10.0)
    assert threading.active_count() == before + 1
    s.cancel()
    assert caught == ["frpqp-sliced"] and seen == [0]
    assert threading.active_count() == before  # the worker has exited
    s.cancel()  # twice is harmless


def test_a_dropped_solve_is_cancelled():
    before = threading.active_count()
    s = Sliced(_counting(100, []))
    s.run_until(time.perf_counter() + 10.0)
    del s
    import gc

    gc.collect()
    assert threading.active_count() == before


def test_a_slice_returns_while_a_step_longer_than_it_goes_on_in_the_worker():
    # the step cannot end before the test lets it (an event, not a time): the slice returns all the same
    go, seen = threading.Event(), []

    def solve(pause):
        pause(0.0)
        go.wait()  # a QP longer than the slice
        seen.append("step")
        pause(math.inf)  # the next one does not fit: a pause
        return "answer"

    s = Sliced(solve)
    assert not s.run_until(time.perf_counter() + 0.05)
    assert seen == [] and not s.done  # returned while the step runs on
    go.set()
    waited = time.perf_counter() + 10.0
    while s._state.worker_runs and time.perf_counter() < waited:  # the step ends; the next does not fit: it pauses
        time.sleep(1e-3)
    assert seen == ["step"] and not s.done
    assert s.run_until(time.perf_counter() + 10.0) and s.outcome() == "answer"


def test_cancel_does_not_wait_for_a_running_step():
    go, caught = threading.Event(), []

    def solve(pause):
        pause(0.0)
        go.wait()
        try:
            pause(0.0)
        except _Cancelled:
            caught.append("unwound")
            raise

    s = Sliced(solve)
    assert not s.run_until(time.perf_counter() + 0.05)
    s.cancel()  # returns while the step runs
    assert caught == []
    go.set()
    s._thread.join(timeout=10.0)
    assert caught == ["unwound"] and not s._thread.is_alive()  # it unwound at its next pause
