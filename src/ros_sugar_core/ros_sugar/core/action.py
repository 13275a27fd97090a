"""`Action`: what to do when an event fires or a component fails. A description, run on demand.

An Action wraps a component method, a plain function, an ``async def`` coroutine (awaited on
an event loop of its own), or a built-in of `ros_sugar.actions`. Arguments given as
``topic.msg.field`` builders are read from the triggering data at call time; a callable with
a ``topics`` parameter receives the whole topic cache. Across processes an action travels as
a JSON reference (component + method, ``module:function``, built-in name) with JSON arguments.
"""

from __future__ import annotations

import asyncio
import importlib
import inspect
import typing
from collections.abc import Callable, Collection, Mapping
from typing import Any

import attrs

from ..errors import InvalidAction, SerializationError
from ..io.fields import Kind, field_names
from ..io.msg_json import from_json_value, to_json_value
from ..io.msg_types import is_message_class
from ..io.topic import Topic
from . import _json_fields as J
from .condition_builder import MsgConditionBuilder

SCHEMA = "ros_sugar/action"
VERSION = 1


@attrs.define
class ActionContext:
    """Where an action runs: the node doing its ROS I/O, the topic cache, and a resource cache.

    `resources` holds publishers and clients that built-ins create in `Action.prepare`, so
    that a message is not published through a publisher no subscriber has discovered yet.
    """

    node: Any = None
    topics: Mapping[str, Any] = attrs.field(factory=dict)
    timeout: float = 5.0
    resources: dict[Any, Any] = attrs.field(factory=dict)

    @property
    def logger(self) -> Any:
        if self.node is not None:
            return self.node.get_logger()
        import logging

        return logging.getLogger("ros_sugar.actions")


@attrs.frozen
class Builtin:
    """A built-in action: `run(context, **kwargs)`, and `prepare(context, **kwargs)` to create resources."""

    name: str
    run: Callable[..., Any]
    prepare: Callable[..., None] | None = None


BUILTINS: dict[str, Builtin] = {}


def register_builtin(builtin: Builtin) -> Builtin:
    BUILTINS[builtin.name] = builtin
    return builtin


class MissingActionArgument(InvalidAction):
    """An argument read from a topic that has no data yet."""


def _is_component(obj: Any) -> bool:
    return bool(getattr(obj, "_is_sugar_component", False))


def _function_ref(fn: Callable[..., Any]) -> tuple[str, str | None]:
    """(`module:qualname`, reason it cannot be imported by that name, or None)."""
    module = getattr(fn, "__module__", None) or "?"
    qualname = getattr(fn, "__qualname__", getattr(fn, "__name__", repr(fn)))
    ref = f"{module}:{qualname}"
    if "<lambda>" in qualname:
        return ref, "it is a lambda"
    if "<locals>" in qualname:
        return ref, "it is a closure or a function defined inside a function"
    if module in ("__main__", "?"):
        return ref, f"it is defined in module {module!r}, which another process cannot import"
    return ref, None


