"""Wait on a predicate with a deadline instead of sleeping a guessed time."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any


def wait_for(
    predicate: Callable[[], Any],
    timeout: float,
    *,
    step: Callable[[], Any] | None = None,
    what: str = "condition",
    poll: float = 0.005,
) -> Any:
    """Return the first truthy value of `predicate()` within `timeout` seconds.

    `step` is called between polls (e.g. ``lambda: executor.spin_once(timeout_sec=0.02)``);
    without it the wait polls every `poll` seconds. Raises `TimeoutError` naming `what`.
    """
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() >= deadline:
            raise TimeoutError(f"timed out after {timeout:.1f}s waiting for {what}")
        if step is None:
            time.sleep(poll)
        else:
            step()
