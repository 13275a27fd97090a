"""ROS messages to and from JSON-friendly dicts, checked against the message definition."""

from __future__ import annotations

import array
from typing import Any

from ..errors import SerializationError
from .fields import Kind, child, field_names, message_field_type
from .msg_types import import_msg_type, is_message_class, type_name


def message_to_dict(msg: Any) -> dict[str, Any]:
    """``{"field": value, ...}`` with nested messages as dicts and arrays as lists."""
    return {name: _to_plain(getattr(msg, name)) for name in field_names(type(msg))}


def _to_plain(value: Any) -> Any:
    if is_message_class(type(value)):
        return message_to_dict(value)
    if isinstance(value, (array.array, list, tuple)):
        return [_to_plain(v) for v in value]
    if hasattr(value, "tolist"):  # numpy arrays and scalars
        return value.tolist()
    if isinstance(value, bytes):
        return list(value)
    return value


def to_json_value(value: Any) -> Any:
    """A value made JSON-friendly: messages become ``{"$msg": type, "fields": {...}}``."""
    if is_message_class(type(value)):
        return {"$msg": type_name(type(value)), "fields": message_to_dict(value)}
    return _to_plain(value)


def dict_to_message(msg_class: type, data: Any, where: str) -> Any:
    """An instance of `msg_class` from a dict; an unknown field or a wrong type names the field."""
    if not isinstance(data, dict):
        raise SerializationError(f"{where}: expected an object of {type_name(msg_class)} fields, got {data!r}")
    parent = message_field_type(msg_class)
    kwargs: dict[str, Any] = {}
    for name, value in data.items():
        try:
            field = child(parent, name, where)
        except AttributeError as exc:
            raise SerializationError(str(exc)) from None
        if field.kind is Kind.MESSAGE:
            assert field.msg_class is not None
            value = dict_to_message(field.msg_class, value, f"{where}.{name}")
        elif field.kind is Kind.SEQUENCE and field.element is not None and field.element.kind is Kind.MESSAGE:
            if not isinstance(value, list):
                raise SerializationError(f"{where}.{name}: expected a list, got {value!r}")
            assert field.element.msg_class is not None
            value = [dict_to_message(field.element.msg_class, v, f"{where}.{name}[{i}]") for i, v in enumerate(value)]
        kwargs[name] = value
    try:
        return msg_class(**kwargs)
    except (AssertionError, TypeError, ValueError) as exc:
        raise SerializationError(f"{where}: not a valid {type_name(msg_class)} ({exc})") from None


def from_json_value(value: Any, where: str) -> Any:
    """Inverse of `to_json_value`."""
    if isinstance(value, dict) and "$msg" in value:
        try:
            cls = import_msg_type(value["$msg"])
        except ValueError as exc:
            raise SerializationError(f"{where}: {exc}") from None
        return dict_to_message(cls, value.get("fields", {}), where)
    return value