class Action:
    """``Action(method, args=(), kwargs={})``: see the module docstring."""

    __slots__ = ("args", "builtin", "component", "kind", "kwargs", "method", "name")

    def __init__(self, method: Callable[..., Any], args: tuple[Any, ...] | list[Any] = (),
                 kwargs: dict[str, Any] | None = None) -> None:
        if not callable(method):
            raise InvalidAction(f"Action takes a callable (a component method, function or coroutine), "
                                f"got {method!r}")
        if not isinstance(args, (tuple, list)):
            raise InvalidAction(f"action {method!r}: args must be a tuple or list, got {args!r}")
        if kwargs is not None and not isinstance(kwargs, dict):
            raise InvalidAction(f"action {method!r}: kwargs must be a dict, got {kwargs!r}")
        self.method: Callable[..., Any] | None = method
        self.args = tuple(args)
        self.kwargs: dict[str, Any] = dict(kwargs or {})
        self.builtin: Builtin | None = None
        owner = getattr(method, "__self__", None)
        if inspect.ismethod(method) and _is_component(owner):
            self.kind = "component"
            self.component: str | None = owner.component_name  # type: ignore[union-attr]
            self.name = method.__name__
        else:
            self.kind = "function"
            self.component = None
            self.name = _function_ref(method)[0]

    # --- alternative constructors ------------------------------------------------------------
    @classmethod
    def builtin_action(cls, name: str, **kwargs: Any) -> Action:
        """The built-in `name` of `ros_sugar.actions` with keyword arguments."""
        builtin = BUILTINS.get(name)
        if builtin is None:
            raise InvalidAction(f"unknown built-in action {name!r}; built-ins are: {', '.join(sorted(BUILTINS))}")
        action = cls(builtin.run, kwargs=kwargs)
        action.kind, action.name, action.builtin = "builtin", name, builtin
        component = kwargs.get("component")
        action.component = component if isinstance(component, str) else getattr(component, "component_name", None)
        return action

    @classmethod
    def component_method(cls, component: str, method: str, args: tuple[Any, ...] = (),
                         kwargs: dict[str, Any] | None = None) -> Action:
        """A reference to `component`'s method `method`, unbound (bind it where it runs)."""
        action = cls(_unbound, args, kwargs)
        action.method, action.kind, action.component, action.name = None, "component", component, method
        return action

    # --- description -------------------------------------------------------------------------
    @property
    def label(self) -> str:
        """``navigator.stop``, ``my_pkg.recovery:notify`` or ``log``."""
        return f"{self.component}.{self.name}" if self.kind == "component" else self.name

    def __repr__(self) -> str:
        return f"Action({self.label})"

    def bind(self, component: Any) -> Action:
        """This component-method reference bound to the local `component` instance."""
        if self.kind != "component" or component.component_name != self.component:
            raise InvalidAction(f"action '{self.label}' cannot be bound to component '{component.component_name}'")
        from ..utils.component_action import find_component_action

        if find_component_action(type(component), self.name) is None:
            raise InvalidAction(f"component '{self.component}' has no @component_action '{self.name}'")
        return Action(getattr(component, self.name), self.args, self.kwargs)

    # --- execution ---------------------------------------------------------------------------
    def prepare(self, context: ActionContext) -> None:
        """Create what the action needs before it first runs (publishers, clients)."""
        if self.builtin is not None and self.builtin.prepare is not None:
            self.builtin.prepare(context, **self._resolve_kwargs(context, prepare=True))

    def execute(self, context: ActionContext | None = None) -> Any:
        """Run the action and return its result (a coroutine is awaited to completion)."""
        context = context or ActionContext()
        if self.method is None:
            raise InvalidAction(f"action '{self.label}' is a reference to a method of component "
                                f"'{self.component}': bind it to the component, or dispatch it to that component")
        args = tuple(self._value(a, context) for a in self.args)
        kwargs = self._resolve_kwargs(context)
        if self.builtin is not None:
            result = self.builtin.run(context, *args, **kwargs)
        else:
            if "topics" not in kwargs and _accepts(self.method, "topics"):
                kwargs["topics"] = context.topics
            result = self.method(*args, **kwargs)
        if inspect.isawaitable(result):
            result = asyncio.run(_awaited(result))
        return result

    def _resolve_kwargs(self, context: ActionContext, prepare: bool = False) -> dict[str, Any]:
        if prepare:
            return {k: v for k, v in self.kwargs.items() if not isinstance(v, MsgConditionBuilder)}
        return {k: self._value(v, context) for k, v in self.kwargs.items()}

    def _value(self, value: Any, context: ActionContext) -> Any:
        if not isinstance(value, MsgConditionBuilder):
            return value
        msg = context.topics.get(value.topic.name)
        if msg is None:
            raise MissingActionArgument(
                f"action '{self.label}': argument {value!r} has no data: no message on '{value.topic.name}' yet"
            )
        return value.read(msg)

    # --- conversion ----------------------------------------------------------------------------
    def converted_for(self, topic: Topic) -> Action:
        """This action with its one unfilled parameter fed from `topic` (the seed's _setup_conversions).

        A parameter annotated with the topic's message type gets the message; one annotated
        ``float``/``int``/``str``/``bool`` gets the message's only field of that kind. Anything
        else, or more than one candidate, is refused with the choices named.
        """
        if self.method is None or self.builtin is not None:
            return self
        params = [p for p in _parameters(self.method) if p.name != "topics"]
        missing = [p for p in params[len(self.args):] if p.name not in self.kwargs and p.default is p.empty]
        if not missing:
            return self
        names = ", ".join(p.name for p in missing)
        if len(missing) > 1:
            raise InvalidAction(f"action '{self.label}' needs {names}: only one parameter can be filled "
                                f"from '{topic.name}'; pass the others in kwargs")
        param = missing[0]
        try:
            hint = typing.get_type_hints(self.method).get(param.name)
        except Exception:  # unresolvable annotation: treated as no annotation
            hint = None
        builder = _conversion(topic, hint, f"action '{self.label}' parameter '{param.name}'")
        return Action(self.method, self.args, {**self.kwargs, param.name: builder})

    # --- JSON ----------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        where = f"action '{self.label}'"
        data: dict[str, Any] = {"schema": SCHEMA, "version": VERSION, "kind": self.kind}
        if self.kind == "component":
            data.update(component=self.component, method=self.name)
        elif self.kind == "builtin":
            data["name"] = self.name
        else:
            assert self.method is not None
            ref, problem = _function_ref(self.method)
            if problem is not None:
                raise InvalidAction(f"{where} cannot cross a process boundary: {problem}; "
                                    "use a module-level function (referenced as module:function)")
            data["function"] = ref
        data["args"] = [_encode(a, f"{where} args[{i}]") for i, a in enumerate(self.args)]
        data["kwargs"] = {k: _encode(v, f"{where} kwargs[{k!r}]") for k, v in self.kwargs.items()}
        return data

    def to_json(self) -> str:
        return J.dumps(self.to_dict(), f"action '{self.label}'")

    @classmethod
    def from_dict(cls, data: Any, *, allowed_functions: Collection[str] = (), where: str = "action") -> Action:
        """An Action from its JSON object. Functions load only if their ``module:function`` is allowed."""
        data = J.obj(data, where)
        J.schema(data, SCHEMA, VERSION, where)
        kind = J.field(data, "kind", str, where)
        args = tuple(_decode(a, f"{where}.args[{i}]") for i, a in enumerate(J.field(data, "args", list, where, [])))
        raw_kwargs = J.obj(J.field(data, "kwargs", dict, where, {}), f"{where}.kwargs")
        kwargs = {k: _decode(v, f"{where}.kwargs.{k}") for k, v in raw_kwargs.items()}
        if kind == "component":
            return cls.component_method(J.field(data, "component", str, where), J.field(data, "method", str, where),
                                        args, kwargs)
        if kind == "builtin":
            import ros_sugar.actions  # noqa: F401  (registers the built-ins)

            try:
                return cls.builtin_action(J.field(data, "name", str, where), **kwargs)
            except InvalidAction as exc:
                raise SerializationError(f"{where}.name: {exc}") from None
        if kind == "function":
            ref = J.field(data, "function", str, where)
            if ref not in allowed_functions:
                raise SerializationError(f"{where}.function: {ref!r} is not in the allowlist of functions "
                                         "written at start-up")
            return cls(_import_function(ref, f"{where}.function"), args, kwargs)
        raise SerializationError(f"{where}.kind: unknown kind {kind!r}; expected component, function or builtin")

    @classmethod
    def from_json(cls, text: str | bytes, *, allowed_functions: Collection[str] = ()) -> Action:
        return cls.from_dict(J.loads(text, "action"), allowed_functions=allowed_functions)


