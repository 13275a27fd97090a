"""The `monitor` executable's parameters (docs/parameters.md) -> `Monitor` arguments. Pure: no rclpy.

Every parameter is a string holding JSON; an absent or empty one takes its default. Any
problem is a `SugarError` naming the parameter and the offending field, so that the
executable ends with one clear line.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import attrs

from ros_sugar import _json as J
from ros_sugar.core import Action, Backoff, Event
from ros_sugar.core.action import allowlist
from ros_sugar.errors import InvalidConfig, SerializationError, SugarError

from .health import RestartPolicy

PARAMETERS = ("events", "actions", "allowed_functions", "components", "health_policy", "record",
              "record_chunk_seconds")
_POLICY_FIELDS = tuple(a.name for a in attrs.fields(RestartPolicy))
_BACKOFF_FIELDS = tuple(a.name for a in attrs.fields(Backoff))


def _json(values: Mapping[str, Any], name: str, default: Any) -> Any:
    text = values.get(name)
    if text is None or text == "":
        return default
    if not isinstance(text, str):
        raise SerializationError(f"parameter '{name}' must be a string holding JSON, got "
                                 f"{type(text).__name__} {text!r:.60}")
    return J.loads(text, name)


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


def _policy(data: Any) -> RestartPolicy | None:
    if data is None:
        return None
    fields = dict(J.record(data, "health_policy", _POLICY_FIELDS))
    try:
        if "backoff" in fields:
            fields["backoff"] = Backoff(**J.record(fields["backoff"], "health_policy.backoff", _BACKOFF_FIELDS))
        return RestartPolicy(**fields)
    except InvalidConfig as exc:
        raise SerializationError(f"health_policy: {exc}") from exc


def _record(data: Any) -> str | None:
    if data is not None and not isinstance(data, str):
        raise SerializationError(f"record: expected a JSON string (the path of an .mcap file), "
                                 f"got {type(data).__name__}")
    return data


def _chunk_seconds(data: Any) -> float:
    from .recording import CHUNK_SECONDS, check_chunk_seconds

    try:
        return check_chunk_seconds(CHUNK_SECONDS if data is None else data, "parameter")
    except InvalidConfig as exc:
        raise SerializationError(str(exc).removeprefix("parameter: ")) from exc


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
        "health_policy": _policy(_json(values, "health_policy", None)),
        "record": _record(_json(values, "record", None)),
        "record_chunk_seconds": _chunk_seconds(_json(values, "record_chunk_seconds", None)),
    }
