"""ROS messages to and from JSON-friendly dicts, checked against the message definition."""

from __future__ import annotations

import array
from typing import Any

from .. import _json as J
from .._shown import shown
from ..errors import InvalidFieldValue, SerializationError, SugarError, UnknownMessageType
from .fields import FieldType, Kind, child, field_names, message_field_type
from .msg_types import import_msg_type, is_message_class, type_name
from .values import scalar_value


def message_to_dict(msg: Any) -> dict[str, Any]:
    """``{"field": value, ...}`` with nested messages as dicts, arrays as lists and bytes as ints."""
    return {name: _to_plain(getattr(msg, name)) for name in field_names(type(msg))}


def _to_plain(value: Any) -> Any:
    if is_message_class(type(value)):
        return message_to_dict(value)
    if isinstance(value, (array.array, list, tuple)):
        return [_to_plain(v) for v in value]
    if hasattr(value, "tolist"):  # numpy arrays and scalars
        return value.tolist()
    if isinstance(value, bytes):  # an octet is bytes of length 1; octet[] may come as one bytes object
        return value[0] if len(value) == 1 else list(value)
    return value


def to_json_value(value: Any) -> Any:
    """A value made JSON-friendly: messages become ``{"$msg": type, "fields": {...}}``."""
    if is_message_class(type(value)):
        return {"$msg": type_name(type(value)), "fields": message_to_dict(value)}
    return _to_plain(value)


def dict_to_message(msg_class: type, data: Any, where: str) -> Any:
    """An instance of `msg_class` from a dict of its fields, each value checked against its field's type.

    rosidl's own setter checks run only with ``ROS_PYTHON_CHECK_FIELDS=1``; these always do,
    and an unknown field or a value the field cannot hold is a SerializationError naming it.
    """
    if not isinstance(data, dict):
        raise SerializationError(f"{where}: expected an object of {type_name(msg_class)} fields, got {shown(data)}")
    parent = message_field_type(msg_class)
    kwargs: dict[str, Any] = {}
    for name, value in data.items():
        try:
            field = child(parent, name, where)
        except SugarError as exc:
            raise SerializationError(str(exc)) from exc
        kwargs[name] = _field_value(field, value, f"{where}.{name}")
    return msg_class(**kwargs)


def _field_value(field: FieldType, value: Any, where: str) -> Any:
    if field.kind is Kind.MESSAGE:
        assert field.msg_class is not None
        return dict_to_message(field.msg_class, value, where)
    if field.kind is Kind.SEQUENCE:
        assert field.element is not None
        if not isinstance(value, (list, tuple)):
            raise SerializationError(f"{where}: {field.ros_name} takes a list, got {_show(value)}")
        if field.size is not None and len(value) != field.size:
            raise SerializationError(f"{where}: {field.ros_name} takes exactly {field.size} values, got {len(value)}")
        if field.max_size is not None and len(value) > field.max_size:
            raise SerializationError(f"{where}: {field.ros_name} takes at most {field.max_size} values, "
                                     f"got {len(value)}")
        return [_field_value(field.element, v, f"{where}[{i}]") for i, v in enumerate(value)]
    try:
        return scalar_value(field, value)
    except InvalidFieldValue as exc:
        raise SerializationError(f"{where}: field is {field.ros_name}; {exc}") from exc


def _show(value: Any) -> str:
    return f"{shown(value)}"[:60] + f" ({type(value).__name__})"


def from_json_value(value: Any, where: str) -> Any:
    """Inverse of `to_json_value`."""
    if isinstance(value, dict) and "$msg" in value:
        value = J.record(value, where, ("$msg", "fields"))
        try:
            cls = import_msg_type(value["$msg"])
        except UnknownMessageType as exc:
            raise SerializationError(f"{where}.$msg: {exc}") from exc
        return dict_to_message(cls, J.mapping(value.get("fields", {}), f"{where}.fields"), f"{where}.fields")
    return value
