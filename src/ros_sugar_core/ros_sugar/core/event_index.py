"""`EventIndex`: from a topic name to the events that read it, so a message is evaluated
against those events only and its cost does not grow with unrelated events."""

from __future__ import annotations

from collections.abc import Iterable

from ..errors import InvalidCondition
from ..io.topic import Topic
from .event import Event


def add_topics(known: dict[str, Topic], event: Event) -> None:
    """Add `event`'s topics to `known` (name -> Topic); InvalidCondition, adding nothing, when `event`
    reads a topic as another type than an event before it."""
    for name, topic in event.topics.items():
        other = known.get(name)
        if other is not None and other.msg_type is not topic.msg_type:
            raise InvalidCondition(f"event '{event.name}' reads '{name}' as {topic.type_name}, "
                                   f"but another event reads it as {other.type_name}")
    for name, topic in event.topics.items():
        known.setdefault(name, topic)


class EventIndex:
    def __init__(self, events: Iterable[Event] = ()) -> None:
        self._by_topic: dict[str, tuple[Event, ...]] = {}
        self._topics: dict[str, Topic] = {}
        self._events: dict[str, Event] = {}
        for event in events:
            self.add(event)

    def add(self, event: Event) -> None:
        if event.is_generic:
            raise InvalidCondition(f"event '{event.name}' is polled from a function (check_rate): an EventPoller "
                                   "runs it, not the index of events evaluated on messages")
        if event.id in self._events:
            raise InvalidCondition(f"event '{event.name}' (id {event.id}) is already indexed")
        add_topics(self._topics, event)
        self._events[event.id] = event
        for name in event.topics:
            self._by_topic[name] = (*self._by_topic.get(name, ()), event)

    def events_for(self, topic_name: str) -> tuple[Event, ...]:
        """The events whose condition reads `topic_name` (empty if none)."""
        return self._by_topic.get(topic_name, ())

    @property
    def topics(self) -> dict[str, Topic]:
        """Every topic some event reads (one Topic per name: what the Monitor subscribes to)."""
        return dict(self._topics)

    @property
    def events(self) -> tuple[Event, ...]:
        return tuple(self._events.values())

    def __len__(self) -> int:
        return len(self._events)
