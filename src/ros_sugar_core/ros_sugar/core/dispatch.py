"""`EventDispatcher`: messages in, firings out. Pure: no node, no rclpy, time passed in.

It owns an `EventIndex` (topic -> the events reading it), a `TopicCache` (the latest message
of each topic and when it arrived) and one `EventTrigger` per event. The Monitor feeds it
every message with `on_message(topic, msg, now)` and calls `on_tick(now)` when `wake_at()`
says so; both return the `Firing` s, each with a snapshot of the data that made it fire.

Semantics (docs/design.md, "Events"; `EventTrigger` for the options):

- A message is stored in the cache, then only the events that read its topic are evaluated
  (three-valued: missing or stale data is UNKNOWN, which never fires). A message on a topic
  no event reads costs a dict lookup and is not stored.
- Re-evaluation without a new message happens only at a *wake time*, and only for the event
  that asked for it. An event asks for one in three cases (its wake time is the earliest):

  1. ``hold_for``: TRUE but not yet held long enough -> the moment the hold completes.
  2. ``hold_for`` or ``on_change``, last evaluation TRUE -> the moment the first of its
     topics' data goes stale (``data_timeout``). Staleness turns the truth UNKNOWN, which
     breaks a hold and ends a TRUE episode: data that comes back TRUE after a gap is a new
     edge (``on_change`` fires again) and a new hold. A plain level-triggered event needs no
     such wake: stale data never fires, and it keeps no state a gap could change.
  3. ``keep_event_delay`` on a level-triggered event (no ``on_change``), whose last
     evaluation was TRUE but suppressed by the delay -> the moment the delay ends. If the
     condition is still TRUE then (data fresh), it fires with the data cached then. So a
     condition that stays TRUE while messages arrive fires once per ``keep_event_delay``
     whatever the message rate, without waiting for the next message after the delay. An
     ``on_change`` edge inside the delay is dropped, not deferred (`EventTrigger`).

  An event whose ``handle_once`` firing is spent asks for nothing until `reset`.
- **A message fires an event once** (Sugarcoat's per-message ids, "avoid re-triggering events on
  stale data"). A firing of an event that reads two or more topics *consumes*, for that event,
  the message of each of its topics it fired on: until a newer message arrives on a consumed
  topic, the event reads that topic as UNKNOWN. So ``(a > 0) & (b > 0)`` with one ``/b``
  message and three ``/a`` messages fires once, on the first ``/a``, and again only once a new
  ``/b`` comes. A single-topic event is unchanged (each message is new), and so are events with
  ``on_change`` or ``hold_for``, whose triggers fire on an edge or a completed hold, not on every
  TRUE evaluation.
- Times are logical, on one scale (the Monitor's: its ROS clock as recipe time, docs/time.md): a
  wake is evaluated *at its wake time*, with the data cached at that time, however late
  `on_tick` is called; and `on_message` first processes the wakes due before the message (their
  firings come first in its result). So the firings do not depend on the caller's timer
  precision, and a replay gives the same result. The times passed in must not decrease.
- A wake time is exact: at it the re-evaluation does see the hold complete, the data stale
  or the delay over (floating-point rounding included), so a caller ticking at `wake_at()`
  never spins.

Not thread-safe: one thread calls it (or the caller holds a lock).
"""

from __future__ import annotations

import heapq
import math
import time
import types
from collections.abc import Callable, Iterable, Mapping
from typing import Any

import attrs

from ..errors import InvalidConfig
from ..io.topic import Topic
from .event import Event
from .event_index import EventIndex
from .event_trigger import EventTrigger
from .topic_cache import TopicCache

__all__ = ["EventDispatcher", "Firing"]


@attrs.frozen(eq=False)
class Firing:
    """One firing of `event` at time `now` (an occurrence: compared by identity).

    - ``data``: topic name -> the latest message of every topic held (those the events read, and
      those actions read: the whole cache, as Sugarcoat's ``topics=`` is), as cached when it fired
      (a read-only snapshot: a later message does not change it). A topic with no message yet is
      absent, and so is one the condition does not read whose message is older than its
      ``data_timeout`` (an argument read there then fails with the reason). Actions get their
      arguments and ``topics=`` from here.
    - ``values``: ``{"/topic.path": value}`` read from ``data`` (for the trace).
    - ``topic``: the topic whose message made this evaluation, or None for a wake (`on_tick`).
    """

    event: Event
    now: float
    data: Mapping[str, Any]
    values: Mapping[str, Any]
    topic: str | None = None


def _first_at_least(origin: float, span: float) -> float:
    """The earliest t >= origin + span with ``t - origin >= span`` in floating point."""
    t = origin + span
    while t - origin < span:
        t = math.nextafter(t, math.inf)
    return t


