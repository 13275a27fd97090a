"""The two clocks of a Sugar node (docs/time.md): `RecipeClock` for recipe timing, `steady_clock` for liveness.

- `RecipeClock(node)`: the node's ROS clock as recipe time (`ClockWatch.recipe_time`: never going
  back), `now()` in seconds: ``/clock`` when ``use_sim_time`` is on; when it is off, the ROS clock is
  the system clock, which runs at the same speed as the steady clock recipe time is then read from
  (a few hundred ns a reading, and no NTP step in a hold). Listeners
  added with `on_change` are called on every move of the ROS time a sleeper may wait for (each
  ``/clock`` message, a jump, ``use_sim_time`` switched), from the thread that set it (the node's
  executor): a `StepLoop` waiting for its next step re-reads the clock then. With ``report=True``
  (the Monitor) a ``/clock`` that stops or jumps back is reported: one line on the node's logger per
  episode (kept in `lines`, too), and `diagnostic_status` for ``/diagnostics``.
- `steady_clock()`: an rclpy clock for the timers of liveness (``create_timer(..., clock=steady_clock())``):
  they keep their wall rate whatever ``/clock`` does. A timer made without ``clock=`` is on the
  node's ROS clock, and so stops with ``/clock``.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

from rclpy.clock import Clock, ClockChange, JumpThreshold, ROSClock, TimeJump
from rclpy.clock_type import ClockType
from rclpy.duration import Duration

from . import clock_watch
from .clock_watch import ClockLine, ClockWatch

__all__ = ["RecipeClock", "steady_clock"]

_NS = 1e-9
CHECK_FRACTION = 4  # the stop check runs every stopped_after / CHECK_FRACTION seconds (steady), 0.5 s at most


def steady_clock() -> Clock:
    """A clock of the steady (monotonic) time, for timers that must keep their wall rate."""
    return Clock(clock_type=ClockType.STEADY_TIME)


class RecipeClock:
    """``RecipeClock(node, report=False)``: see the module doc. `close()` before the node is destroyed."""

    def __init__(self, node: Any, *, report: bool = False, stopped_after: float | None = None) -> None:
        self._node = node
        self._clock: Clock = node.get_clock()
        self._lock = threading.Lock()
        self._watch = ClockWatch(clock_watch.STOPPED_AFTER if stopped_after is None else stopped_after)
        self._listeners: list[Callable[[], None]] = []
        self._on_jump_back: list[Callable[[], None]] = []
        self.lines: list[ClockLine] = []  # what was reported, in order
        self._sim = self.sim  # kept up to date by the jump callback (a clock change)
        self._handle = self._clock.create_jump_callback(
            JumpThreshold(min_forward=Duration(nanoseconds=1), min_backward=Duration(nanoseconds=-1),
                          on_clock_change=True), post_callback=self._jumped)
        self._timer = None
        if report:
            period = min(0.5, self._watch.stopped_after / CHECK_FRACTION)
            self._timer = node.create_timer(period, self._check, clock=steady_clock())

    @property
    def watch(self) -> ClockWatch:
        return self._watch

    @property
    def sim(self) -> bool:
        """Whether the ROS clock is ``/clock`` (use_sim_time is on)."""
        clock = self._clock
        return isinstance(clock, ROSClock) and bool(clock.ros_time_is_active)

    def now(self) -> float:
        """Recipe time, seconds (any thread)."""
        with self._lock:
            return self._watch.recipe_time(self._seconds())

    def _seconds(self) -> float:
        return self._clock.now().nanoseconds * _NS if self._sim else time.monotonic()

    def on_change(self, listener: Callable[[], None]) -> None:
        """Call `listener()` on every move of the ROS time (quick, never blocking: it runs in the executor)."""
        self._listeners.append(listener)

    def on_jump_back(self, listener: Callable[[], None]) -> None:
        """Call `listener()` after each jump back of the ROS clock (after `now()` has absorbed it)."""
        self._on_jump_back.append(listener)

    def diagnostic_status(self, label: str) -> Any:
        """The clock's ``DiagnosticStatus``, named ``sugar/<label>/clock``."""
        from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

        with self._lock:
            level, message, values = self._watch.status(self._clock.now().nanoseconds * _NS, time.monotonic(),
                                                        self.sim)
        return DiagnosticStatus(level=getattr(DiagnosticStatus, level), name=f"sugar/{label}/clock",
                                hardware_id=label, message=message,
                                values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])

    def close(self) -> None:
        self._handle.unregister()
        self._listeners.clear()
        self._on_jump_back.clear()
        if self._timer is not None:
            self._timer.cancel()

    # --- internals ----------------------------------------------------------------------------------
    def _jumped(self, jump: TimeJump) -> None:
        change = int(jump.clock_change) != int(ClockChange.ROS_TIME_NO_CHANGE)
        back = not change and jump.delta.nanoseconds < 0
        if change:
            with self._lock:
                self._sim = self.sim
                self._watch.clock_changed(self._seconds())
        if back:
            with self._lock:
                ros = self._clock.now().nanoseconds * _NS
                line = self._watch.jumped_back(-jump.delta.nanoseconds * _NS, ros, time.monotonic())
            if self._timer is not None and line is not None:
                self._say(line)
            for listener in self._on_jump_back:
                listener()
        for listener in self._listeners:
            listener()

    def _check(self) -> None:
        with self._lock:
            line = self._watch.check(self._clock.now().nanoseconds * _NS, time.monotonic(), self.sim)
        if line is not None:
            self._say(line)

    def _say(self, line: ClockLine) -> None:
        self.lines.append(line)
        logger = self._node.get_logger()
        if line.level == "warning":  # two call sites: rclpy refuses two severities from one
            logger.warning(line.text)
        else:
            logger.info(line.text)
