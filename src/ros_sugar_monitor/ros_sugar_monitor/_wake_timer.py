"""`WakeTimer`: one rclpy timer set to fire once at a given time (the Monitor's event and health wake-ups)."""

# mypy: disallow-untyped-calls=False

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from rclpy.node import Node

__all__ = ["WakeTimer"]

_NS = 1_000_000_000
_MAX_WAKE = 3600.0  # seconds: the farthest the wake timer is set ahead


class WakeTimer:
    """A one-shot timer at a time of `now` (on `clock`: None, the node's ROS clock): `at(t)` moves it, `at(None)`
    cancels it."""

    def __init__(self, node: Node, callback: Callable[[], None], now: Callable[[], float] = time.monotonic,
                 clock: Any = None) -> None:
        self._callback = callback
        self._now = now
        self._when: float | None = None
        self._timer = node.create_timer(1.0, self._fire, autostart=False, clock=clock)

    def rearm(self) -> None:
        """Set again from now (its clock jumped back)."""
        when, self._when = self._when, None
        self.at(when)

    def at(self, when: float | None) -> None:
        if when == self._when:
            return
        self._when = when
        if when is None:
            self._timer.cancel()
            return
        # at most an hour ahead: rclpy takes an int64 of nanoseconds (hold_for=1e10 overflowed it, an exception
        # that ended the executor); waking early is harmless, the tick re-arms the timer
        self._timer.timer_period_ns = max(1000, int(min(when - self._now(), _MAX_WAKE) * _NS))
        self._timer.reset()

    def _fire(self) -> None:
        self._timer.cancel()
        self._when = None
        self._callback()
