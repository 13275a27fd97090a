"""`Event`: a condition on topic data that, when it fires, triggers actions.

An Event is a description: it holds the condition, its firing options, a name and an id,
and serializes to JSON. When it fires is decided by an `EventTrigger`, which the Monitor
owns (one per event); `Event.trigger()` makes one with this event's options.

A *generic* event (Sugarcoat 0.7) has a check instead of a condition: ``Event(is_docked,
check_rate=2.0)`` or ``Event(Action(is_close, args=(odom.msg.pose.pose.position.x,)),
check_rate=2.0)``, a function returning a bool, called at ``check_rate`` Hz by the Monitor
(`ros_sugar.core.event_poller`), its topic-filled arguments read as an action's are. It fires
on TRUE with the same options; a check that returns None, raises or lacks its data is UNKNOWN.
"""

from __future__ import annotations

import uuid
from collections.abc import Callable, Collection, Mapping, Sequence
from typing import Any

from .. import _json as J
from .._shown import shown
from ..errors import InvalidEventOption, InvalidType, SerializationError, SugarError
from ..io.topic import Topic
from ..limits import MAX_SECONDS, finite_real
from .action import Action, ActionContext, ActionKind, MissingActionArgument
from .condition import Condition
from .condition_builder import MsgConditionBuilder
from .event_trigger import EventTrigger
from .operators import ConditionLogicOp

SCHEMA = "ros_sugar/event"
VERSION = 1          # an event on a condition
CHECK_VERSION = 2    # version 2 adds `check` (a generic event) as the alternative to `condition`
_OPTIONS = ("on_change", "handle_once", "keep_event_delay", "hold_for")
_CHECK_KEYS = ("action", "check_rate")


def on_any(topics: Topic | Sequence[Topic]) -> Condition:
    """OnAny: TRUE once every topic has fresh data (one topic, or an AND over several; a firing of the AND
    consumes its messages, so it fires again once every topic has a newer one: `EventDispatcher`)."""
    if isinstance(topics, Topic):
        return Condition.leaf(topics, (), "any")
    if not topics or not all(isinstance(t, Topic) for t in topics):
        raise InvalidType(f"Event takes a Condition, a Topic or a non-empty list of Topics, got {shown(topics)}")
    names = [t.name for t in topics]
    if len(set(names)) != len(names):
        raise InvalidEventOption(f"Event over topics {names}: a topic is listed twice")
    leaves = tuple(Condition.leaf(t, (), "any") for t in topics)
    return leaves[0] if len(leaves) == 1 else Condition.compose(ConditionLogicOp.AND, leaves)


def _seconds(name: str, value: Any, event: str) -> float:
    seconds = finite_real(value)
    if seconds is None or not 0 <= seconds <= MAX_SECONDS:
        raise InvalidEventOption(f"event '{event}': {name} must be a number of seconds >= 0 and <= "
                                 f"{MAX_SECONDS:.0f}, got {shown(value)}")
    return seconds


