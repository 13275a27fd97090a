"""Resolve message types safely: a ROS class, a supported-type wrapper, or ``pkg/msg/Type``.

Names are resolved by importing ``<pkg>.msg`` only (never an arbitrary module) and checking
that the attribute found is a generated ROS message class.
"""

from __future__ import annotations

import importlib
import re
from typing import Any

from ..errors import UnknownMessageType

_TYPE_NAME = re.compile(r"^([a-z][a-z0-9_]*)/msg/([A-Z][A-Za-z0-9]*)$")


def is_message_class(obj: Any) -> bool:
    """True for a rosidl-generated message class (not an instance)."""
    return isinstance(obj, type) and hasattr(obj, "get_fields_and_field_types") and hasattr(obj, "SLOT_TYPES")


def type_name(msg_class: type) -> str:
    """``pkg/msg/Type`` of a generated message class."""
    package = msg_class.__module__.split(".", 1)[0]
    return f"{package}/msg/{msg_class.__name__}"


def import_msg_type(name: str) -> type:
    """The message class named ``pkg/msg/Type``; imports nothing but the module ``pkg.msg``."""
    if not isinstance(name, str):
        raise UnknownMessageType(f"message type name must be a string 'pkg/msg/Type', got {name!r}")
    match = _TYPE_NAME.match(name)
    if match is None:
        raise UnknownMessageType(f"message type {name!r} is not of the form 'pkg/msg/Type'")
    package, cls_name = match.groups()
    try:
        module = importlib.import_module(f"{package}.msg")
    except ImportError as exc:
        raise UnknownMessageType(f"message type {name!r}: no message package '{package}' ({exc})") from None
    cls = getattr(module, cls_name, None)
    if not is_message_class(cls) or not cls.__module__.startswith(f"{package}.msg."):
        raise UnknownMessageType(f"message type {name!r}: '{package}.msg' has no message '{cls_name}'")
    assert isinstance(cls, type)
    return cls


def resolve_msg_type(msg_type: Any) -> type:
    """A message class from a class, a `SupportedType` wrapper or a ``pkg/msg/Type`` string."""
    if is_message_class(msg_type):
        assert isinstance(msg_type, type)
        return msg_type
    ros_type = getattr(msg_type, "ros_type", None)
    if isinstance(msg_type, type) and callable(ros_type):
        resolved = ros_type()
        if is_message_class(resolved):
            return resolved  # type: ignore[no-any-return]
    if isinstance(msg_type, str):
        return import_msg_type(msg_type)
    raise UnknownMessageType(
        f"unknown message type {msg_type!r}: expected a ROS message class, a ros_sugar.io.supported_types "
        "wrapper or a 'pkg/msg/Type' string"
    )