def _unbound(*_args: Any, **_kwargs: Any) -> None:  # placeholder callable of unbound references
    raise AssertionError("unreachable")


async def _awaited(awaitable: Any) -> Any:
    return await awaitable


def _parameters(fn: Callable[..., Any]) -> list[inspect.Parameter]:
    try:
        params = inspect.signature(fn).parameters.values()
    except (TypeError, ValueError):
        return []
    return [p for p in params if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)]


def _accepts(fn: Callable[..., Any], name: str) -> bool:
    try:
        params = inspect.signature(fn).parameters
    except (TypeError, ValueError):
        return False
    return name in params or any(p.kind is p.VAR_KEYWORD for p in params.values())


_HINT_KINDS = {float: Kind.FLOAT, int: Kind.INT, str: Kind.STRING, bool: Kind.BOOL}


def _conversion(topic: Topic, hint: Any, where: str) -> MsgConditionBuilder:
    if hint is None:
        raise InvalidAction(f"{where} has no type annotation: cannot tell what to pass from '{topic.name}' "
                            f"({topic.type_name}); annotate it or pass it in kwargs")
    if hint is topic.msg_type:
        return topic.msg
    kind = _HINT_KINDS.get(hint)
    if kind is None:
        raise InvalidAction(f"{where} expects {getattr(hint, '__name__', hint)}: no conversion from "
                            f"{topic.type_name}")
    msg = topic.msg
    candidates = [name for name in field_names(topic.msg_type) if getattr(msg, name).field_type.kind is kind]
    if len(candidates) == 1:
        return getattr(msg, candidates[0])  # type: ignore[no-any-return]
    if not candidates:
        raise InvalidAction(f"{where} expects {hint.__name__}, but {topic.type_name} has no {kind.value} field")
    raise InvalidAction(f"{where} expects {hint.__name__}, but {topic.type_name} has several {kind.value} fields "
                        f"({', '.join(candidates)}): ambiguous; pass e.g. kwargs={{'...': topic.msg.{candidates[0]}}}")


