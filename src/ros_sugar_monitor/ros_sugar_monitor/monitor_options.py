"""`MonitorOptions`: everything a recipe sets of its Monitor, as one value checked once.

The Launcher takes it (``Launcher(monitor=MonitorOptions(...))``, or its keyword spellings), writes
it into the Monitor's params file (`to_params`), the ``monitor`` executable reads it back
(`from_params`), and the threaded run and the `Monitor` itself take it as it is. Each field is a
parameter of the ``monitor`` executable under its own name, a string holding JSON
(docs/parameters.md). Adding an option: a field here (with its validator), and its use in
`Monitor`; a field whose value is not plain JSON also gets an entry in `_CODECS`.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping
from typing import Any

import attrs
from rclpy.impl.logging_severity import LoggingSeverity

from ros_sugar import _json as J
from ros_sugar.core.config import Backoff
from ros_sugar.errors import InvalidConfig, SerializationError, SugarError
from ros_sugar.limits import MAX_SECONDS

from ._inline import INLINE_BUDGET
from .health import RestartPolicy
from .recording import CHUNK_SECONDS, check_chunk_seconds, record_path

__all__ = ["SEVERITIES", "MonitorOptions", "json_parameter", "log_level"]
_ABSENT = object()

SEVERITIES = {"debug": LoggingSeverity.DEBUG, "info": LoggingSeverity.INFO, "warn": LoggingSeverity.WARN,
              "error": LoggingSeverity.ERROR, "fatal": LoggingSeverity.FATAL}


def json_parameter(values: Mapping[str, Any], name: str, default: Any) -> Any:
    """Parameter `name` of `values` (name -> a string holding JSON) decoded; `default` if absent or empty."""
    text = values.get(name)
    if text is None or text == "":
        return default
    if not isinstance(text, str):
        raise SerializationError(f"parameter '{name}' must be a string holding JSON, got "
                                 f"{type(text).__name__} {text!r:.60}")
    return J.loads(text, name)


def log_level(value: Any, what: str = "log_level") -> str | None:
    """A ROS log level by name (any case), lower-cased; None stays None; InvalidConfig naming `what`."""
    if value is None:
        return None
    if not isinstance(value, str) or value.lower() not in SEVERITIES:
        raise InvalidConfig(f"{what} {value!r:.60} is not one of {', '.join(SEVERITIES)}")
    return value.lower()


def _policy(_self: Any, _attr: Any, value: Any) -> None:
    if value is not None and not isinstance(value, RestartPolicy):
        raise InvalidConfig(f"health_policy must be a RestartPolicy, got {value!r:.80}")


def _seconds(value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value)
                                                                              and 0 < value <= MAX_SECONDS):
        raise InvalidConfig(f"action_timeout must be seconds > 0, got {value!r:.60}")
    return float(value)


def _budget(value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value >= 0):
        raise InvalidConfig(f"inline_budget must be seconds >= 0, got {value!r:.60}")
    return float(value)


def _record(value: Any) -> str | None:
    return None if value is None else str(record_path(value, ""))


def _chunk_seconds(value: Any) -> float:
    return check_chunk_seconds(value, "")


def _hosts(value: Any) -> tuple[tuple[str, str], ...]:
    """Component -> host, for the components of another host (the Launcher's add_pkg(host=...))."""
    try:
        pairs = list(value.items() if isinstance(value, Mapping) else value)
        if all(isinstance(k, str) and isinstance(v, str) for k, v in pairs):
            return tuple(sorted(pairs))
    except (TypeError, ValueError):
        pass
    raise InvalidConfig(f"hosts must map component names to host names, got {value!r:.60}")


@attrs.frozen(kw_only=True)
class MonitorOptions:
    """``MonitorOptions(health_policy=None, action_timeout=5.0, record=None, record_chunk_seconds=1.0,
    log_level=None, hosts=(), inline_budget=0.001)``.

    `health_policy`: the `RestartPolicy` for silent or failed components (None: its default).
    `action_timeout`: seconds each action has. `record`: the path of an MCAP file to write the events'
    topics and ``/sugar/events`` to (`ros_sugar_monitor.recording`; checked writable here);
    `record_chunk_seconds`: each chunk of it is on disk at most that long after its first message.
    `log_level`: the Monitor's ROS log level (``"warn"``: no line per firing at all).
    `hosts`: component -> host for the components of another host (set by the Launcher from
    ``add_pkg(host=...)``): a silence of theirs is ``UNREACHABLE``, not a reason to restart them
    (docs/multihost.md). `inline_budget`: an action seen to return within it (3 times in a row, without
    waiting) runs on the Monitor's executor thread instead of a worker's; one over it goes back to the
    workers (`ros_sugar_monitor._inline`; 0: never inline).
    """

    health_policy: RestartPolicy | None = attrs.field(default=None, validator=_policy)
    action_timeout: float = attrs.field(default=5.0, converter=_seconds)
    record: str | None = attrs.field(default=None, converter=_record)
    record_chunk_seconds: float = attrs.field(default=CHUNK_SECONDS, converter=_chunk_seconds)
    log_level: str | None = attrs.field(default=None, converter=log_level)
    hosts: tuple[tuple[str, str], ...] = attrs.field(default=(), converter=_hosts)
    inline_budget: float = attrs.field(default=INLINE_BUDGET, converter=_budget)

    def __attrs_post_init__(self) -> None:
        if self.inline_budget == INLINE_BUDGET and self.inline_budget >= self.action_timeout / 2:
            object.__setattr__(self, "inline_budget", self.action_timeout / 2)  # the default fits any timeout
        if self.inline_budget >= self.action_timeout:
            raise InvalidConfig(f"inline_budget must be below action_timeout ({self.action_timeout:g} s), "
                                f"got {self.inline_budget:g}")

    @classmethod
    def checked(cls, where: str, error: type[SugarError] = InvalidConfig, **values: Any) -> MonitorOptions:
        """``MonitorOptions(**values)``, its refusal an `error` prefixed by `where` (``"Launcher"``...)."""
        try:
            return cls(**values)
        except InvalidConfig as exc:
            raise error(f"{where}: {exc}") from exc

    def to_params(self) -> dict[str, str]:
        """The ``monitor`` executable's parameters for the options that are not their default (JSON strings)."""
        out: dict[str, str] = {}
        for field in attrs.fields(MonitorOptions):
            value = getattr(self, field.name)
            if value != field.default:
                dump = _CODECS[field.name][0] if field.name in _CODECS else (lambda v: v)
                out[field.name] = json.dumps(dump(value), allow_nan=False)
        return out

    @classmethod
    def from_params(cls, values: Mapping[str, Any]) -> MonitorOptions:
        """The options of the ``monitor`` parameters `values` (name -> JSON string; absent or empty: the
        default); SerializationError naming the parameter."""
        fields: dict[str, Any] = {}
        for name in PARAMETERS:
            data = json_parameter(values, name, _ABSENT)
            if data is not _ABSENT:
                fields[name] = _CODECS[name][1](data) if name in _CODECS else data
        try:
            return cls(**fields)
        except InvalidConfig as exc:
            raise SerializationError(f"monitor parameters: {exc}") from exc


_POLICY_FIELDS = tuple(a.name for a in attrs.fields(RestartPolicy))
_BACKOFF_FIELDS = tuple(a.name for a in attrs.fields(Backoff))


def _load_policy(data: Any) -> RestartPolicy:
    fields = dict(J.record(data, "health_policy", _POLICY_FIELDS))
    try:
        if "backoff" in fields:
            fields["backoff"] = Backoff(**J.record(fields["backoff"], "health_policy.backoff", _BACKOFF_FIELDS))
        return RestartPolicy(**fields)
    except InvalidConfig as exc:
        raise SerializationError(f"health_policy: {exc}") from exc


# a field whose value is not plain JSON: (to JSON data, from JSON data)
_CODECS: dict[str, tuple[Callable[[Any], Any], Callable[[Any], Any]]] = {
    "health_policy": (attrs.asdict, _load_policy),
    "hosts": (dict, lambda data: _hosts(J.mapping(data, "hosts"))),
}
PARAMETERS = tuple(f.name for f in attrs.fields(MonitorOptions))
