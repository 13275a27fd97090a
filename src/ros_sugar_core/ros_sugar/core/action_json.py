"""JSON form of actions (schema ``ros_sugar/action``, version 1). See docs/json-schema.md.

An action travels as a reference, never as code: a component and a method name, a built-in's
name (rebuilt through its own validating constructor, found in the registry
`ros_sugar.core.builtin_registry` that `ros_sugar.actions` fills), or a ``module:function``
that loads only if it is in the allowlist the Launcher wrote at start-up. Arguments are JSON
values, or one of the reference forms ``{"$field": ...}``, ``{"$topic": ...}``,
``{"$component": ...}``, ``{"$msg": ..., "fields": ...}``.
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from .. import _json as J
from .._shown import shown
from ..errors import InvalidAction, SerializationError, SugarError
from ..io.msg_json import from_json_value, to_json_value
from ..io.msg_types import import_msg_type, is_message_class, type_name
from ..io.topic import Topic
from ..limits import MAX_DEPTH
from . import builtin_registry
from .action_ref import ActionKind, allowlist, function_ref, is_component
from .condition_builder import MsgConditionBuilder
from .msg_conversion import ConvertedField, built

if TYPE_CHECKING:
    from .action import Action

SCHEMA = "ros_sugar/action"
VERSION = 1
_KEYS = {
    ActionKind.COMPONENT: (*J.HEADER, "kind", "component", "method", "args", "kwargs"),
    ActionKind.BUILTIN: (*J.HEADER, "kind", "name", "args", "kwargs"),
    ActionKind.FUNCTION: (*J.HEADER, "kind", "function", "args", "kwargs"),
}


# --- writing ----------------------------------------------------------------------------------------
def to_dict(action: Action) -> dict[str, Any]:
    where = f"action '{action.label}'"
    data: dict[str, Any] = {"schema": SCHEMA, "version": VERSION, "kind": action.kind.value}
    if action.kind is ActionKind.COMPONENT:
        data.update(component=action.component, method=action.name)
    elif action.kind is ActionKind.BUILTIN:
        data["name"] = action.name
    else:
        assert action.method is not None
        problem = None if action.imported_by_name else function_ref(action.method)[1]
        if problem is not None:
            raise InvalidAction(f"{where} cannot cross a process boundary: {problem}; "
                                "use a module-level function (referenced as module:function)")
        data["function"] = action.name  # the name it was imported under, if it was: it imports again
    data["args"] = [_encode(a, f"{where} args[{i}]") for i, a in enumerate(action.args)]
    data["kwargs"] = {k: _encode(v, f"{where} kwargs[{shown(k)}]") for k, v in action.kwargs.items()}
    return data


def _encode(value: Any, where: str) -> Any:
    if isinstance(value, ConvertedField):  # built into another message type when read
        return {"$field": {"topic": value.topic.to_dict(), "path": list(value.path), "as": type_name(value.target)}}
    if isinstance(value, MsgConditionBuilder):
        return {"$field": {"topic": value.topic.to_dict(), "path": list(value.path)}}
    if isinstance(value, Topic):
        return {"$topic": value.to_dict()}
    if is_component(value):
        return {"$component": value.component_name}
    if is_message_class(type(value)):
        return to_json_value(value)
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, (list, tuple)):
        return [_encode(v, f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, dict) and all(isinstance(k, str) and not k.startswith("$") for k in value):
        return {k: _encode(v, f"{where}[{shown(k)}]") for k, v in value.items()}
    raise InvalidAction(f"{where}: {shown(value)} ({type(value).__name__}) cannot be written as JSON "
                        "(dict keys must be strings not starting with '$')")


# --- reading ----------------------------------------------------------------------------------------
def from_dict(action_class: type[Action], data: Any, *, allowed_functions: Any = (), where: str = "action") -> Action:
    """An `action_class` (`Action`, passed in: it is the module above) from its JSON object; every field is
    checked and named on error."""
    allowed = allowlist(allowed_functions)
    data = J.mapping(data, where)
    name = J.field(data, "kind", str, where)
    if name not in _KEYS:
        raise SerializationError(f"{where}.kind: unknown kind {shown(name)}; expected component, function or builtin")
    kind = ActionKind(name)
    data = J.record(data, where, _KEYS[kind])
    J.schema(data, SCHEMA, VERSION, where)
    args = tuple(_decode(a, f"{where}.args[{i}]", 0) for i, a in enumerate(J.field(data, "args", list, where, [])))
    raw_kwargs = J.mapping(J.field(data, "kwargs", dict, where, {}), f"{where}.kwargs")
    kwargs = {k: _decode(v, f"{where}.kwargs.{k}", 0) for k, v in raw_kwargs.items()}
    try:
        if kind is ActionKind.COMPONENT:
            return action_class.component_method(J.field(data, "component", str, where),
                                           J.field(data, "method", str, where), args, kwargs)
        if kind is ActionKind.BUILTIN:
            return _builtin(J.field(data, "name", str, where), args, kwargs, where)
        ref = J.field(data, "function", str, where)
        if ref not in allowed:
            raise SerializationError(f"{where}.function: {shown(ref)} is not in the allowlist of functions "
                                     "written at start-up")
        return action_class.imported(ref, _import_function(ref, f"{where}.function"), args, kwargs)
    except SerializationError:
        raise
    except SugarError as exc:
        raise SerializationError(f"{where}: {exc}") from exc


def _builtin(name: str, args: tuple[Any, ...], kwargs: dict[str, Any], where: str) -> Action:
    builtin = builtin_registry.lookup(name)
    if builtin is None:
        raise SerializationError(f"{where}.name: unknown built-in action {shown(name)}; built-ins are: "
                                 f"{', '.join(sorted(builtin_registry.REGISTERED))}")
    if args:
        raise SerializationError(f"{where}.args: built-in '{name}' takes keyword arguments only")
    params = inspect.signature(builtin.build).parameters
    missing = [p for p, spec in params.items() if spec.default is spec.empty and p not in kwargs]
    unknown = [k for k in kwargs if k not in params]
    if missing or unknown:
        problem = "; ".join([*([f"missing argument(s) {', '.join(missing)}"] if missing else []),
                             *([f"unknown argument(s) {', '.join(unknown)}"] if unknown else [])])
        raise SerializationError(f"{where}.kwargs: built-in '{name}': {problem}; it takes: {', '.join(params)}")
    return builtin.build(**kwargs)


def _decode(value: Any, where: str, depth: int) -> Any:
    if isinstance(value, list):
        _check_depth(depth + 1, where)
        return [_decode(v, f"{where}[{i}]", depth + 1) for i, v in enumerate(value)]
    if not isinstance(value, dict):
        return value
    special = [k for k in J.mapping(value, where) if k.startswith("$")]
    if not special:
        _check_depth(depth + 1, where)
        return {k: _decode(v, f"{where}.{k}", depth + 1) for k, v in value.items()}
    form = special[0]
    if form == "$field":
        spec = J.record(J.record(value, where, ("$field",))["$field"], f"{where}.$field", ("topic", "path", "as"))
        topic = Topic.from_dict(J.field(spec, "topic", dict, f"{where}.$field"), f"{where}.$field.topic")
        builder = topic.msg
        path = J.field(spec, "path", list, f"{where}.$field")
        try:
            for step in path:
                builder = builder[step]
        except SugarError as exc:
            raise SerializationError(f"{where}.$field.path: {exc}") from exc
        if "as" in spec:
            target = J.field(spec, "as", str, f"{where}.$field")
            try:
                return built(builder, import_msg_type(target), f"{where}.$field.as")
            except SugarError as exc:
                raise SerializationError(str(exc)) from exc
        return builder
    if form == "$topic":
        return Topic.from_dict(J.record(value, where, ("$topic",))["$topic"], f"{where}.$topic")
    if form == "$component":
        return J.field(J.record(value, where, ("$component",)), "$component", str, where)
    if form == "$msg":
        return from_json_value(value, where)
    raise SerializationError(f"{where}: unknown reference {shown(form)}; expected $field, $topic, $component or $msg "
                             "(keys beginning with '$' are reserved)")


def _check_depth(depth: int, where: str) -> None:
    if depth > MAX_DEPTH:
        raise SerializationError(f"{where}: argument nested deeper than {MAX_DEPTH} levels")


def _import_function(ref: str, where: str) -> Callable[..., Any]:
    module_name, _, qualname = ref.partition(":")
    try:
        obj: Any = importlib.import_module(module_name)
        for part in qualname.split("."):
            obj = getattr(obj, part)
    except (ImportError, AttributeError, ValueError) as exc:
        raise SerializationError(f"{where}: cannot import {shown(ref)} ({exc})") from exc
    if not callable(obj):
        raise SerializationError(f"{where}: {shown(ref)} is not callable")
    return obj  # type: ignore[no-any-return]

