"""Why an event is (not) firing: a snapshot of every event's state, for ``sugar web`` and other tools.

`snapshot` is pure (time passed in): from the `EventDispatcher`'s cache and triggers it builds, per
event, its condition as text, the tree of that condition with each leaf's current value and truth
(true / false / unknown, and why unknown: no message yet, stale past the topic's ``data_timeout``,
consumed by the last firing, or the field absent), the condition's truth, and what holds it back
(``holds``): the leaves that make it not true, ``on_change`` waiting for a falling edge, ``hold_for``
still holding (until when), ``keep_event_delay`` (until when), ``handle_once`` spent.

Times in the snapshot are on the dispatcher's clock (``to_wall`` maps them; the Monitor's recipe time,
docs/time.md), so the snapshot of an unchanged system is the same text from one tick to the next:
`EventStates` (the Monitor's hook) publishes it on ``sugar/event_states`` (``std_msgs/String`` holding the
JSON; durable, depth 1: a late reader gets the latest) at most `RATE` times a second, only when it
changed, with ``"now"`` (that clock) and ``"wall"`` (the system's) added; `to_wall_times` makes its times
wall times.

The JSON (``"schema": "sugar/event_states"``, ``"version": 1``)::

    {"monitor": "monitor", "now": 1234.5, "wall": 1765000000.0, "events": [{
        "name": ..., "id": ..., "condition": "(/battery.data < 10.0) & ...", "polled": false,
        "options": {"on_change": ..., "hold_for": ..., "keep_event_delay": ..., "handle_once": ...},
        "truth": true | false | null, "fired": 3, "last_fired": 1765000000.25 | null,
        "firing": false,            # true: nothing holds it back (it fires on its next evaluation)
        "tree": NODE,
        "holds": [{"kind": "false" | "unknown" | "on_change" | "hold_for" | "keep_event_delay" | "handle_once",
                   "text": "...", "until": wall time (hold_for, keep_event_delay), "leaves": [leaf texts]}]}]}
    NODE = {"logic": "and" | "or" | "not", "truth": ..., "children": [NODE, ...]}
         | {"leaf": "/battery.data < 10.0", "topic": "/battery", "field": "/battery.data", "value": 42.0 (JSON),
            "truth": ...,
            "unknown": "missing" | "stale" | "consumed" | "no_field" (when truth is null),
            "received": wall time | null, "data_timeout": seconds | null}

A polled event (on a function) has ``"polled": true`` and no tree: its check runs in the Monitor.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Iterable, Mapping
from typing import Any

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from ros_sugar.core.condition import Condition, is_stale
from ros_sugar.core.dispatch import EventDispatcher
from ros_sugar.core.event import Event
from ros_sugar.core.event_trigger import EventTrigger
from ros_sugar.core.operators import ConditionLogicOp
from ros_sugar.io.fields import MISSING, field_label, safe_reader
from ros_sugar.io.msg_json import to_json_value
from ros_sugar.io.msg_types import is_message_class, type_name

__all__ = ["EVENT_STATES_QOS", "EVENT_STATES_TOPIC", "MAX_BYTES", "MAX_VALUE_CHARS", "RATE", "EventStates", "dumps",
           "event_state", "snapshot", "to_wall_times"]

EVENT_STATES_TOPIC = "sugar/event_states"  # relative, like sugar/events
# durable, depth 1: a reader that joins late gets the latest snapshot at once
EVENT_STATES_QOS = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,  # type: ignore[no-untyped-call]
                              reliability=ReliabilityPolicy.RELIABLE)
RATE = 2.0  # Hz at most
MAX_VALUE_CHARS = 200  # a leaf value longer than this (as JSON) is shown as its type and length
MAX_BYTES = 512 * 1024  # past this, the snapshot's last events are left out (and counted)

_LOGIC = {ConditionLogicOp.AND: "and", ConditionLogicOp.OR: "or", ConditionLogicOp.NOT: "not"}


def _shown_value(value: Any) -> Any:
    """`value` as JSON, or a short description of it when it is a whole message or too long."""
    if is_message_class(type(value)):
        return {"$msg": type_name(type(value))}
    try:
        plain = to_json_value(value)
        text = json.dumps(plain, allow_nan=False)
    except (TypeError, ValueError):
        text = plain = repr(value)
    if len(text) > MAX_VALUE_CHARS:
        return {"$value": type(value).__name__, "chars": len(text)}
    return plain


def _leaf(leaf: Condition, messages: Mapping[str, Any], received: Mapping[str, float], consumed: frozenset[str],
          now: float, to_wall: Callable[[float], float]) -> dict[str, Any]:
    topic = leaf.topic
    assert topic is not None
    name = topic.name
    at = received.get(name)
    node: dict[str, Any] = {"leaf": str(leaf), "topic": name, "field": field_label(name, leaf.path), "value": None,
                            "truth": None,
                            "received": None if at is None else to_wall(at), "data_timeout": topic.data_timeout}
    msg = messages.get(name)
    if msg is None:
        node["unknown"] = "missing"
        return node
    if leaf.path:
        value = safe_reader(leaf.path)(msg)
        if value is not MISSING:
            node["value"] = _shown_value(value)
    else:
        node["value"] = {"$msg": type_name(type(msg))}
    if name in consumed:
        node["unknown"] = "consumed"
    elif is_stale(topic, received, now):
        node["unknown"] = "stale"
    elif leaf.path and safe_reader(leaf.path)(msg) is MISSING:
        node["unknown"] = "no_field"
    else:
        node["truth"] = leaf.interpret(messages, received, now)
    return node


def _tree(condition: Condition, messages: Mapping[str, Any], received: Mapping[str, float], consumed: frozenset[str],
          now: float, to_wall: Callable[[float], float]) -> dict[str, Any]:
    if condition.is_leaf:
        return _leaf(condition, messages, received, consumed, now, to_wall)
    children = [_tree(c, messages, received, consumed, now, to_wall) for c in condition.conditions]
    truths = [c["truth"] for c in children]
    truth: bool | None
    if condition.logic is ConditionLogicOp.NOT:
        truth = None if truths[0] is None else not truths[0]
    else:
        dominant = condition.logic is ConditionLogicOp.OR  # Kleene: True dominates OR, False dominates AND
        truth = dominant if dominant in truths else (None if None in truths else not dominant)
    assert condition.logic is not None
    return {"logic": _LOGIC[condition.logic], "truth": truth, "children": children}


def _blockers(node: Mapping[str, Any], want: bool) -> list[Mapping[str, Any]]:
    """The leaves of `node` that keep it from being `want` (empty when it is)."""
    if node["truth"] is want:
        return []
    if "leaf" in node:
        return [node]
    children = node["children"]
    if node["logic"] == "not":
        return _blockers(children[0], not want)
    # AND wanted True / OR wanted False: each child that is not `want` holds it; the other way: every child does
    conjunctive = (node["logic"] == "and") == want
    return [leaf for c in children if not conjunctive or c["truth"] is not want for leaf in _blockers(c, want)]


_UNKNOWN_TEXT = {"missing": "no message yet", "stale": "stale: older than its data_timeout",
                 "consumed": "consumed by the last firing: waiting for a newer message",
                 "no_field": "the field is absent from the message"}


def _leaf_text(leaf: Mapping[str, Any]) -> str:
    if leaf["truth"] is None:
        return f"{leaf['leaf']}: unknown ({_UNKNOWN_TEXT[leaf['unknown']]})"
    value = json.dumps(leaf["value"])
    return f"{leaf['leaf']}: {'true' if leaf['truth'] else 'false'} (value {value})"


def _holds(event: Event, trigger: EventTrigger, tree: Mapping[str, Any], now: float,
           to_wall: Callable[[float], float]) -> list[dict[str, Any]]:
    holds: list[dict[str, Any]] = []
    truth = tree["truth"]
    if event.handle_once and trigger.fired:
        holds.append({"kind": "handle_once", "text": "handle_once: it fired once already; spent until the next "
                                                     "bringup"})
    if truth is not True:
        leaves = _blockers(tree, True)
        kind = "false" if truth is False else "unknown"
        holds.append({"kind": kind, "text": f"the condition is {kind}: " + "; ".join(_leaf_text(x) for x in leaves),
                      "leaves": [x["leaf"] for x in leaves]})
        return holds
    if event.hold_for > 0:
        since = trigger.true_since
        if since is None or now - since < event.hold_for:
            until = (now if since is None else since) + event.hold_for
            holds.append({"kind": "hold_for", "until": to_wall(until),
                          "text": f"hold_for: true, but not yet for {event.hold_for:g} s"})
            return holds
    if event.on_change and trigger.active:
        holds.append({"kind": "on_change", "text": "on_change: it fired when the condition became true; it waits "
                                                   "for the condition to be false before it can fire again"})
    last = trigger.last_fire
    if not event.on_change and last is not None and now - last < event.keep_event_delay:
        holds.append({"kind": "keep_event_delay", "until": to_wall(last + event.keep_event_delay),
                      "text": f"keep_event_delay: it fired less than {event.keep_event_delay:g} s ago"})
    return holds


def event_state(event: Event, trigger: EventTrigger | None, messages: Mapping[str, Any],
                received: Mapping[str, float], consumed: frozenset[str], now: float,
                to_wall: Callable[[float], float]) -> dict[str, Any]:
    """One event's entry of the snapshot (the module doc); `trigger` None for a polled event."""
    state: dict[str, Any] = {"name": event.name, "id": event.id, "options": event.options(),
                             "polled": event.is_generic}
    if event.is_generic or trigger is None:
        state.update(condition=f"polled: {event.name} at {event.check_rate:g} Hz", truth=None, fired=None,
                     last_fired=None, firing=False, tree=None,
                     holds=[{"kind": "polled", "text": "polled from a function in the Monitor: its state is not "
                                                        "shown here"}])
        return state
    tree = _tree(event.condition, messages, received, consumed, now, to_wall)
    holds = _holds(event, trigger, tree, now, to_wall)
    last = trigger.last_fire
    state.update(condition=str(event.condition), truth=tree["truth"], fired=trigger.fired,
                 last_fired=None if last is None else to_wall(last), firing=not holds, tree=tree, holds=holds)
    return state


