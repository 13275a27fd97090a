"""`EventIndex`: from a topic name to the events that read it, so a message is evaluated
against those events only and its cost does not grow with unrelated events."""

from __future__ import annotations

from collections.abc import Iterable

from ..errors import InvalidCondition
from ..io.topic import Topic
from .event import Event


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
        topics = event.topics
        for name, topic in topics.items():
            known = self._topics.get(name)
            if known is not None and known.msg_type is not topic.msg_type:
                raise InvalidCondition(
                    f"event '{event.name}' reads '{name}' as {topic.type_name}, "
                    f"but another event reads it as {known.type_name}"
                )
        self._events[event.id] = event
        for name, topic in topics.items():
            self._topics.setdefault(name, topic)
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