def _first_beyond(origin: float, span: float) -> float:
    """The earliest t with ``t - origin > span`` in floating point (the first stale instant)."""
    t = origin + span
    while t - origin <= span:
        t = math.nextafter(t, math.inf)
    return t


@attrs.define(eq=False)
class _Slot:
    """One event's runtime state. `true_since` and `last_fire` mirror the trigger's own, from
    the same (now, truth) steps, so that wake times use the trigger's exact comparisons."""

    index: int
    event: Event
    trigger: EventTrigger
    truth: Callable[[Mapping[str, Any], float | None], bool | None]
    topics: tuple[str, ...]
    timeouts: tuple[tuple[str, float], ...]  # (topic, data_timeout) for topics that can go stale
    timed: bool  # has an option that may need a wake
    consumes: bool  # a firing consumes the messages it fired on (module doc)
    consumed: dict[str, Any] = attrs.Factory(dict)  # topic -> the message consumed there
    true_since: float | None = None
    last_fire: float | None = None
    wake: float | None = None


class EventDispatcher:
    """Evaluates each message against the events of its topic only; see the module doc.

    ``EventDispatcher(events, also_read=(), clock=time.monotonic)``: `also_read`, topics that only
    actions read (cached, evaluated by no event); `clock` is the cache's clock, used only by
    callers that evaluate a condition on `cache` without passing a time.
    """

    def __init__(self, events: Iterable[Event], *, also_read: Iterable[Topic] = (),
                 clock: Callable[[], float] = time.monotonic) -> None:
        self._index = EventIndex(events)  # refuses an event twice, and one topic read as two types
        self._topics: dict[str, Topic] = dict(self._index.topics)
        for topic in also_read:
            known = self._topics.setdefault(topic.name, topic)
            if known.msg_type is not topic.msg_type:
                raise InvalidConfig(f"topic '{topic.name}' is read as {known.type_name} and as {topic.type_name} "
                                    "by an action's argument")
        self._also_read = frozenset(self._topics) - frozenset(self._index.topics)
        self._timeouts = tuple((t.name, t.data_timeout) for t in self._topics.values() if t.data_timeout is not None)
        self._cache = TopicCache(clock)
        self._slots: list[_Slot] = []
        for i, event in enumerate(self._index.events):
            topics = tuple(event.topics.values())
            self._slots.append(_Slot(
                index=i, event=event, trigger=event.trigger(), truth=event.condition.truth,
                topics=tuple(t.name for t in topics),
                timeouts=tuple((t.name, t.data_timeout) for t in topics if t.data_timeout is not None),
                timed=event.on_change or event.hold_for > 0 or event.keep_event_delay > 0,
                consumes=len(topics) > 1 and not event.on_change and event.hold_for == 0,
            ))
        by_id = {slot.event.id: slot for slot in self._slots}
        self._by_topic: dict[str, tuple[_Slot, ...]] = {
            name: tuple(by_id[e.id] for e in self._index.events_for(name)) for name in self._index.topics}
        self._heap: list[tuple[float, int]] = []  # (wake, slot index); stale entries skipped lazily
        self.messages = 0      # messages on topics some event reads
        self.evaluations = 0   # condition evaluations (messages and wakes)
        self.firings = 0

    # --- read-only views --------------------------------------------------------------------
    @property
    def events(self) -> tuple[Event, ...]:
        return self._index.events

    @property
    def topics(self) -> dict[str, Any]:
        """Every topic some event or action reads, by name (what the Monitor subscribes to)."""
        return self._topics

    @property
    def cache(self) -> Mapping[str, Any]:
        """The latest message of each topic read (a `TopicCache`; read it, do not put into it)."""
        return self._cache

    def set_clock(self, clock: Callable[[], float]) -> None:
        """`clock` for the cache from now on: the scale of the times passed in (the Monitor's recipe time,
        `ros_sugar.core.ros_clock.RecipeClock`, once its node exists)."""
        self._cache.clock = clock

    def states(self) -> list[tuple[Event, EventTrigger, frozenset[str]]]:
        """Each event with its trigger (read it, do not step it) and the topics whose message its last firing
        consumed and that no newer message replaced (read as UNKNOWN by that event; the module doc)."""
        messages = self._cache.messages
        return [(s.event, s.trigger, frozenset(n for n, m in s.consumed.items() if messages.get(n) is m))
                for s in self._slots]

    # --- feeding ----------------------------------------------------------------------------
    def on_message(self, topic_name: str, msg: Any, now: float) -> list[Firing]:
        """Store `msg` (received at `now`) and evaluate the events reading `topic_name`."""
        slots = self._by_topic.get(topic_name)
        if slots is None:
            if topic_name in self._also_read:
                self._cache.put(topic_name, msg, now)
            return []
        heap = self._heap
        fired = self._run_wakes(now, strictly_before=True) if heap and heap[0][0] < now else []
        self.messages += 1
        self.evaluations += len(slots)
        self._cache.put(topic_name, msg, now)
        for slot in slots:
            self._evaluate(slot, now, topic_name, fired)
        return fired

    def on_tick(self, now: float) -> list[Firing]:
        """Re-evaluate the events whose wake time is <= `now`, each at its wake time."""
        return self._run_wakes(now, strictly_before=False)

    def wake_at(self) -> float | None:
        """The earliest wake time of any event (see the module doc), or None: nothing to re-evaluate."""
        heap, slots = self._heap, self._slots
        while heap and slots[heap[0][1]].wake != heap[0][0]:
            heapq.heappop(heap)
        return heap[0][0] if heap else None

    def reset(self) -> None:
        """A new bringup: every trigger re-armed (handle_once too), no wake pending. The cache stays
        (data is data; staleness still applies), so the next evaluation starts from not-true."""
        for slot in self._slots:
            slot.trigger.reset()
            slot.true_since = slot.last_fire = slot.wake = None
            slot.consumed.clear()
        self._heap.clear()

    # --- internals --------------------------------------------------------------------------
    def _run_wakes(self, now: float, *, strictly_before: bool) -> list[Firing]:
        fired: list[Firing] = []
        heap, slots = self._heap, self._slots
        while heap and (heap[0][0] < now if strictly_before else heap[0][0] <= now):
            at, i = heapq.heappop(heap)
            slot = slots[i]
            if slot.wake != at:
                continue  # superseded by a later evaluation
            slot.wake = None
            self.evaluations += 1
            self._evaluate(slot, at, None, fired)
        return fired

    def _evaluate(self, slot: _Slot, now: float, topic_name: str | None, fired: list[Firing]) -> None:
        truth = slot.truth(self._unconsumed(slot) if slot.consumed else self._cache, now)
        fires = slot.trigger.update(now, truth)
        if fires and slot.consumes:
            messages = self._cache.messages
            slot.consumed = {name: messages[name] for name in slot.topics if name in messages}
        if fires:
            data = self._snapshot(slot, now)
            fired.append(Firing(slot.event, now, types.MappingProxyType(data),
                                types.MappingProxyType(slot.event.condition.values_read(data)), topic_name))
            self.firings += 1
        if slot.timed:
            self._schedule(slot, now, truth, fires)

    def _unconsumed(self, slot: _Slot) -> TopicCache:
        """The cache as `slot` reads it: the topics whose message it consumed left out (newer ones forgotten)."""
        cache = self._cache
        messages = cache.messages
        for name in [n for n, m in slot.consumed.items() if messages.get(n) is not m]:
            del slot.consumed[name]  # a newer message arrived there
        view = TopicCache(cache.clock)  # the event's own topics only: a few, whatever the cache holds
        view.messages = {n: messages[n] for n in slot.topics if n in messages and n not in slot.consumed}
        view.received = cache.received
        return view

    def _snapshot(self, slot: _Slot, now: float) -> dict[str, Any]:
        """The whole cache at `now`, less what the condition does not read and is stale."""
        data = dict(self._cache.messages)
        received = self._cache.received
        for name, timeout in self._timeouts:
            if name in data and name not in slot.topics and now - received[name] > timeout:
                del data[name]
        return data

    def _schedule(self, slot: _Slot, now: float, truth: bool | None, fired: bool) -> None:
        event = slot.event
        if truth is True:
            if slot.true_since is None:
                slot.true_since = now
        else:
            slot.true_since = None
        if fired:
            slot.last_fire = now
        wake: float | None = None
        if truth is True and not (event.handle_once and slot.trigger.fired):
            held = now - slot.true_since >= event.hold_for if slot.true_since is not None else False
            if not held:  # 1. the hold completes
                assert slot.true_since is not None
                wake = _first_at_least(slot.true_since, event.hold_for)
            elif (not fired and not event.on_change and slot.last_fire is not None
                  and now - slot.last_fire < event.keep_event_delay):  # 3. the delay ends
                wake = _first_at_least(slot.last_fire, event.keep_event_delay)
            if event.on_change or event.hold_for > 0:  # 2. the data goes stale
                received = self._cache.received
                for name, timeout in slot.timeouts:
                    at = received.get(name)
                    if at is not None:
                        stale = _first_beyond(at, timeout)
                        if stale > now and (wake is None or stale < wake):
                            wake = stale
        if wake != slot.wake:
            slot.wake = wake
            if wake is not None:
                heapq.heappush(self._heap, (wake, slot.index))
                if len(self._heap) > 2 * len(self._slots) + 64:
                    self._compact()

    def _compact(self) -> None:
        """Drop superseded heap entries (they pile up when wakes move on every message)."""
        self._heap = [(s.wake, s.index) for s in self._slots if s.wake is not None]
        heapq.heapify(self._heap)

