"""The `monitor` executable's parameters (docs/parameters.md) -> `Monitor` arguments. Pure: no rclpy.

Every parameter is a string holding JSON; an absent or empty one takes its default. Any
problem is a `SugarError` naming the parameter and the offending field, so that the
executable ends with one clear line.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ros_sugar import _json as J
from ros_sugar.core import Action, Event
from ros_sugar.core.action import allowlist
from ros_sugar.errors import SerializationError, SugarError

from .monitor_options import PARAMETERS as OPTIONS
from .monitor_options import MonitorOptions
from .monitor_options import json_parameter as _json

PARAMETERS = ("events", "actions", "allowed_functions", "components", *OPTIONS)


def _events(data: Any, allowed: frozenset[str]) -> list[Event]:
    if not isinstance(data, list):
        raise SerializationError(f"events: expected a JSON list of events, got {type(data).__name__}")
    return [Event.from_dict(item, f"events[{i}]", allowed_functions=allowed) for i, item in enumerate(data)]


def _actions(data: Any, events: list[Event], allowed: frozenset[str]) -> dict[str, list[Action]]:
    data = J.mapping(data, "actions")
    ids = {e.id for e in events}
    out: dict[str, list[Action]] = {}
    for event_id, items in data.items():
        if event_id not in ids:
            raise SerializationError(f"actions: {event_id!r:.60} is not the id of an event in 'events'; "
                                     f"their ids: {', '.join(sorted(ids)) or 'none'}")
        if not isinstance(items, list):
            raise SerializationError(f"actions.{event_id}: expected a JSON list of actions, got {type(items).__name__}")
        out[event_id] = [Action.from_dict(a, allowed_functions=allowed, where=f"actions.{event_id}[{j}]")
                         for j, a in enumerate(items)]
    return out


def _components(data: Any) -> dict[str, float]:
    data = J.mapping(data, "components")
    out: dict[str, float] = {}
    for name, spec in data.items():
        where = f"components.{name}"
        spec = J.record(spec, where, ("heartbeat_timeout",))
        out[name] = J.field(spec, "heartbeat_timeout", (int, float), where)
    return out


def monitor_arguments(values: Mapping[str, Any]) -> dict[str, Any]:
    """Keyword arguments of `Monitor` from the parameter values (name -> string), checked."""
    try:
        allowed = allowlist(_json(values, "allowed_functions", []))
    except SerializationError:
        raise
    except SugarError as exc:
        raise SerializationError(f"allowed_functions: {exc}") from exc
    events = _events(_json(values, "events", []), allowed)
    by_id = _actions(_json(values, "actions", {}), events, allowed)
    return {
        "events_actions": {e: by_id.get(e.id, []) for e in events},
        "components": _components(_json(values, "components", {})),
        "allowed_functions": tuple(sorted(allowed)),
        "options": MonitorOptions.from_params(values),
    }