def snapshot(dispatcher: EventDispatcher, now: float, to_wall: Callable[[float], float], *,
             polled: Iterable[Event] = (), monitor: str = "") -> dict[str, Any]:
    """Every event's state at monotonic time `now` (the module doc)."""
    cache: Any = dispatcher.cache
    messages, received = cache.messages, cache.received
    events = [event_state(e, t, messages, received, consumed, now, to_wall)
              for e, t, consumed in dispatcher.states()]
    events += [event_state(e, None, {}, {}, frozenset(), now, to_wall) for e in polled]
    return {"schema": "sugar/event_states", "version": 1, "monitor": monitor, "events": events}


def dumps(state: Mapping[str, Any], max_bytes: int = MAX_BYTES) -> str:
    """`state` as JSON text of at most `max_bytes`: the last events are left out (counted in ``"left_out"``)."""
    text = json.dumps(state, separators=(",", ":"), allow_nan=False, default=repr)
    events = list(state["events"])
    while len(text) > max_bytes and events:
        keep = max(0, len(events) * max_bytes // len(text) - 1)
        events = events[:keep]
        text = json.dumps({**state, "events": events, "left_out": len(state["events"]) - len(events)},
                          separators=(",", ":"), allow_nan=False, default=repr)
    return text


class EventStates:
    """The Monitor's hook: ``EventStates(node, dispatcher, polled, lock, clock=recipe_clock.now)`` publishes
    `snapshot` on ``sugar/event_states`` at most `RATE` Hz (a steady timer: it goes on while a simulated
    ``/clock`` stops), only when it changed. The snapshot's times are on `clock` (the dispatcher's, recipe
    time: docs/time.md), and each published one says ``"now"`` on that clock and ``"wall"`` (``time.time()``)
    at that moment, from which a reader makes wall times (`to_wall_times`)."""

    def __init__(self, node: Any, dispatcher: EventDispatcher, polled: Iterable[Event] = (),
                 lock: Any = None, *, clock: Callable[[], float] = time.monotonic) -> None:
        import threading

        from std_msgs.msg import String

        from ros_sugar.core.ros_clock import steady_clock

        self._node = node
        self._dispatcher = dispatcher
        self._polled = tuple(polled)
        self._lock = lock if lock is not None else threading.Lock()  # the node's publish lock
        self._clock = clock
        self._string = String
        self._pub = node.create_publisher(String, EVENT_STATES_TOPIC, EVENT_STATES_QOS)
        self._last = ""
        self.published = 0
        node.create_timer(1.0 / RATE, self.tick, clock=steady_clock())

    def tick(self) -> None:
        now = self._clock()
        state = snapshot(self._dispatcher, now, lambda t: round(t, 3), polled=self._polled,
                         monitor=self._node.get_name())
        text = dumps(state)
        if text == self._last:  # the same state: nothing to say (the stamps below change on every tick)
            return
        self._last = text
        stamped = dumps({**state, "now": round(now, 3), "wall": round(time.time(), 3)})
        with self._lock:
            if not (getattr(self._node, "_alive", True) and self._node.context.ok()):
                return  # the Monitor is being destroyed
            self._pub.publish(self._string(data=stamped))
        self.published += 1


def to_wall_times(state: Mapping[str, Any]) -> dict[str, Any]:
    """A published snapshot with its times (``last_fired``, a hold's ``until``, a leaf's ``received``) made wall
    times, from its ``"now"`` and ``"wall"`` (unchanged without them)."""
    if not isinstance(state.get("now"), (int, float)) or not isinstance(state.get("wall"), (int, float)):
        return dict(state)
    offset = float(state["wall"]) - float(state["now"])

    def wall(t: Any) -> Any:
        return round(t + offset, 3) if isinstance(t, (int, float)) and not isinstance(t, bool) else t

    def tree(node: Any) -> Any:
        if not isinstance(node, Mapping):
            return node
        if "leaf" in node:
            return {**node, "received": wall(node.get("received"))}
        return {**node, "children": [tree(c) for c in node.get("children") or []]}

    events = []
    for e in state.get("events") or []:
        if not isinstance(e, Mapping):
            continue
        events.append({**e, "last_fired": wall(e.get("last_fired")), "tree": tree(e.get("tree")),
                       "holds": [{**h, "until": wall(h["until"])} if isinstance(h, Mapping) and "until" in h else h
                                 for h in e.get("holds") or []]})
    return {**state, "events": events}
