"""`EventPolling`: the Monitor's driver of generic events (``Event(is_docked, check_rate=2.0)``).

It owns the pure `ros_sugar.core.event_poller.EventPoller` and feeds it: a one-shot wake timer
at `EventPoller.wake_at`, the messages of the topics the checks' arguments read, and each
check's result. Checks run on an `ActionRunner` of their own (a check is user code: it never
runs on the executor thread, and a slow or hung one times out after the Monitor's
``action_timeout`` without delaying messages or other checks). A check that raises, returns
something other than a bool or None, or times out counts as UNKNOWN and is logged with its
event's name (once per distinct error per 5 s). A firing goes to the Monitor's `on_firing`,
the path every firing takes (actions in order, EventTrace).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterable
from typing import Any, Protocol

from ros_sugar.core import ActionContext, Event, Firing
from ros_sugar.core.action_runner import ActionRunner, Job, RunnerFull, Status
from ros_sugar.core.error_throttle import ErrorThrottle
from ros_sugar.core.event import check_truth
from ros_sugar.core.event_poller import EventPoller, Poll

__all__ = ["EventPolling"]


class WakeTimer(Protocol):
    def at(self, when: float | None) -> None: ...


class EventPolling:
    """``EventPolling(generic_events)``; `init_node`-time `attach(node, ...)`, then `start()`; `shutdown()`."""

    def __init__(self, events: Iterable[Event]) -> None:
        self.poller = EventPoller(events)  # refuses a non-generic event, one topic read as two types
        self._lock = threading.Lock()
        self._errors = ErrorThrottle()
        self._node: Any = None

    @property
    def events(self) -> tuple[Event, ...]:
        return self.poller.events

    def attach(self, node: Any, *, on_firing: Callable[[Firing], None], timeout: float,
               make_wake: Callable[[Callable[[], None]], WakeTimer], resources: dict[Any, Any],
               clock: Callable[[], float] = time.monotonic) -> None:
        """Bind to the Monitor's `node`: its runner and wake timer are made here (nothing is polled yet); with no
        generic event, nothing is made. `clock`: the recipe time the checks are due on (the wake timer's)."""
        self._clock = clock
        if not self.poller.events:
            return
        self._node = node
        self._on_firing = on_firing
        self._timeout = timeout
        self._resources = resources
        count = len(self.poller.events)
        self._runner = ActionRunner(f"{node.get_name()}-checks", workers=min(4, max(1, count)),
                                    queue_size=max(8, count), logger=node.get_logger())
        self._wake = make_wake(self._tick)

    def start(self) -> None:
        """Every check at once, then each at its rate."""
        if not self.poller.events:
            return
        with self._lock:
            self.poller.start(self._clock())
        self._tick()

    def on_message(self, topic_name: str, msg: Any, now: float) -> None:
        if topic_name in self.poller.topics:
            with self._lock:
                self.poller.on_message(topic_name, msg, now)

    def shutdown(self) -> None:
        if self._node is not None:
            self._runner.shutdown()

    # --- internals ---------------------------------------------------------------------------
    def _tick(self) -> None:
        with self._lock:
            polls = self.poller.due(self._clock())
            wake = self.poller.wake_at()
        for poll in polls:
            self._run(poll)
        self._wake.at(wake)

    def _run(self, poll: Poll) -> None:
        context = ActionContext(node=self._node, topics=poll.data, timeout=self._timeout, resources=self._resources)
        assert poll.event.check is not None
        label = f"check {poll.event.check.label}"
        try:
            job = self._runner.submit(lambda: check_truth(poll.event, context), label=label, timeout=self._timeout)
        except RunnerFull as exc:
            self._report(poll, None, str(exc))
            return
        job.add_done_callback(lambda done: self._checked(poll, done))

    def _checked(self, poll: Poll, job: Job) -> None:
        if job.status is Status.CANCELLED:
            return  # shutting down
        if job.status is Status.SUCCEEDED:
            self._report(poll, job.value, None)
        else:
            self._report(poll, None, job.describe())

    def _report(self, poll: Poll, truth: bool | None, problem: str | None) -> None:
        if problem is not None:
            line = self._errors.admit((poll.event.id, problem), f"event '{poll.event.name}': {problem}; "
                                      "the check counts as unknown", time.monotonic())
            if line is not None:
                self._node.get_logger().error(line)
        with self._lock:
            firing = self.poller.done(poll, truth)
        if firing is not None:
            self._on_firing(firing)
