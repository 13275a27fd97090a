"""Import interface types safely by name, ``pkg/msg/Type`` or ``pkg/srv/Type``.

(`ros_sugar.io.supported_types.resolve_msg_type` takes every spelling of a message type: a ROS class,
a supported-type wrapper, a wrapper's name or ``pkg/msg/Type``.)

A name is looked up in the ament index first (resource ``rosidl_interfaces``, which every
interface package registers with the list of its types); only a registered package that
registers that very type is imported, and only its ``<pkg>.msg`` / ``<pkg>.srv`` module. The
class found must be a generated class defined there. So resolving a name never runs the
import-time code of an arbitrary package.
"""

from __future__ import annotations

import functools
import importlib
import re
from typing import Any, Literal

from ament_index_python.resources import get_resource

from .._shown import shown
from ..errors import UnknownInterfaceType, UnknownMessageType, UnknownServiceType

Kind = Literal["msg", "srv"]
_TYPE_NAME = re.compile(r"([a-z][a-z0-9_]*)/(msg|srv)/([A-Z][A-Za-z0-9]*)")  # fullmatch: `$` takes "X\n"
_ERRORS: dict[str, type[UnknownInterfaceType]] = {"msg": UnknownMessageType, "srv": UnknownServiceType}
_WHAT = {"msg": "message", "srv": "service"}


def is_message_class(obj: Any) -> bool:
    """True for a rosidl-generated message class (not an instance)."""
    return isinstance(obj, type) and hasattr(obj, "get_fields_and_field_types") and hasattr(obj, "SLOT_TYPES")


def is_service_class(obj: Any) -> bool:
    """True for a rosidl-generated service class (with message classes Request and Response)."""
    return (isinstance(obj, type) and is_message_class(getattr(obj, "Request", None))
            and is_message_class(getattr(obj, "Response", None)))


def type_name(msg_class: type) -> str:
    """``pkg/msg/Type`` of a generated message class."""
    package = msg_class.__module__.split(".", 1)[0]
    return f"{package}/msg/{msg_class.__name__}"


@functools.lru_cache(maxsize=256)
def registered_interfaces(package: str) -> frozenset[str] | None:
    """``{"msg/Float32", "srv/Trigger", ...}`` that `package` registers in the ament index, or None."""
    try:
        content, _path = get_resource("rosidl_interfaces", package)
    except LookupError:
        return None
    return frozenset(line.rsplit(".", 1)[0] for line in content.splitlines() if line.endswith(".idl"))


def import_interface(name: Any, kind: Kind) -> type:
    """The generated class named ``pkg/<kind>/Type``, resolved through the ament index before any import."""
    error, what = _ERRORS[kind], _WHAT[kind]
    if not isinstance(name, str):
        raise error(f"{what} type name must be a string 'pkg/{kind}/Type', got {shown(name)}")
    match = _TYPE_NAME.fullmatch(name)
    if match is None or match.group(2) != kind:
        raise error(f"{what} type {shown(name)} is not of the form 'pkg/{kind}/Type'")
    package, _kind, cls_name = match.groups()
    registered = registered_interfaces(package)
    if registered is None:
        raise error(f"{what} type {shown(name)}: no {what} package '{package}' "
                    "(not registered as a ROS interface package in the ament index)")
    if f"{kind}/{cls_name}" not in registered:
        raise error(f"{what} type {shown(name)}: '{package}' has no {what} '{cls_name}'")
    module_name = f"{package}.{kind}"
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise error(f"{what} type {shown(name)}: interface package '{package}' is registered but "
                    f"'{module_name}' cannot be imported ({exc})") from exc
    cls = getattr(module, cls_name, None)
    generated = is_message_class(cls) if kind == "msg" else is_service_class(cls)
    if not generated or not getattr(cls, "__module__", "").startswith(f"{module_name}."):
        raise error(f"{what} type {shown(name)}: '{module_name}.{cls_name}' is not a generated {what} class "
                    f"of '{module_name}'")
    assert isinstance(cls, type)
    return cls


def import_msg_type(name: Any) -> type:
    """The message class named ``pkg/msg/Type``."""
    return import_interface(name, "msg")


def import_srv_type(name: Any) -> type:
    """The service class named ``pkg/srv/Type``."""
    return import_interface(name, "srv")
