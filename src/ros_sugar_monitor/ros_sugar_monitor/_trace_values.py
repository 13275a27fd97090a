"""The values a firing read, as the JSON of its `EventTrace` (`values_json`), bounded."""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

from ros_sugar.io.msg_json import to_json_value
from ros_sugar.io.msg_types import is_message_class, type_name

__all__ = ["TRACE_MESSAGE_BYTES", "json_text", "values_json"]

TRACE_MESSAGE_BYTES = 2048  # a whole message read (OnAny) goes into a trace up to this serialized size


def _trace_value(value: Any) -> Any:
    """`value` for a trace or a log line: JSON-friendly; a whole message only when it is small (its
    serialized size, a C-level copy, decides), else its type and size."""
    if is_message_class(type(value)):
        from rclpy.serialization import serialize_message

        size = len(serialize_message(value))
        if size > TRACE_MESSAGE_BYTES:
            return {"$msg": type_name(type(value)), "bytes": size}
    return to_json_value(value)


def json_text(value: Any) -> str:
    try:
        return json.dumps(_trace_value(value), allow_nan=False)
    except (TypeError, ValueError):
        return repr(value)


def values_json(values: Mapping[str, Any]) -> str:
    try:
        return json.dumps({k: _trace_value(v) for k, v in values.items()})
    except (TypeError, ValueError):
        return json.dumps({k: repr(v) for k, v in values.items()})
