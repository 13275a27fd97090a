"""`StepLoop`: call a component's step at a fixed rate on a thread of its own.

The step is user code; it may take long or never return. It therefore never runs on the
executor thread, so that the component's subscriptions, services and heartbeat keep
answering while it runs. `overrun(now)` tells a watchdog how long the step in progress has
been running. `stop()` does not wait for a step in progress. There is at most one step
thread: a `start()` while a stopped loop's step is still stuck does not start another (a
restart cannot unstick a step, and must not leak a thread per try); the loop goes on on that
thread once the step returns. `close()` stops it for good. The thread is a daemon, so a hung step never blocks exit.

Two clocks (docs/time.md): the steps are paced on `clock` (a component's: its ROS clock as recipe
time, `ros_sugar.core.ros_clock.RecipeClock`, so ``/clock`` in simulation); `poke()` (on every move
of that clock) makes a wait for the next step re-read it. `overrun` is liveness: steady time.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable

_log = logging.getLogger(__name__)


class StepLoop:
    """``StepLoop(step, rate, name)``; `start()` / `stop()` from any thread."""

    def __init__(self, step: Callable[[], None], rate: float, name: str,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self._step = step
        self._period = 1.0 / rate
        self._name = name
        self._clock = clock
        self._lock = threading.Lock()
        self._running = False
        self._closed = False  # close(): start() is refused from then on
        self._thread: threading.Thread | None = None
        self._wake = threading.Event()
        self._step_started: float | None = None  # of the step in progress
        self.steps = 0

    @property
    def running(self) -> bool:
        return self._running

    def start(self) -> None:
        with self._lock:
            if self._running or self._closed:
                return
            self._running = True
            self._wake.clear()
            if self._thread is None:
                self._thread = threading.Thread(target=self._run, daemon=True, name=f"{self._name}-step")
                self._thread.start()

    def stop(self) -> None:
        with self._lock:
            self._running = False
            self._wake.set()

    def close(self) -> None:
        """Stop for good: a later `start()` (a transition that outlived its node's destroy) does nothing."""
        with self._lock:
            self._closed = True
        self.stop()

    def poke(self) -> None:
        """`clock` moved (a /clock message): a wait for the next step re-reads it. Any thread; never blocks."""
        self._wake.set()

    def overrun(self, now: float) -> float:
        """Seconds the step in progress has been running at ``time.monotonic()`` `now` (0.0 when none is), stopped or
        not."""
        started = self._step_started
        return 0.0 if started is None else max(0.0, now - started)

    def _run(self) -> None:
        next_at = self._clock()
        while True:
            with self._lock:
                if not self._running:
                    self._thread = None
                    return
                self._step_started = time.monotonic()  # liveness: the steady clock, whatever `clock` is
            try:
                self._step()
            except Exception:  # the loop must outlive any step: one that raises is logged, the next one runs
                _log.exception("step of '%s' raised", self._name)
            finally:
                with self._lock:
                    self._step_started = None
                    self.steps += 1
            next_at = max(next_at + self._period, self._clock())  # a late step does not cause a burst
            # woken by stop() and by poke(): re-read the clock, wait again until the step is due (a clock that
            # stands still, a paused simulator, holds the next step back; the wait is bounded by what is left)
            while self._running and (left := next_at - self._clock()) > 0:
                self._wake.wait(left)
                self._wake.clear()
