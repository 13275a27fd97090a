"""What ``sugar check`` says of a recipe: its description and its findings. Nothing is started.

Errors (``sugar check`` exits 1):

- ``refused``: what bring-up would refuse, from the code bring-up runs (`Launcher.check`), and in
  multi-process mode what the Monitor process would refuse loading its parameters
  (`monitor_arguments` and the `Monitor` constructor, as the ``monitor`` executable does);
- ``never-true``: a condition no data can make TRUE (`satisfiability`).

Warnings:

- ``always-true``: a condition TRUE on every message (an OnAny event is so by design: not flagged);
- ``self-trigger``: an action publishes on a topic its own event reads (a built-in
  ``publish_message``), or is a method of a component that declares such a topic as an output;
- ``opposite-lifecycle``: two events that can be TRUE on the same data send opposite lifecycle
  actions (start or restart vs stop or shutdown) to one component;
- ``no-publisher``: topics events read that no component declares as an output (said once;
  fine for sensors and other systems' topics);
- ``hold-vs-timeout``: ``hold_for`` or ``keep_event_delay`` longer than a topic's ``data_timeout``;
- ``rarely-knowable``: an AND that needs two or more topics with a ``data_timeout`` fresh at
  once, the shortest of them under `RARELY_KNOWABLE_TIMEOUT` seconds;
- ``unreasoned-operator``: a condition uses an operator that has no interval semantics
  (`ros_sugar.core.operators.Semantics`): its leaves are reasoned about as free booleans only.
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Iterator
from typing import Any

import attrs

from ros_sugar.core.action import Action, ActionKind
from ros_sugar.core.base_component import BaseComponent
from ros_sugar.core.condition import Condition
from ros_sugar.core.event import Event
from ros_sugar.core.operators import ConditionLogicOp, Semantics
from ros_sugar.errors import SugarError
from ros_sugar.io.topic import Topic

from ..recipe import Recipe
from ..recipe_hosts import LOCAL_HOST
from ..recipe_params import MONITOR_NODE
from .satisfiability import Verdict, always_true, can_be_true, jointly_possible, unreasoned_operators

__all__ = ["RARELY_KNOWABLE_TIMEOUT", "Finding", "describe", "findings"]

RARELY_KNOWABLE_TIMEOUT = 0.5  # seconds
_UP, _DOWN = frozenset({"start", "restart"}), frozenset({"stop", "shutdown"})
_LIFECYCLE = _UP | _DOWN


@attrs.frozen
class Finding:
    level: str  # "error" or "warning"
    code: str
    reason: str
    event: str | None = None

    def to_dict(self) -> dict[str, Any]:
        return {"level": self.level, "code": self.code, "event": self.event, "reason": self.reason}

    def __str__(self) -> str:
        return f"{self.level:<7} [{self.code}] " + (f"event '{self.event}': " if self.event else "") + self.reason


# --- description -----------------------------------------------------------------------------------
def _seconds(value: float | None) -> str:
    return "never stale" if value is None else f"{value:g} s"


def action_text(action: Action) -> str:
    """``stop navigator (lifecycle, in the Monitor)``, ``navigator.record (method, in navigator)``..."""
    component = _lifecycle_target(action)
    if component is not None:
        return f"{action.name} {component} (lifecycle)"
    if action.kind is ActionKind.COMPONENT:
        return f"{action.label} (method, runs in component '{action.component}')"
    if action.kind is ActionKind.BUILTIN:
        args = ", ".join(f"{k}={_arg(v)}" for k, v in action.kwargs.items() if v is not None)
        return f"{action.name}({args}) (built-in, runs in the Monitor)"
    return f"{action.label} (function, runs in the Monitor)"


def _arg(value: Any) -> str:
    if isinstance(value, Topic):
        return value.name
    if isinstance(value, BaseComponent):
        return value.component_name
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def describe(recipe: Recipe) -> dict[str, Any]:
    """Components and events (topics, options, actions) of the recipe, as JSON-ready data."""
    return {
        "mode": "multi-process" if recipe.multiprocessing else "threaded",
        "components": [{"name": c.component_name, "class": f"{type(c).__module__}:{type(c).__qualname__}",
                        "inputs": [t.name for t in c.inputs], "outputs": [t.name for t in c.outputs],
                        "host": recipe.hosts.get(c.component_name, LOCAL_HOST)}
                       for c in recipe.components],
        "hosts": recipe.components_by_host(),
        "events": [{"name": e.name, "condition": _condition_text(e),
                    "topics": [_topic(t) for t in e.topics.values()],
                    "action_topics": [] if e.is_generic else [  # (a polled event's actions get its check's data)
                        _topic(t) for t in {n: t for a in acts for n, t in a.topics.items()
                                            if n not in e.topics}.values()],
                    "options": {k: v for k, v in e.options().items() if v},
                    "actions": [action_text(a) for a in acts]}
                   for e, acts in recipe.events_actions],
    }


def _topic(topic: Any) -> dict[str, Any]:
    return {"name": topic.name, "type": topic.type_name, "data_timeout": topic.data_timeout}


def _condition_text(event: Event) -> str:
    if event.is_generic:
        assert event.check is not None
        return f"polled: {event.check.label}() at {event.check_rate:g} Hz"
    return str(event.condition)


# --- findings ----------------------------------------------------------------------------------------
def _event_of(message: str) -> str | None:
    match = re.search(r"event '([^']+)'", message)
    return match.group(1) if match else None


def _refusals(recipe: Recipe) -> Iterator[Finding]:
    try:
        params = recipe.check()
        if params is not None:  # what the monitor process does with its parameters
            from .._monitor_params import monitor_arguments
            from ..monitor import Monitor

            Monitor(MONITOR_NODE, **monitor_arguments(params.monitor.params))
    except SugarError as exc:
        text = str(exc)
        yield Finding("error", "refused", f"bringup refuses it: {text}", _event_of(text))


def _only_on_any(condition: Condition) -> bool:
    return all(leaf.op.semantics is Semantics.PRESENCE for leaf in condition.leaves())


def _truth(event: Event) -> Iterator[Finding]:
    verdict, _ = can_be_true(event.condition)
    if verdict is Verdict.NEVER:
        yield Finding("error", "never-true", f"its condition can never be true: {event.condition}", event.name)
    elif not _only_on_any(event.condition) and always_true(event.condition) is Verdict.ALWAYS:
        yield Finding("warning", "always-true", f"its condition is true on every message: {event.condition}",
                      event.name)


def _unreasoned(event: Event) -> Iterator[Finding]:
    for name in unreasoned_operators(event.condition):
        yield Finding("warning", "unreasoned-operator", f"operator '{name}' has no interval semantics "
                      "(ros_sugar.core.operators.Semantics): sugar check takes each of its leaves as a free "
                      "boolean, so it may miss that the condition can never be (or is always) true", event.name)


def _lifecycle_target(action: Action) -> str | None:
    """The component a lifecycle action (the built-in, or a component's own un-overridden start/stop...) drives."""
    if action.name not in _LIFECYCLE:
        return None
    if action.kind is ActionKind.BUILTIN:
        return action.component
    if action.kind is ActionKind.COMPONENT and action.method is not None:
        owner = getattr(action.method, "__self__", None)
        if getattr(type(owner), action.name, None) is getattr(BaseComponent, action.name):
            return action.component
    return None


def _self_trigger(event: Event, actions: list[Action], outputs: dict[str, set[str]]) -> Iterator[Finding]:
    read = set(event.topics)
    for action in actions:
        if action.kind is ActionKind.BUILTIN and action.name == "publish_message":
            topic = action.kwargs.get("topic")
            name = topic.name if isinstance(topic, Topic) else None
            if name in read:
                yield Finding("warning", "self-trigger", f"action '{action.label}' publishes on '{name}', which the "
                              "event reads: a possible self-triggering loop", event.name)
        elif action.kind is ActionKind.COMPONENT and action.component is not None:
            for name in sorted(read & outputs.get(action.component, set())):
                yield Finding("warning", "self-trigger", f"action '{action.label}' runs in component "
                              f"'{action.component}', which declares '{name}' (read by the event) as an output: "
                              "a possible self-triggering loop", event.name)


def _opposites(pairs: list[tuple[Event, list[Action]]]) -> Iterator[Finding]:
    def directions(actions: list[Action]) -> dict[str, set[str]]:
        out: dict[str, set[str]] = {}
        for action in actions:
            target = _lifecycle_target(action)
            if target is not None:
                out.setdefault(target, set()).add(action.name)
        return out

    for (a, acts_a), (b, acts_b) in itertools.combinations(pairs, 2):
        da, db = directions(acts_a), directions(acts_b)
        for component in sorted(set(da) & set(db)):
            clash = ((da[component] & _UP and db[component] & _DOWN) or (da[component] & _DOWN and db[component] & _UP))
            if clash and (a.is_generic or b.is_generic or jointly_possible(a.condition, b.condition)
                          is not Verdict.NEVER):
                yield Finding("warning", "opposite-lifecycle",
                              f"it and event '{b.name}' can fire on the same data and send opposite lifecycle "
                              f"actions to component '{component}' ({'/'.join(sorted(da[component]))} vs "
                              f"{'/'.join(sorted(db[component]))})", a.name)


def _unpublished(pairs: list[tuple[Event, list[Action]]], outputs: dict[str, set[str]]) -> Iterator[Finding]:
    published = set().union(*outputs.values()) if outputs else set()
    readers: dict[str, list[str]] = {}
    for event, _ in pairs:
        for name in event.topics:
            if name not in published:
                readers.setdefault(name, []).append(event.name)
    if readers:
        listed = "; ".join(f"'{t}' (read by {', '.join(repr(e) for e in es)})" for t, es in sorted(readers.items()))
        yield Finding("warning", "no-publisher", f"no component declares these topics as an output: {listed}; "
                      "fine for sensors and topics other systems publish")


def _delays(event: Event) -> Iterator[Finding]:
    for option in ("hold_for", "keep_event_delay"):
        seconds = getattr(event, option)
        for topic in event.topics.values():
            if seconds > 0 and topic.data_timeout is not None and seconds > topic.data_timeout:
                effect = ("the hold completes only if a message arrives at least every "
                          f"{topic.data_timeout:g} s meanwhile" if option == "hold_for" else
                          "once the delay is over the data may be stale, and the event re-fires only on fresh data")
                yield Finding("warning", "hold-vs-timeout", f"{option} {seconds:g} s is longer than '{topic.name}' "
                              f"data_timeout {topic.data_timeout:g} s: {effect}", event.name)


def _ands(condition: Condition) -> Iterator[Condition]:
    if condition.logic is ConditionLogicOp.AND:
        yield condition
    for c in condition.conditions:
        yield from _ands(c)


def _rarely_knowable(event: Event) -> Iterator[Finding]:
    for node in _ands(event.condition):
        timed = sorted({t.name: t for t in node.topics().values() if t.data_timeout is not None}.values(),
                       key=lambda t: (t.data_timeout, t.name))
        if len(timed) >= 2 and timed[0].data_timeout is not None and timed[0].data_timeout < RARELY_KNOWABLE_TIMEOUT:
            listed = ", ".join(f"'{t.name}' ({_seconds(t.data_timeout)})" for t in timed)
            yield Finding("warning", "rarely-knowable", f"an AND over {listed} is known only while all are fresh at "
                          f"once: '{timed[0].name}' must publish at least every {_seconds(timed[0].data_timeout)}, "
                          "else the AND is unknown (it never fires)", event.name)
            return


def findings(recipe: Recipe) -> list[Finding]:
    """Every finding of the recipe (see the module doc), errors first."""
    pairs = recipe.events_actions
    outputs = {c.component_name: {t.name for t in c.outputs} for c in recipe.components}
    found = list(_refusals(recipe))
    for event, actions in pairs:
        if not event.is_generic:  # a polled event has a function, not a condition to reason about
            found += _truth(event)
            found += _unreasoned(event)
            found += _rarely_knowable(event)
        found += _self_trigger(event, actions, outputs)
        found += _delays(event)
    found += _opposites(pairs)
    found += _unpublished(pairs, outputs)
    return sorted(found, key=lambda f: f.level != "error")