class Event:
    """``Event(topic.msg.data < 10.0)``, or ``Event(topic)`` to fire on any fresh message (OnAny).

    ``Event([topic_a, topic_b])`` is OnAny over several topics: it fires once all have fresh data.
    ``Event(check, check_rate=1.0)`` (a function, or an `Action` of one with topic-filled arguments)
    is a generic event: the Monitor polls the check at ``check_rate`` Hz (see the module doc).

    Options: ``on_change`` (fire on transitions into TRUE), ``handle_once`` (at most once per
    bringup), ``keep_event_delay`` (seconds without re-firing), ``hold_for`` (seconds the
    condition must stay TRUE first), ``name`` (defaults to the condition's text).
    """

    __slots__ = ("_condition", "_id", "check", "check_rate", "handle_once", "hold_for", "keep_event_delay", "name",
                 "on_change")

    def __init__(
        self,
        event_condition: Condition | Topic | Sequence[Topic] | Action | Callable[..., Any],
        *,
        on_change: bool = False,
        handle_once: bool = False,
        keep_event_delay: float = 0.0,
        hold_for: float = 0.0,
        name: str | None = None,
        event_id: str | None = None,
        check_rate: float | None = None,
    ) -> None:
        if isinstance(event_condition, (Topic, list, tuple)):
            event_condition = on_any(event_condition)
        self.check: Action | None = None  # a generic event's check (it has no `condition`)
        self.check_rate: float | None = None
        self._condition: Condition | None = None
        if isinstance(event_condition, Condition):
            if check_rate is not None:
                raise InvalidEventOption(f"event '{name or event_condition}': check_rate is the polling rate of an "
                                         "event on a function; an event on a condition is evaluated on each message")
            self._condition = event_condition
        elif isinstance(event_condition, Action) or (callable(event_condition)
                                                     and not isinstance(event_condition, MsgConditionBuilder)):
            self.check, self.check_rate = _check(event_condition, check_rate, name)
        else:
            raise InvalidType(f"Event takes a Condition (e.g. topic.msg.data < 10), a Topic, a list of Topics, or a "
                              f"function returning a bool (with check_rate=), got {shown(event_condition)} "
                              f"({type(event_condition).__name__})")
        if name is not None and (not isinstance(name, str) or not name.strip()):
            raise InvalidEventOption(f"event name must be a non-empty string, got {shown(name)}")
        self.name: str = name if name is not None else (
            str(self._condition) if self.check is None else self.check.label)
        for flag, value in (("on_change", on_change), ("handle_once", handle_once)):
            if not isinstance(value, bool):
                raise InvalidEventOption(f"event '{self.name}': {flag} must be a bool, got {shown(value)}")
        self.on_change = on_change
        self.handle_once = handle_once
        self.keep_event_delay = _seconds("keep_event_delay", keep_event_delay, self.name)
        self.hold_for = _seconds("hold_for", hold_for, self.name)
        if event_id is not None and (not isinstance(event_id, str) or not event_id):
            raise InvalidEventOption(f"event '{self.name}': id must be a non-empty string, got {shown(event_id)}")
        self._id = event_id or uuid.uuid4().hex

    @property
    def id(self) -> str:
        """Stable identity across processes (kept by JSON)."""
        return self._id

    @property
    def is_generic(self) -> bool:
        """True for an event polled from a function (`check`, `check_rate`) rather than evaluated on messages."""
        return self.check is not None

    @property
    def condition(self) -> Condition:
        """The Condition this event evaluates (a generic event has none: it has a `check`)."""
        if self._condition is None:
            raise InvalidType(f"event '{self.name}' is polled from a function (check_rate {self.check_rate} Hz): "
                              "it has a check, not a condition")
        return self._condition

    @property
    def topics(self) -> dict[str, Topic]:
        """The topics this event reads, by name (a generic event: those its check's arguments read)."""
        if self.check is None:
            return self.condition.topics()
        values = [*self.check.args, *self.check.kwargs.values()]
        return {v.topic.name: v.topic for v in values if isinstance(v, MsgConditionBuilder)}

    def evaluate(self, cache: Mapping[str, Any], now: float | None = None) -> bool:
        """Whether the condition is TRUE on `cache` (no edge/throttle state: see `trigger`); a generic event
        runs its check here, with its arguments read from `cache` (and raises as the check does)."""
        if self.check is None:
            return self.condition.evaluate(cache, now)
        return check_truth(self, ActionContext(topics=cache)) is True

    def trigger(self) -> EventTrigger:
        """A fresh state machine with this event's firing options."""
        return EventTrigger(on_change=self.on_change, handle_once=self.handle_once,
                            keep_event_delay=self.keep_event_delay, hold_for=self.hold_for)

    def options(self) -> dict[str, Any]:
        return {"on_change": self.on_change, "handle_once": self.handle_once,
                "keep_event_delay": self.keep_event_delay, "hold_for": self.hold_for}

    def __repr__(self) -> str:
        opts = ", ".join(f"{k}={v}" for k, v in {**self.options(), "check_rate": self.check_rate}.items() if v)
        return f"Event({self.name!r}{', ' + opts if opts else ''})"

    # --- JSON -----------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """Version 1 for an event on a condition (what every reader of version 1 reads), version 2 with a
        ``check`` for a generic event."""
        head = {"id": self.id, "name": self.name, "options": self.options()}
        if self.check is None:
            return {"schema": SCHEMA, "version": VERSION, **head, "condition": self.condition.to_dict()}
        try:
            action = self.check.to_dict()
        except SugarError as exc:
            raise InvalidEventOption(f"event '{self.name}': its check {exc}") from exc
        return {"schema": SCHEMA, "version": CHECK_VERSION, **head,
                "check": {"action": action, "check_rate": self.check_rate}}

    def to_json(self) -> str:
        return J.dumps(self.to_dict(), f"event '{self.name}'")

    @classmethod
    def from_dict(cls, data: Any, where: str = "event", *, allowed_functions: Collection[str] = ()) -> Event:
        """An Event from its JSON object; a generic event's check function loads only if its
        ``module:function`` is in `allowed_functions` (as an action's)."""
        data = J.mapping(data, where)
        generic = _version(data, where) == CHECK_VERSION
        data = J.record(data, where, (*J.HEADER, "id", "name", "options", "check" if generic else "condition"))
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
        source: Condition | Action
        if generic:
            at = f"{where}.check"
            check = J.record(J.field(data, "check", dict, where), at, _CHECK_KEYS)
            source = Action.from_dict(J.field(check, "action", dict, at), allowed_functions=allowed_functions,
                                      where=f"{at}.action")
            kwargs["check_rate"] = J.field(check, "check_rate", (int, float), at)
        else:
            source = Condition.from_dict(J.field(data, "condition", dict, where), f"{where}.condition")
        try:
            return cls(source, name=name, event_id=event_id, **kwargs)
        except (InvalidEventOption, InvalidType) as exc:
            raise SerializationError(f"{where}: {exc}") from exc

    @classmethod
    def from_json(cls, text: str | bytes, *, allowed_functions: Collection[str] = ()) -> Event:
        return cls.from_dict(J.loads(text, "event"), allowed_functions=allowed_functions)


def _version(data: dict[str, Any], where: str) -> int:
    """The header's version, checked: 1 (a condition) or 2 (a check); another schema or version is refused."""
    got = J.field(data, "schema", str, where)
    if got != SCHEMA:
        raise SerializationError(f"{where}.schema: expected '{SCHEMA}', got '{got:.60}'")
    version = J.field(data, "version", int, where)
    if version not in (VERSION, CHECK_VERSION):
        raise SerializationError(f"{where}.version: this Sugar reads versions {VERSION} (an event on a condition) "
                                 f"and {CHECK_VERSION} (an event on a check), got {version}")
    return int(version)


class InvalidCheck(SugarError, TypeError):
    """A generic event's check returned something other than a bool or None."""


def _check(source: Action | Callable[..., Any], check_rate: Any, name: str | None) -> tuple[Action, float]:
    action = source if isinstance(source, Action) else Action(source)
    label = name or action.label
    if action.kind is not ActionKind.FUNCTION:
        what = "a built-in" if action.kind is ActionKind.BUILTIN else "a component method"
        raise InvalidEventOption(f"event '{label}': its check runs in the Monitor and must be a function or "
                                 f"coroutine returning a bool, not {what} ('{action.label}')")
    rate = 1.0 if check_rate is None else finite_real(check_rate)
    if rate is None or not rate > 0:
        raise InvalidEventOption(f"event '{label}': check_rate must be a number of Hz > 0 (finite), "
                                 f"got {shown(check_rate)}")
    return action, rate


def check_truth(event: Event, context: ActionContext) -> bool | None:
    """Run `event`'s check with `context` (its arguments read from ``context.topics``): True, False, or None
    (UNKNOWN) when it returned None or an argument has no data yet. A check that raises raises; one that
    returns anything else is an `InvalidCheck`."""
    assert event.check is not None
    try:
        result = event.check.execute(context)
    except MissingActionArgument:
        return None
    if result is None or isinstance(result, bool):
        return result
    raise InvalidCheck(f"event '{event.name}': check '{event.check.label}' returned {shown(result)} "
                       f"({type(result).__name__}); a check returns True, False or None (unknown)")
