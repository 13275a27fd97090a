"""`Action`: what to do when an event fires or a component fails. A description, run on demand.

An Action wraps a component method, a plain function, an ``async def`` coroutine (awaited on
an event loop of its own), or a built-in of `ros_sugar.actions`. Arguments given as
``topic.msg.field`` builders are read from the triggering data at call time; a callable with
a ``topics`` parameter receives the whole topic cache. Across processes an action travels as
a JSON reference (component + method, ``module:function``, built-in name) with JSON arguments
(`ros_sugar.core.action_json`). Arguments nest at most `ros_sugar.limits.MAX_DEPTH` levels.
"""

from __future__ import annotations

import asyncio
import inspect
import typing
from collections.abc import Callable, Collection, Mapping
from typing import Any

import attrs

from .. import _json as J
from .._shown import shown
from ..errors import InvalidAction
from ..io.fields import Kind, field_names
from ..io.msg_types import is_message_class
from ..io.names import node_name_error
from ..io.topic import Topic
from ..limits import MAX_DEPTH, nesting_depth
from . import action_json
from .action_ref import IDENTIFIER, ActionKind, allowlist, function_ref, is_component
from .builtin_registry import Builtin
from .condition_builder import MsgConditionBuilder
from .msg_conversion import converted_field

__all__ = ["Action", "ActionContext", "ActionKind", "Builtin", "MissingActionArgument", "allowlist", "function_ref",
           "is_component"]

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

    def client(self, srv_type: Any, srv_name: str) -> Any:
        """The node's client of `srv_name`, made once and kept in `resources` (made early, in `prepare`, it
        has discovered the service before the first call)."""
        key = ("client", srv_name)
        if key not in self.resources:
            self.resources[key] = self.node.create_client(srv_type, srv_name)
        return self.resources[key]

    @property
    def logger(self) -> Any:
        if self.node is not None:
            return self.node.get_logger()
        import logging

        return logging.getLogger("ros_sugar.actions")


class MissingActionArgument(InvalidAction):
    """An argument read from a topic that has no data yet."""


