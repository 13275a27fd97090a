"""`StepLoop`: call a component's step at a fixed rate on a thread of its own.

The step is user code; it may take long or never return. It therefore never runs on the
executor thread, so that the component's subscriptions, services and heartbeat keep
answering while it runs. `overrun(now)` tells a watchdog how long the step in progress has
been running. `stop()` does not wait for a step in progress: a hung step keeps its (daemon)
thread, which ends when the step returns; a `start()` meanwhile begins a new thread, and the
old one never calls the step again.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable


class StepLoop:
    """``StepLoop(step, rate, name)``; `start()` / `stop()` from any thread."""

    def __init__(self, step: Callable[[], None], rate: float, name: str,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self._step = step
        self._period = 1.0 / rate
        self._name = name
        self._clock = clock
        self._lock = threading.Lock()
        self._generation = 0  # bumped by start and stop: a thread runs only while its generation is current
        self._wake = threading.Event()
        self._step_started: float | None = None  # of the current generation's step in progress
        self.steps = 0

    @property
    def running(self) -> bool:
        with self._lock:
            return self._generation % 2 == 1

    def start(self) -> None:
        with self._lock:
            if self._generation % 2 == 1:
                return
            self._generation += 1
            generation = self._generation
            self._wake = threading.Event()
            self._step_started = None
        threading.Thread(target=self._run, args=(generation, self._wake), daemon=True,
                         name=f"{self._name}-step").start()

    def stop(self) -> None:
        with self._lock:
            if self._generation % 2 == 0:
                return
            self._generation += 1
            self._step_started = None
            self._wake.set()

    def overrun(self, now: float) -> float:
        """Seconds the step in progress has been running (0.0 when none is)."""
        started = self._step_started
        return 0.0 if started is None else max(0.0, now - started)

    def _run(self, generation: int, wake: threading.Event) -> None:
        next_at = self._clock()
        while True:
            with self._lock:
                if generation != self._generation:
                    return
                self._step_started = self._clock()
            try:
                self._step()
            finally:
                with self._lock:
                    if generation == self._generation:
                        self._step_started = None
                        self.steps += 1
            next_at = max(next_at + self._period, self._clock())  # a late step does not cause a burst
            if wake.wait(max(0.0, next_at - self._clock())):
                return
