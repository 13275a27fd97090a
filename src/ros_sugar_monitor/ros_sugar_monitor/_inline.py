"""Which of the Monitor's actions run inline, on its executor thread, instead of being handed to a worker.

Handing a firing's action to a worker thread costs more than most actions do (measured in
docs/benchmarks.md: the queue, its locks and the wake-ups of the threads, about a quarter of a
firing's CPU, and the wake-up's latency). So a short action runs on the executor thread, at once:

- **A component method in another process** (``execute_method``) always runs inline: sending the
  request returns at once (a `Pending`); its answer is awaited by no thread, and the runner's watchdog
  still times it out at the action's deadline.
- **A built-in that waits for an answer** (the lifecycle ones, ``update_parameter``,
  ``send_srv_request``, ...: `ros_sugar.actions.call_service` waits for the Monitor's own executor to
  deliver the answer) never runs inline: on the executor thread it would wait for itself. Only
  ``log`` and ``publish_message`` (`INLINE_BUILTINS`) may.
- **Anything else** (a plain function, a local component's method, those two built-ins) runs on a worker
  until `TRIALS` runs in a row there returned within `budget` seconds *without waiting*: its thread's
  CPU time within `WAITED` of its wall time (a function that waits for a service's answer, a lock, a
  sleep, does not qualify, however short); from then on it runs inline.
  An inline run that takes longer than `budget` sends it back to the workers, where it must earn its
  `TRIALS` fast runs again (the first time, one line says so), so the next firings are read at once
  again. Times are wall times: a run that waited for the GIL (another thread busy) can overrun too,
  which is why a move back is not for good. A slow or blocking action never has a fast run, so it
  never leaves the workers; one that never returns blocks the executor only if it returned quickly
  `TRIALS` times in a row just before.
- ``budget == 0``: nothing runs inline (every action on a worker, as before).

Pure (times passed in); thread-safe: the worker threads report their runs while the executor thread asks.
"""

from __future__ import annotations

import threading

__all__ = ["INLINE_BUDGET", "INLINE_BUILTINS", "TRIALS", "WAITED", "InlinePolicy"]

INLINE_BUDGET = 0.001  # seconds: an action seen to return within it runs on the executor thread (`InlinePolicy`)
TRIALS = 3  # worker runs within the budget before an action runs inline
WAITED = 50e-6  # seconds a trial run may spend not on its CPU (waiting) and still count as fast
INLINE_BUILTINS = frozenset({"log", "publish_message"})  # built-ins that never wait for an answer


class InlinePolicy:
    """``InlinePolicy(budget=0.001)``: `inline(key)` asks, `ran(key, seconds, inline)` tells; keys are routes."""

    def __init__(self, budget: float) -> None:
        self.budget = budget
        self._fast: dict[object, int] = {}  # key -> fast worker runs in a row (TRIALS: it runs inline)
        self._moved: set[object] = set()  # moved back at least once (said so)
        self._always: set[object] = set()
        self._never: set[object] = set()
        self._lock = threading.Lock()

    def always(self, key: object) -> None:
        """`key` returns at once by construction (it sends a request): inline whenever the budget is not 0."""
        self._always.add(key)

    def never(self, key: object) -> None:
        """`key` waits for an answer the executor thread delivers: always on a worker."""
        self._never.add(key)

    def inline(self, key: object) -> bool:
        if self.budget <= 0 or key in self._never:
            return False
        return key in self._always or self._fast.get(key, 0) >= TRIALS

    def ran(self, key: object, seconds: float | None, inline: bool, waited: float = 0.0) -> bool:
        """Record one run of `key` (`seconds` in its function, `waited` of them off its CPU; None: it did not
        return in time). True the first time an inline run over the budget moves it back to the workers (the
        caller says so, once)."""
        if key in self._always or key in self._never:
            return False
        fast = seconds is not None and seconds <= self.budget and (inline or waited <= WAITED)
        with self._lock:
            if fast:
                if not inline:
                    self._fast[key] = min(TRIALS, self._fast.get(key, 0) + 1)
                return False
            self._fast[key] = 0
            if not inline or key in self._moved:
                return False
            self._moved.add(key)
            return True