class Action:
    """``Action(method, args=(), kwargs={})``: see the module docstring."""

    __slots__ = ("args", "builtin", "component", "imported_by_name", "kind", "kwargs", "method", "name")

    def __init__(self, method: Callable[..., Any], args: tuple[Any, ...] | list[Any] | Any = (),
                 kwargs: dict[str, Any] | None = None) -> None:
        if not callable(method):
            raise InvalidAction(f"Action takes a callable (a component method, function or coroutine), "
                                f"got {shown(method)}")
        if not isinstance(args, (tuple, list)):  # Sugarcoat's Union[Tuple, List, Any]: one argument
            args = (args,)
        if kwargs is not None and not isinstance(kwargs, dict):
            raise InvalidAction(f"action {shown(method)}: kwargs must be a dict, got {shown(kwargs)}")
        not_str = [k for k in (kwargs or {}) if not isinstance(k, str)]
        if not_str:
            raise InvalidAction(f"action {shown(method)}: kwargs keys are parameter names (str), "
                                f"got {shown(not_str[0])}")
        for where, value in [*((f"args[{i}]", a) for i, a in enumerate(args)),
                             *((f"kwargs[{shown(k)}]", v) for k, v in (kwargs or {}).items())]:
            if nesting_depth(value) > MAX_DEPTH:
                raise InvalidAction(f"action {shown(method)}: argument {where} is nested deeper than "
                                    f"{MAX_DEPTH} levels")
        self.method: Callable[..., Any] | None = method
        self.args = tuple(args)
        self.kwargs: dict[str, Any] = dict(kwargs or {})
        self.builtin: Builtin | None = None
        self.imported_by_name = False
        owner = getattr(method, "__self__", None)
        if inspect.ismethod(method) and is_component(owner):
            self.kind: ActionKind = ActionKind.COMPONENT
            self.component: str | None = owner.component_name  # type: ignore[union-attr]
            self.name = method.__name__
        else:
            self.kind = ActionKind.FUNCTION
            self.component = None
            self.name = function_ref(method)[0]

    # --- alternative constructors ------------------------------------------------------------
    @classmethod
    def builtin_action(cls, builtin: Builtin, **kwargs: Any) -> Action:
        """`builtin` (of `ros_sugar.actions`) with its keyword arguments, as its constructor validated them."""
        action = cls(builtin.run, kwargs=kwargs)
        action.kind, action.name, action.builtin = ActionKind.BUILTIN, builtin.name, builtin
        component = kwargs.get("component")
        action.component = component if isinstance(component, str) else getattr(component, "component_name", None)
        return action

    @classmethod
    def component_method(cls, component: str, method: str, args: tuple[Any, ...] = (),
                         kwargs: dict[str, Any] | None = None) -> Action:
        """A reference to `component`'s method `method`, unbound (bind it where it runs)."""
        problem = node_name_error(component)
        if problem is not None:
            raise InvalidAction(f"a component method reference needs a component name (a ROS node name), "
                                f"got {shown(component)}: {problem}")
        if not isinstance(method, str) or not IDENTIFIER.fullmatch(method):
            raise InvalidAction(f"a component method reference needs a method name (an identifier), "
                                f"got {shown(method)}")
        action = cls(_unbound, args, kwargs)
        action.method, action.kind, action.component, action.name = None, ActionKind.COMPONENT, component, method
        return action

    @classmethod
    def imported(cls, ref: str, function: Callable[..., Any], args: tuple[Any, ...] = (),
                 kwargs: dict[str, Any] | None = None) -> Action:
        """`function`, imported by its ``module:function`` name `ref` (from the allowlist), and known by it.

        JSON writes `ref` again, not ``__module__:__qualname__``: ``os.path:join`` stays
        ``os.path:join`` (not ``posixpath:join``, which the same allowlist would refuse).
        """
        action = cls(function, args, kwargs)
        action.name, action.imported_by_name = ref, True
        return action

    # --- description -------------------------------------------------------------------------
    @property
    def label(self) -> str:
        """``navigator.stop``, ``my_pkg.recovery:notify`` or ``log``."""
        return f"{self.component}.{self.name}" if self.kind is ActionKind.COMPONENT else self.name

    def __repr__(self) -> str:
        return f"Action({self.label})"

    def bind(self, component: Any) -> Action:
        """This component-method reference bound to the local `component` instance."""
        if self.kind is not ActionKind.COMPONENT or component.component_name != self.component:
            raise InvalidAction(f"action '{self.label}' cannot be bound to component '{component.component_name}'")
        from ..utils.component_action import find_component_action

        if find_component_action(type(component), self.name) is None:
            raise InvalidAction(f"component '{self.component}' has no @component_action '{self.name}'")
        return Action(getattr(component, self.name), self.args, self.kwargs)

    @property
    def topics(self) -> dict[str, Topic]:
        """The topics its arguments read (``args=(odom.msg.pose.pose.position.x,)``), by name: the Monitor
        subscribes to them too, and an argument is the latest message there when the event fires."""
        return {v.topic.name: v.topic for v in (*self.args, *self.kwargs.values())
                if isinstance(v, MsgConditionBuilder)}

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
                f"action '{self.label}': argument {shown(value)} has no data: no message on '{value.topic.name}' yet"
            )
        return value.read(msg)

    # --- conversion ----------------------------------------------------------------------------
    def converted_for(self, topic: Topic) -> Action:
        """This action with its one unfilled parameter fed from `topic` (Sugarcoat's _setup_conversions).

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
        if self.imported_by_name:
            return Action.imported(self.name, self.method, self.args, {**self.kwargs, param.name: builder})
        return Action(self.method, self.args, {**self.kwargs, param.name: builder})

    # --- JSON (schema ``ros_sugar/action``: see `ros_sugar.core.action_json`) --------------------
    def to_dict(self) -> dict[str, Any]:
        return action_json.to_dict(self)

    def to_json(self) -> str:
        return J.dumps(self.to_dict(), f"action '{self.label}'")

    @classmethod
    def from_dict(cls, data: Any, *, allowed_functions: Collection[str] = (), where: str = "action") -> Action:
        """An Action from its JSON object. Functions load only if their ``module:function`` is allowed."""
        return action_json.from_dict(cls, data, allowed_functions=allowed_functions, where=where)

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


_ACCEPTS: dict[tuple[Any, str], bool] = {}  # (callable, name) -> _accepts: a signature costs ~20 us, per firing


def _accepts(fn: Callable[..., Any], name: str) -> bool:
    try:
        return _ACCEPTS[(fn, name)]
    except (KeyError, TypeError):  # not asked yet, or an unhashable callable
        pass
    try:
        params = inspect.signature(fn).parameters
    except (TypeError, ValueError):
        return False
    accepts = name in params  # by name only: a callable taking **kwargs did not ask for it
    try:
        if len(_ACCEPTS) < 4096:
            _ACCEPTS[(fn, name)] = accepts
    except TypeError:
        pass
    return accepts


_HINT_KINDS = {float: Kind.FLOAT, int: Kind.INT, str: Kind.STRING, bool: Kind.BOOL}


def _conversion(topic: Topic, hint: Any, where: str) -> MsgConditionBuilder:
    if hint is None:
        raise InvalidAction(f"{where} has no type annotation: cannot tell what to pass from '{topic.name}' "
                            f"({topic.type_name}); annotate it or pass it in kwargs")
    if hint is topic.msg_type:
        return topic.msg
    if is_message_class(hint):
        return converted_field(topic, hint, where)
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
