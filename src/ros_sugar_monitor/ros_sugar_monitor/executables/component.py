"""`component` executable: one Sugar component in its own process.

``component --ros-args -r __node:=<name> [-p component_class:=<module>:<Class>]
[-p config:='<json>']``: a `BaseComponent` (or the named subclass, imported from start-up
configuration, which is trusted like a launch file) named `<name>`, with its status heartbeat,
``execute_method`` service and lifecycle services, driven by any lifecycle manager. The
parameters are read once at start-up and are read-only.
"""

from __future__ import annotations

import importlib

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.context import Context
from rclpy.node import Node

from ros_sugar import _json
from ros_sugar.core.base_component import BaseComponent
from ros_sugar.core.config import BaseComponentConfig
from ros_sugar.errors import InvalidConfig, SerializationError

from .._spin import spin_node

_CLASS_PARAM = "component_class"
_CONFIG_PARAM = "config"


def component_class(ref: str) -> type[BaseComponent]:
    """The BaseComponent subclass named ``module:Class`` (start-up configuration only)."""
    module_name, sep, class_name = ref.partition(":")
    if not sep or not module_name or not class_name:
        raise InvalidConfig(f"{_CLASS_PARAM} {ref!r} is not of the form 'module:Class'")
    try:
        cls = getattr(importlib.import_module(module_name), class_name)
    except (ImportError, AttributeError) as exc:
        raise InvalidConfig(f"{_CLASS_PARAM} {ref!r} cannot be imported: {exc}") from exc
    if not (isinstance(cls, type) and issubclass(cls, BaseComponent)):
        raise InvalidConfig(f"{_CLASS_PARAM} {ref!r} is not a BaseComponent subclass")
    return cls


def _make_component(context: Context) -> Node:
    # a throwaway node reads the start-up parameters (the component's own node needs its name first)
    reader = Node("component", context=context, allow_undeclared_parameters=True, start_parameter_services=False,
                  enable_rosout=False, automatically_declare_parameters_from_overrides=True)
    try:
        params = {name: reader.get_parameter(name).value for name in (_CLASS_PARAM, _CONFIG_PARAM)
                  if reader.has_parameter(name)}
        name = reader.get_name()
    finally:
        reader.destroy_node()
    cls = component_class(params.get(_CLASS_PARAM) or "ros_sugar.core.base_component:BaseComponent")
    config_json = params.get(_CONFIG_PARAM) or "{}"
    try:
        config = BaseComponentConfig.from_dict(_json.loads(config_json, _CONFIG_PARAM))
    except SerializationError as exc:
        raise InvalidConfig(str(exc)) from exc
    component = cls(name, config=config)
    component.init_node(context=context)
    for param in (_CLASS_PARAM, _CONFIG_PARAM):
        component.declare_parameter(param, params.get(param, ""), ParameterDescriptor(read_only=True))
    return component


def main() -> int:
    return spin_node(_make_component)


if __name__ == "__main__":
    raise SystemExit(main())