def _encode(value: Any, where: str) -> Any:
    if isinstance(value, MsgConditionBuilder):
        return {"$field": {"topic": value.topic.to_dict(), "path": list(value.path)}}
    if isinstance(value, Topic):
        return {"$topic": value.to_dict()}
    if _is_component(value):
        return {"$component": value.component_name}
    if is_message_class(type(value)):
        return to_json_value(value)
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, (list, tuple)):
        return [_encode(v, f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, dict) and all(isinstance(k, str) for k in value):
        return {k: _encode(v, f"{where}[{k!r}]") for k, v in value.items()}
    raise InvalidAction(f"{where}: {value!r} ({type(value).__name__}) cannot be written as JSON")


def _decode(value: Any, where: str) -> Any:
    if isinstance(value, list):
        return [_decode(v, f"{where}[{i}]") for i, v in enumerate(value)]
    if not isinstance(value, dict):
        return value
    from ._condition_json import topic_from_dict

    if "$field" in value:
        spec = J.obj(value["$field"], f"{where}.$field")
        topic_data = J.obj(J.field(spec, "topic", dict, f"{where}.$field"), f"{where}.$field.topic")
        topic = topic_from_dict(J.field(topic_data, "name", str, f"{where}.$field.topic"), topic_data,
                                f"{where}.$field.topic")
        builder = topic.msg
        try:
            for step in J.field(spec, "path", list, f"{where}.$field"):
                builder = builder[step]
        except (AttributeError, TypeError, IndexError) as exc:
            raise SerializationError(f"{where}.$field.path: {exc}") from None
        return builder
    if "$topic" in value:
        data = J.obj(value["$topic"], f"{where}.$topic")
        return topic_from_dict(J.field(data, "name", str, f"{where}.$topic"), data, f"{where}.$topic")
    if "$component" in value:
        return J.field(value, "$component", str, where)
    if "$msg" in value:
        return from_json_value(value, where)
    return {k: _decode(v, f"{where}.{k}") for k, v in value.items()}


def _import_function(ref: str, where: str) -> Callable[..., Any]:
    module_name, _, qualname = ref.partition(":")
    try:
        obj: Any = importlib.import_module(module_name)
        for part in qualname.split("."):
            obj = getattr(obj, part)
    except (ImportError, AttributeError, ValueError) as exc:
        raise SerializationError(f"{where}: cannot import {ref!r} ({exc})") from None
    if not callable(obj):
        raise SerializationError(f"{where}: {ref!r} is not callable")
    return obj  # type: ignore[no-any-return]


