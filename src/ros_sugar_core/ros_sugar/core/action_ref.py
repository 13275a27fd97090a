"""What an `Action` refers to: its `ActionKind`, and the names a function is known by across processes.

Below `ros_sugar.core.action` and `ros_sugar.core.action_json`, which both use it (re-exported
from `ros_sugar.core.action`).
"""

from __future__ import annotations

import enum
import re
from collections.abc import Callable
from typing import Any

from .._shown import shown
from ..errors import InvalidType

IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")  # matched with fullmatch (`$` takes a trailing "\n")
_FUNCTION_REF = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*:[A-Za-z_][A-Za-z0-9_.]*")


class ActionKind(enum.StrEnum):
    """What an action runs, and the ``kind`` of its JSON form: a str, so ``kind == "component"`` holds too."""

    COMPONENT = "component"  # a method of a component, run in that component (bound there)
    FUNCTION = "function"  # a plain function or coroutine, travelling as ``module:function``
    BUILTIN = "builtin"  # a built-in of `ros_sugar.actions`, travelling by name


def is_component(obj: Any) -> bool:
    return bool(getattr(obj, "_is_sugar_component", False))


def allowlist(allowed_functions: Any) -> frozenset[str]:
    """The allowlist as a set of exact ``module:function`` names; anything else is an InvalidType."""
    if not isinstance(allowed_functions, (list, tuple, set, frozenset)):
        raise InvalidType(f"allowed_functions must be a list, tuple or set of 'module:function' names, "
                          f"got {type(allowed_functions).__name__} {shown(allowed_functions)}")
    for ref in allowed_functions:
        if not isinstance(ref, str) or not _FUNCTION_REF.fullmatch(ref):
            raise InvalidType(f"allowed_functions: {shown(ref)} is not a 'module:function' name")
    return frozenset(allowed_functions)


def function_ref(fn: Callable[..., Any]) -> tuple[str, str | None]:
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
