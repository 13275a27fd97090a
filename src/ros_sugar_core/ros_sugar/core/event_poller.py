"""`EventPoller`: when each generic event's check is due, and whether its result fires. Pure: time passed in.

A generic event (``Event(is_docked, check_rate=2.0)``) has no condition on messages: its check,
a function returning a bool, is called every ``1 / check_rate`` seconds. The poller says which
checks are due (`due(now)`, each a `Poll` with a snapshot of the topics its arguments read), and
turns a check's result into a firing (`done(poll, truth)`), through an `EventTrigger` with the
event's options, exactly as a condition's truth is (``on_change`` fires on each rise into TRUE,
the first check counting as one; ``handle_once``, ``keep_event_delay`` and ``hold_for`` as for
topic events, at the granularity of the checks). The caller runs the check (off its executor:
a check is user code that may be slow) and reports the result; `check_truth` reads a return.

- A check runs at most once at a time: a check still running when its next one is due skips
  that one (counted in `skipped`); due times stay on the event's grid (``start + k / rate``,
  computed, so they do not drift), and a caller late by more than a period gets one check (at
  the last due time passed), not a burst of catch-up checks.
- A poll's logical time is its due time: the trigger sees the due times, however late the
  check ran, so the firings do not depend on the caller's timer precision.
- UNKNOWN (None) is what a check that returned None, raised, timed out or lacked its data
  reports; it never fires and breaks an ``on_change`` edge and a hold, as stale data does.

Not thread-safe: one lock around every call (the Monitor's driver holds one).
"""

from __future__ import annotations

import math
import types
from collections.abc import Iterable, Mapping
from typing import Any

import attrs

from ..errors import InvalidCondition
from ..io.fields import MISSING, field_label, safe_reader
from ..io.topic import Topic
from .condition_builder import MsgConditionBuilder
from .dispatch import Firing
from .event import Event
from .event_index import add_topics
from .event_trigger import EventTrigger
from .topic_cache import TopicCache

__all__ = ["EventPoller", "Poll"]


@attrs.frozen(eq=False)
class Poll:
    """One due check of `event` at logical time `at`, with the data its arguments read then (a snapshot)."""

    event: Event
    at: float
    data: Mapping[str, Any]


@attrs.define(eq=False)
class _Slot:
    event: Event
    trigger: EventTrigger
    rate: float
    topics: tuple[str, ...]
    start: float = 0.0
    k: int = 0  # the next due time is start + k / rate (computed, not accumulated: no drift)
    next_due: float | None = None
    busy: bool = False


class EventPoller:
    """``EventPoller(generic_events)``; `start(now)`, then `due(now)` at `wake_at()` and `done(poll, truth)`."""

    def __init__(self, events: Iterable[Event]) -> None:
        self._slots: dict[str, _Slot] = {}
        self._topics: dict[str, Topic] = {}
        for event in events:
            if not event.is_generic:
                raise InvalidCondition(f"event '{event.name}' is evaluated on messages (an EventDispatcher runs "
                                       "it); the poller runs events on a function (check_rate)")
            if event.id in self._slots:
                raise InvalidCondition(f"event '{event.name}' (id {event.id}) is given twice")
            add_topics(self._topics, event)
            assert event.check_rate is not None
            self._slots[event.id] = _Slot(event, event.trigger(), event.check_rate, tuple(event.topics))
        self._cache = TopicCache()
        self.checks = 0   # checks handed out
        self.skipped = 0  # checks not handed out: the previous one was still running
        self.firings = 0

    @property
    def events(self) -> tuple[Event, ...]:
        return tuple(slot.event for slot in self._slots.values())

    @property
    def topics(self) -> dict[str, Topic]:
        """Every topic some check's arguments read (what the caller subscribes to and feeds in)."""
        return dict(self._topics)

    def start(self, now: float) -> None:
        """Every check due at once (the first check runs at start-up, then one per period)."""
        for slot in self._slots.values():
            slot.start, slot.k, slot.next_due = now, 0, now

    def on_message(self, topic_name: str, msg: Any, now: float) -> None:
        """Store `msg` if a check reads `topic_name` (it is read when a check is due)."""
        if topic_name in self._topics:
            self._cache.put(topic_name, msg, now)

    def due(self, now: float) -> list[Poll]:
        """The checks due at or before `now`, to run now (each busy until its `done`)."""
        polls: list[Poll] = []
        messages = self._cache.messages
        for slot in self._slots.values():
            if slot.next_due is None or slot.next_due > now:
                continue
            k, start, rate = slot.k, slot.start, slot.rate
            if start + (k + 1) / rate <= now:  # late: the last due time at or before now (no burst)
                k = max(k, math.floor((now - start) * rate))
                while k > slot.k and start + k / rate > now:
                    k -= 1
                while start + (k + 1) / rate <= now:
                    k += 1
            at = start + k / rate
            slot.k = k + 1
            slot.next_due = start + slot.k / rate
            if slot.busy:
                self.skipped += 1
                continue
            slot.busy = True
            self.checks += 1
            data = {name: messages[name] for name in slot.topics if name in messages}
            polls.append(Poll(slot.event, at, types.MappingProxyType(data)))
        return polls

    def done(self, poll: Poll, truth: bool | None) -> Firing | None:
        """The check of `poll` gave `truth` (None: unknown); the firing, if the event fires."""
        slot = self._slots[poll.event.id]
        slot.busy = False
        if slot.next_due is None:  # reset meanwhile: a check of the previous bringup
            return None
        if not slot.trigger.update(poll.at, truth):
            return None
        self.firings += 1
        return Firing(poll.event, poll.at, poll.data, types.MappingProxyType(_values_read(poll)), None)

    def wake_at(self) -> float | None:
        """The next due time of any check, or None before `start` (and after `reset`)."""
        times = [s.next_due for s in self._slots.values() if s.next_due is not None]
        return min(times) if times else None

    def reset(self) -> None:
        """A new bringup: every trigger re-armed, nothing due until `start`. The cache stays."""
        for slot in self._slots.values():
            slot.trigger.reset()
            slot.next_due = None


def _values_read(poll: Poll) -> dict[str, Any]:
    """``{"/topic.path": value}`` of the check's topic-filled arguments, as the check read them (for the trace)."""
    assert poll.event.check is not None
    out: dict[str, Any] = {}
    for arg in (*poll.event.check.args, *poll.event.check.kwargs.values()):
        if isinstance(arg, MsgConditionBuilder):
            msg = poll.data.get(arg.topic.name)
            value = MISSING if msg is None else safe_reader(arg.path)(msg)
            if value is not MISSING:
                out[field_label(arg.topic.name, arg.path)] = value
    return out
