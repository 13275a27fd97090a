"""`Event`: a condition on topic data that, when it fires, triggers actions.

An Event is a description: it holds the condition, its firing options, a name and an id,
and serializes to JSON. When it fires is decided by an `EventTrigger`, which the Monitor
owns (one per event); `Event.trigger()` makes one with this event's options.
"""

from __future__ import annotations

import uuid
from collections.abc import Mapping, Sequence
from typing import Any

from .. import _json as J
from ..errors import InvalidEventOption, InvalidType, SerializationError
from ..io.topic import Topic
from ..limits import finite_real
from .condition import Condition
from .event_trigger import EventTrigger
from .operators import ConditionLogicOp

SCHEMA = "ros_sugar/event"
VERSION = 1
_OPTIONS = ("on_change", "handle_once", "keep_event_delay", "hold_for")


def on_any(topics: Topic | Sequence[Topic]) -> Condition:
    """OnAny: TRUE once every topic has fresh data (one topic, or an AND over several)."""
    if isinstance(topics, Topic):
        return Condition.leaf(topics, (), "any")
    if not topics or not all(isinstance(t, Topic) for t in topics):
        raise InvalidType(f"Event takes a Condition, a Topic or a non-empty list of Topics, got {topics!r}")
    names = [t.name for t in topics]
    if len(set(names)) != len(names):
        raise InvalidEventOption(f"Event over topics {names}: a topic is listed twice")
    leaves = tuple(Condition.leaf(t, (), "any") for t in topics)
    return leaves[0] if len(leaves) == 1 else Condition.compose(ConditionLogicOp.AND, leaves)


def _seconds(name: str, value: Any, event: str) -> float:
    seconds = finite_real(value)
    if seconds is None or seconds < 0:
        raise InvalidEventOption(f"event '{event}': {name} must be a number of seconds >= 0 (finite), "
                                 f"got {value!r:.60}")
    return seconds


class Event:
    """``Event(topic.msg.data < 10.0)``, or ``Event(topic)`` to fire on any fresh message (OnAny).

    ``Event([topic_a, topic_b])`` is OnAny over several topics: it fires once all have fresh data.

    Options: ``on_change`` (fire on transitions into TRUE), ``handle_once`` (at most once per
    bringup), ``keep_event_delay`` (seconds without re-firing), ``hold_for`` (seconds the
    condition must stay TRUE first), ``name`` (defaults to the condition's text).
    """

    __slots__ = ("_id", "condition", "handle_once", "hold_for", "keep_event_delay", "name", "on_change")

    def __init__(
        self,
        event_condition: Condition | Topic | Sequence[Topic],
        *,
        on_change: bool = False,
        handle_once: bool = False,
        keep_event_delay: float = 0.0,
        hold_for: float = 0.0,
        name: str | None = None,
        event_id: str | None = None,
    ) -> None:
        if isinstance(event_condition, (Topic, list, tuple)):
            event_condition = on_any(event_condition)
        if not isinstance(event_condition, Condition):
            raise InvalidType(f"Event takes a Condition (e.g. topic.msg.data < 10), a Topic or a list of Topics, "
                              f"got {event_condition!r} ({type(event_condition).__name__})")
        self.condition = event_condition
        if name is not None and (not isinstance(name, str) or not name.strip()):
            raise InvalidEventOption(f"event name must be a non-empty string, got {name!r}")
        self.name: str = name if name is not None else str(event_condition)
        for flag, value in (("on_change", on_change), ("handle_once", handle_once)):
            if not isinstance(value, bool):
                raise InvalidEventOption(f"event '{self.name}': {flag} must be a bool, got {value!r}")
        self.on_change = on_change
        self.handle_once = handle_once
        self.keep_event_delay = _seconds("keep_event_delay", keep_event_delay, self.name)
        self.hold_for = _seconds("hold_for", hold_for, self.name)
        if event_id is not None and (not isinstance(event_id, str) or not event_id):
            raise InvalidEventOption(f"event '{self.name}': id must be a non-empty string, got {event_id!r}")
        self._id = event_id or uuid.uuid4().hex

    @property
    def id(self) -> str:
        """Stable identity across processes (kept by JSON)."""
        return self._id

    @property
    def topics(self) -> dict[str, Topic]:
        """The topics this event reads, by name."""
        return self.condition.topics()

    def evaluate(self, cache: Mapping[str, Any], now: float | None = None) -> bool:
        """Whether the condition is TRUE on `cache` (no edge/throttle state: see `trigger`)."""
        return self.condition.evaluate(cache, now)

    def trigger(self) -> EventTrigger:
        """A fresh state machine with this event's firing options."""
        return EventTrigger(on_change=self.on_change, handle_once=self.handle_once,
                            keep_event_delay=self.keep_event_delay, hold_for=self.hold_for)

    def options(self) -> dict[str, Any]:
        return {"on_change": self.on_change, "handle_once": self.handle_once,
                "keep_event_delay": self.keep_event_delay, "hold_for": self.hold_for}

    def __repr__(self) -> str:
        opts = ", ".join(f"{k}={v}" for k, v in self.options().items() if v)
        return f"Event({self.name!r}{', ' + opts if opts else ''})"

    # --- JSON -----------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        return {"schema": SCHEMA, "version": VERSION, "id": self.id, "name": self.name,
                "options": self.options(), "condition": self.condition.to_dict()}

    def to_json(self) -> str:
        return J.dumps(self.to_dict(), f"event '{self.name}'")

    @classmethod
    def from_dict(cls, data: Any, where: str = "event") -> Event:
        data = J.record(data, where, (*J.HEADER, "id", "name", "options", "condition"))
        J.schema(data, SCHEMA, VERSION, where)
        name = J.field(data, "name", str, where)
        event_id = J.field(data, "id", str, where)
        at = f"{where}.options"
        options = J.record(J.field(data, "options", dict, where, default={}), at, _OPTIONS)
        kwargs = {
            "on_change": J.field(options, "on_change", bool, at, False),
            "handle_once": J.field(options, "handle_once", bool, at, False),
            "keep_event_delay": J.field(options, "keep_event_delay", (int, float), at, 0.0),
            "hold_for": J.field(options, "hold_for", (int, float), at, 0.0),
        }
        condition = Condition.from_dict(J.field(data, "condition", dict, where), f"{where}.condition")
        try:
            return cls(condition, name=name, event_id=event_id, **kwargs)
        except InvalidEventOption as exc:
            raise SerializationError(f"{where}: {exc}") from exc

    @classmethod
    def from_json(cls, text: str | bytes) -> Event:
        return cls.from_dict(J.loads(text, "event"))
