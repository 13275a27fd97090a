"""`component` executable: one Sugar component in its own process.

``component --ros-args -r __node:=<name> [--params-file f.yaml | -p component_class:=<module>:<Class>
-p config:='<json>' ...]``: a `BaseComponent` (or the named subclass, imported from start-up
configuration, which is trusted like a launch file) named `<name>`, with its inputs, outputs,
fallbacks, status heartbeat, ``execute_method`` service and lifecycle services, driven by any
lifecycle manager. The parameters (docs/parameters.md) are read once at start-up and are read-only.
"""

from __future__ import annotations

import importlib
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.context import Context
from rclpy.node import Node

from ros_sugar import _json
from ros_sugar.core.base_component import BaseComponent
from ros_sugar.core.config import BaseComponentConfig
from ros_sugar.core.fallbacks import ComponentFallbacks
from ros_sugar.errors import InvalidConfig, SerializationError
from ros_sugar.io import Topic

from .._parameter_reader import misspelled_parameters, parameter_reader
from .._spin import spin_node
from ._command_line import run

_CLASS_PARAM = "component_class"
_JSON_PARAMS = ("config", "inputs", "outputs", "fallbacks", "allowed_functions")
_DEFAULT_CLASS = "ros_sugar.core.base_component:BaseComponent"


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


def _startup_parameters(context: Context) -> tuple[str, dict[str, str]]:
    """The node name and the start-up parameters given on the command line or in a params file.

    A throwaway node reads them: the component's own node can only be made once its class is known.
    """
    reader = parameter_reader(context, "component")
    try:
        params = {}
        for line in misspelled_parameters(reader.get_parameters_by_prefix(""), (_CLASS_PARAM, *_JSON_PARAMS)):
            reader.get_logger().warning(line)
        for name in (_CLASS_PARAM, *_JSON_PARAMS):
            if reader.has_parameter(name):
                value = reader.get_parameter(name).value
                if not isinstance(value, str):
                    raise InvalidConfig(f"parameter '{name}' must be a string (JSON for all but {_CLASS_PARAM}), "
                                        f"got {value!r}"[:200])
                params[name] = value
        return reader.get_name(), params
    finally:
        reader.destroy_node()


def _json_parameter(params: dict[str, str], name: str, default: Any) -> Any:
    text = params.get(name, "")
    if not text.strip():
        return default
    try:
        return _json.loads(text, name)
    except SerializationError as exc:
        raise InvalidConfig(str(exc)) from exc


def _topics(params: dict[str, str], name: str) -> list[Topic]:
    data = _json_parameter(params, name, [])
    if not isinstance(data, list):
        raise InvalidConfig(f"{name}: expected a JSON list of topics, got {type(data).__name__}")
    try:
        return [Topic.from_dict(t, f"{name}[{i}]") for i, t in enumerate(data)]
    except SerializationError as exc:
        raise InvalidConfig(str(exc)) from exc


def build_component(name: str, params: dict[str, str]) -> BaseComponent:
    """The component the parameters describe (docs/parameters.md), not yet a node."""
    cls = component_class(params.get(_CLASS_PARAM) or _DEFAULT_CLASS)
    try:
        config = BaseComponentConfig.from_dict(_json_parameter(params, "config", {}))
        allowed = _json_parameter(params, "allowed_functions", [])
        fallbacks = _json_parameter(params, "fallbacks", None)
        component = cls(name, config=config, inputs=_topics(params, "inputs"), outputs=_topics(params, "outputs"))
        if fallbacks is not None:
            component.fallbacks = ComponentFallbacks.from_dict(fallbacks, allowed_functions=allowed)
    except SerializationError as exc:
        raise InvalidConfig(str(exc)) from exc
    return component


def _make_component(context: Context) -> Node:
    name, params = _startup_parameters(context)
    component = build_component(name, params)
    component.init_node(context=context)
    for param in (_CLASS_PARAM, *_JSON_PARAMS):
        component.declare_parameter(param, params.get(param, ""), ParameterDescriptor(read_only=True))
    return component


def main() -> int:
    return run(lambda argv: spin_node(_make_component, argv), __doc__ or "", _JSON_PARAMS)


if __name__ == "__main__":
    raise SystemExit(main())
