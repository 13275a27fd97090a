"""``@component_action``: mark a component method as an action others may trigger.

Checked at decoration time: the return annotation is ``bool`` or ``None``. Checked at call
time: the method is called on a lifecycle node, and with ``active=True`` the node is ACTIVE
(otherwise the call is refused: it logs why and returns False). The OpenAI-style tool
``description`` (or one made from the signature and docstring) is `_action_description`.
"""

from __future__ import annotations

import functools
import inspect
import typing
from collections.abc import Callable
from typing import Any, TypeVar, overload

from .._shown import shown
from ..errors import InvalidAction, InvalidType

F = TypeVar("F", bound=Callable[..., Any])

_ALLOWED_RETURNS = {"bool", "None", "bool | None", "None | bool", "Optional[bool]", "typing.Optional[bool]"}
_JSON_TYPES = {bool: "boolean", int: "integer", float: "number", str: "string", list: "array", dict: "object"}


def _check_return(fn: Callable[..., Any]) -> None:
    ann = inspect.signature(fn).return_annotation
    if ann is inspect.Signature.empty:
        raise InvalidAction(f"@component_action '{fn.__qualname__}' needs a return annotation: -> bool or -> None")
    text = ann if isinstance(ann, str) else ("None" if ann is None or ann is type(None) else
                                              getattr(ann, "__name__", str(ann)))
    if ann == bool | None:
        return
    if text not in _ALLOWED_RETURNS:
        raise InvalidAction(f"@component_action '{fn.__qualname__}' must return bool or None, annotated {shown(text)}")


def _default_description(fn: Callable[..., Any]) -> dict[str, Any]:
    try:
        hints = typing.get_type_hints(fn)
    except Exception:
        hints = {}
    properties: dict[str, Any] = {}
    required: list[str] = []
    for name, param in inspect.signature(fn).parameters.items():
        if name in ("self", "topics") or param.kind in (param.VAR_POSITIONAL, param.VAR_KEYWORD):
            continue
        json_type = _JSON_TYPES.get(hints.get(name))  # type: ignore[arg-type]
        properties[name] = {"type": json_type} if json_type else {}
        if param.default is param.empty:
            required.append(name)
    return {
        "type": "function",
        "function": {
            "name": fn.__name__,
            "description": inspect.getdoc(fn) or "",
            "parameters": {"type": "object", "properties": properties, "required": required},
        },
    }


def _decorate(fn: F, description: dict[str, Any] | None, active: bool) -> F:
    if not callable(fn):
        raise InvalidAction(f"@component_action decorates a method, got {shown(fn)}")
    _check_return(fn)
    if description is not None and not isinstance(description, dict):
        raise InvalidAction(f"@component_action '{fn.__qualname__}': description must be a dict, "
                            f"got {shown(description)}")

    @functools.wraps(fn)
    def wrapper(self: Any, *args: Any, **kwargs: Any) -> Any:
        from rclpy.lifecycle import LifecycleNode

        if not isinstance(self, LifecycleNode):
            raise InvalidType(f"@component_action '{fn.__qualname__}' must be called on a lifecycle node, "
                            f"not {type(self).__name__}")
        if active:
            state = self._state_machine.current_state[1]
            if state != "active":
                self.get_logger().error(f"action '{fn.__name__}' refused: component '{self.get_name()}' "
                                        f"must be active, it is {state}")
                return False
        return fn(self, *args, **kwargs)

    wrapper._is_component_action = True  # type: ignore[attr-defined]
    wrapper._action_active = active  # type: ignore[attr-defined]
    wrapper._action_description = description or _default_description(fn)  # type: ignore[attr-defined]
    return wrapper  # type: ignore[return-value]


@overload
def component_action(function: F) -> F: ...


@overload
def component_action(*, description: dict[str, Any] | None = None, active: bool = False) -> Callable[[F], F]: ...


def component_action(function: Any = None, *, description: dict[str, Any] | None = None,
                     active: bool = False) -> Any:
    """Bare (``@component_action``) or with options (``@component_action(description=..., active=True)``)."""
    if function is not None:
        return _decorate(function, description, active)
    return lambda fn: _decorate(fn, description, active)


def is_component_action(obj: Any) -> bool:
    return bool(getattr(obj, "_is_component_action", False))


def find_component_action(cls: type, name: Any) -> Any:
    """The @component_action called `name` on `cls`, or None (private names never qualify)."""
    if not isinstance(name, str) or name.startswith("_"):
        return None
    method = getattr(cls, name, None)
    return method if is_component_action(method) else None


def describe_action(obj: Any) -> dict[str, Any]:
    return dict(obj._action_description)
