"""The registry of built-in actions: each registers here where it is defined (`ros_sugar.actions`).

JSON loading (`ros_sugar.core.action_json`) finds a built-in by name here, so the core never
imports the layer above it. Importing ``ros_sugar`` imports `ros_sugar.actions` (the package's
``__init__``), so the built-ins are registered before any JSON is read. A new built-in is one
`Builtin` entry in the table `ros_sugar.actions` registers.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

import attrs

from .._shown import shown
from ..errors import InvalidAction

if TYPE_CHECKING:
    from .action import Action


@attrs.frozen
class Builtin:
    """A built-in action of `ros_sugar.actions`.

    `build(**kwargs)` is its public, validating constructor (``actions.log``), which JSON
    loading calls too; `run(context, **kwargs)` does the work; `prepare(context, **kwargs)`
    creates resources before the first run.
    """

    name: str
    run: Callable[..., Any]
    build: Callable[..., Action]
    prepare: Callable[..., None] | None = None


_REGISTERED: dict[str, Builtin] = {}
REGISTERED: Mapping[str, Builtin] = MappingProxyType(_REGISTERED)  # read-only view, by name


def register(builtins: Iterable[Builtin]) -> Mapping[str, Builtin]:
    """Register `builtins`; returns them by name (read-only). A name taken by another built-in is refused."""
    added = {}
    for builtin in builtins:
        if not isinstance(builtin, Builtin):
            raise InvalidAction(f"a built-in action is a Builtin, got {shown(builtin)}")
        known = _REGISTERED.get(builtin.name)
        if known is not None and known != builtin:
            raise InvalidAction(f"built-in action '{builtin.name}' is registered already "
                                f"(by {getattr(known.build, '__module__', '?')})")
        added[builtin.name] = builtin
    _REGISTERED.update(added)
    return MappingProxyType(added)


def lookup(name: str) -> Builtin | None:
    """The built-in registered as `name`, or None."""
    return _REGISTERED.get(name)
