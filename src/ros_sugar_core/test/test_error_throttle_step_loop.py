"""ErrorThrottle (pure, fake clock) and StepLoop (a real thread, no ROS)."""

from __future__ import annotations

import threading
import time

import pytest

from ros_sugar.core.error_throttle import ErrorThrottle
from ros_sugar.core.step_loop import StepLoop
from ros_sugar.testing import wait_for


def test_one_line_per_distinct_error_per_interval_with_a_count() -> None:
    """First occurrence logged; repeats within the interval held; the next line after it counts them."""
    throttle = ErrorThrottle(interval=5.0)
    lines = [throttle.admit("E", f"value {i} out of range", t * 0.02) for i, t in enumerate(range(150))]
    assert lines[0] == "value 0 out of range"
    assert lines[1:] == [None] * 149  # 3 s at 50 Hz: one line
    assert throttle.admit("E", "value x", 5.0) == "value x (and 149 more like it in the 5.0s since the last report)"
    assert throttle.admit("E", "value y", 5.1) is None
    assert throttle.admit("E", "value z", 10.0) == "value z (and 1 more like it in the 5.0s since the last report)"
    assert throttle.admit("E", "value w", 20.0) == "value w"  # nothing held back: no count


def test_distinct_errors_are_throttled_independently() -> None:
    """Another key is another error: logged at once, whatever the first one does."""
    throttle = ErrorThrottle(interval=1.0)
    assert throttle.admit(("ValueError", "a.py", 3), "a", 0.0) == "a"
    assert throttle.admit(("KeyError", "a.py", 9), "b", 0.1) == "b"
    assert throttle.admit(("ValueError", "a.py", 3), "a", 0.2) is None


def test_memory_stays_bounded_by_max_keys() -> None:
    """Past max_keys distinct errors the oldest is forgotten (and logged again if it comes back)."""
    throttle = ErrorThrottle(interval=100.0, max_keys=2)
    for key in ("a", "b", "c"):
        assert throttle.admit(key, key, 0.0) == key
    assert throttle.admit("c", "c", 1.0) is None
    assert throttle.admit("a", "a", 1.0) == "a"  # forgotten, so new again


def test_a_bad_interval_is_refused() -> None:
    """The interval must be positive."""
    with pytest.raises(ValueError, match="interval must be > 0"):
        ErrorThrottle(interval=0)


def test_step_loop_runs_until_stopped_and_not_after() -> None:
    """Steps run on their own thread while started; after stop() returns, no new step begins."""
    calls: list[str] = []
    loop = StepLoop(lambda: calls.append(threading.current_thread().name), rate=200.0, name="loop")
    loop.start()
    wait_for(lambda: len(calls) >= 5, 5.0, what="five steps")
    loop.stop()
    count = len(calls)
    other = StepLoop(lambda: None, rate=200.0, name="witness")  # time passing, observed, not slept
    other.start()
    wait_for(lambda: other.steps >= 10, 5.0, what="the witness loop to step")
    other.stop()
    assert len(calls) <= count + 1  # at most the step already in progress
    assert set(calls) == {"loop-step"} and not loop.running


def test_a_hung_step_is_measured_and_a_restart_does_not_start_a_second_thread() -> None:
    """overrun() grows while a step hangs, across stop() (which returns at once) and start(); the
    restart starts no second thread; once released, the loop goes on on the same thread."""
    release, entered = threading.Event(), threading.Event()
    threads: list[int | None] = []

    def step() -> None:
        threads.append(threading.current_thread().ident)
        if len(threads) == 1:
            entered.set()
            release.wait(30.0)

    loop = StepLoop(step, rate=100.0, name="hung")
    loop.start()
    assert entered.wait(5.0)
    wait_for(lambda: loop.overrun(time.monotonic()) > 0.2, 5.0, what="the overrun to grow")
    loop.stop()
    loop.start()
    assert loop.overrun(time.monotonic()) > 0.2  # still the same hung step
    assert [t.name for t in threading.enumerate()].count("hung-step") == 1
    release.set()
    wait_for(lambda: len(threads) >= 5, 5.0, what="steps after the release")
    loop.stop()
    assert set(threads) == {threads[0]}


def test_a_closed_step_loop_does_not_start_again() -> None:
    """close() is for good: a start() after it (a transition outliving its node's destroy) runs no step."""
    loop = StepLoop(lambda: None, rate=200.0, name="closed")
    loop.start()
    wait_for(lambda: loop.steps >= 2, 5.0, what="steps before close")
    loop.close()
    wait_for(lambda: loop._thread is None, 5.0, what="the step thread to end")
    loop.start()
    assert not loop.running and loop._thread is None


def test_a_raising_step_does_not_end_the_loop() -> None:
    """A step that raises is logged and the next one runs on the same thread (the thread used to die)."""
    calls: list[int] = []

    def step() -> None:
        calls.append(len(calls))
        if len(calls) == 1:
            raise RuntimeError("first step fails")

    loop = StepLoop(step, rate=200.0, name="raising")
    loop.start()
    wait_for(lambda: len(calls) >= 3, 5.0, what="steps after the raising one")
    loop.close()
