"""A recipe as the parameters of the `monitor` and `component` executables (docs/parameters.md).

`recipe_params(components, events_actions)` checks a recipe and returns `RecipeParams`: one
`ProcessParams` for the Monitor and one per component, each a mapping of parameter name to a
string of JSON, plus what the process needs to import its class (`python_path`). Everything is
checked before anything starts; each refusal is one `InvalidRecipe` line naming the entity:

- an action that cannot cross a process boundary (a lambda, closure or local function), naming
  the event (or the component's fallback) it belongs to;
- a component class that another process cannot import (defined inside a function);
- a class defined in the recipe file itself (``__main__``) is loaded *by path*: the component
  process imports the recipe file as a module (its directory on ``PYTHONPATH``), so the recipe
  must guard its bring-up under ``if __name__ == "__main__":``; a recipe that calls `bringup()`
  (or `start()`) outside such a guard is refused;
- duplicate component names (and a component named like the Monitor node);
- a component-method action (or a fallback) naming a component that is not in the recipe.

`write_params_file(path, node, params)` writes a ``--params-file`` YAML: every value a
double-quoted scalar (a JSON string is a valid YAML double-quoted scalar when it is ASCII),
so that rcl reads it back as a string, whatever the JSON holds.
"""

from __future__ import annotations

import ast
import json
import os
import sys
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import attrs

from ros_sugar import _json as J
from ros_sugar.core.action import Action, ActionKind
from ros_sugar.core.base_component import BaseComponent
from ros_sugar.core.event import Event
from ros_sugar.errors import SugarError

from ._routing import as_kwargs
from .monitor_options import MonitorOptions

__all__ = ["MONITOR_NODE", "ChildOfRecipe", "InvalidRecipe", "ProcessParams", "RecipeParams", "class_ref",
           "guard_against_child_bringup", "normalize_events_actions", "params_file_text",
           "recipe_params", "write_params_file"]

MONITOR_NODE = "monitor"
CHILD_ENV = "SUGAR_RECIPE_CHILD"  # set in the environment of the processes that import a recipe by path
_BRINGUP_CALLS = ("bringup", "start")


class InvalidRecipe(SugarError, ValueError):
    """A recipe that cannot be started as written (refused before anything starts)."""


class ChildOfRecipe(InvalidRecipe):
    """A recipe imported by path in a component process tried to bring a system up."""


@attrs.frozen
class ProcessParams:
    """The ROS parameters of one process (name -> JSON text), and where its class is imported from."""

    node: str
    params: Mapping[str, str]
    python_path: tuple[str, ...] = ()


@attrs.frozen
class RecipeParams:
    monitor: ProcessParams
    components: tuple[ProcessParams, ...]

    def component(self, name: str) -> ProcessParams:
        for params in self.components:
            if params.node == name:
                return params
        raise KeyError(name)


EventsActions = Mapping[Event, Action | Sequence[Action]]


def normalize_events_actions(events_actions: EventsActions | None, where: str = "events_actions"
                             ) -> list[tuple[Event, list[Action]]]:
    """(event, [actions]) pairs of a recipe's mapping, each checked to be an Event and Actions."""
    pairs: list[tuple[Event, list[Action]]] = []
    if events_actions is None:
        return pairs
    if not isinstance(events_actions, Mapping):
        raise InvalidRecipe(f"{where} must be a dict of Event -> Action or [Actions], got {events_actions!r:.80}")
    for event, value in events_actions.items():
        if not isinstance(event, Event):
            raise InvalidRecipe(f"{where}: keys must be Events, got {event!r:.80}")
        actions: list[Action] = []
        for action in value if isinstance(value, (list, tuple)) else [value]:
            if not isinstance(action, Action):
                raise InvalidRecipe(f"event '{event.name}': expected an Action, got {action!r:.80}")
            actions.append(action)
        if not actions:
            raise InvalidRecipe(f"event '{event.name}': no action given")
        pairs.append((event, actions))
    return pairs


def merge_events_actions(pairs: Iterable[tuple[Event, list[Action]]]) -> list[tuple[Event, list[Action]]]:
    """The pairs with the actions of one event (by identity) gathered in order, no action twice."""
    merged: dict[int, tuple[Event, list[Action]]] = {}
    for event, actions in pairs:
        _, known = merged.setdefault(id(event), (event, []))
        known.extend(a for a in actions if all(a is not k for k in known))
    return list(merged.values())


# --- classes -----------------------------------------------------------------------------------------
def _main_module_name() -> tuple[str, Path | None]:
    """(module name, file) under which another process imports the recipe run as ``__main__``."""
    main = sys.modules.get("__main__")
    spec = getattr(main, "__spec__", None)
    if spec is not None and spec.name and spec.name != "__main__":  # python -m pkg.recipe
        return spec.name.removesuffix(".__main__"), None
    file = getattr(main, "__file__", None)
    if not file:
        raise InvalidRecipe("the recipe runs without a file (an interactive session or python -c): a component "
                            "class defined in it cannot be imported by another process; put the class in a module")
    path = Path(file).resolve()
    if not path.stem.isidentifier():
        raise InvalidRecipe(f"recipe file {str(path)!r}: its name is not a Python module name, so a component "
                            "class defined in it cannot be imported by path; rename it or move the class to a module")
    return path.stem, path


def unguarded_bringup(source: str) -> int | None:
    """Line of a ``.bringup()``/``.start()`` call run at import time (outside ``if __name__ == "__main__"``
    and outside any function), or None."""
    def is_main_guard(node: ast.If) -> bool:
        test = node.test
        return (isinstance(test, ast.Compare) and len(test.ops) == 1 and isinstance(test.ops[0], ast.Eq)
                and {ast.dump(test.left), ast.dump(test.comparators[0])}
                == {ast.dump(ast.Name("__name__", ast.Load())), ast.dump(ast.Constant("__main__"))})

    def walk(nodes: Iterable[ast.AST]) -> int | None:
        for node in nodes:
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda, ast.ClassDef)):
                continue  # not run at import (a class body is, but a bring-up there is far-fetched)
            if isinstance(node, ast.If) and is_main_guard(node):
                found = walk(node.orelse)
            elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                  and node.func.attr in _BRINGUP_CALLS):
                return node.lineno
            else:
                found = walk(ast.iter_child_nodes(node))
            if found is not None:
                return found
        return None

    return walk(ast.parse(source).body)


def _main_ref(qualname: str, what: str) -> tuple[str, tuple[str, ...]]:
    """(``module:qualname``, PYTHONPATH directories) under which another process imports `qualname` of the
    recipe run as ``__main__``; `what` names it in a refusal (``component 'nav': class 'Nav'``)."""
    module, path = _main_module_name()
    if path is None:
        return f"{module}:{qualname}", ()
    try:
        line = unguarded_bringup(path.read_text(encoding="utf-8"))
    except (OSError, SyntaxError, UnicodeDecodeError) as exc:
        raise InvalidRecipe(f"{what} is defined in the recipe {str(path)!r}, which cannot be read to be "
                            f"imported by path ({exc})") from exc
    if line is not None:
        raise InvalidRecipe(f"{what} is defined in the recipe {path.name}, which its process imports by path, "
                            f"but {path.name}:{line} brings the system up at import: guard the bring-up under "
                            '`if __name__ == "__main__":` (or move it to a module)')
    return f"{module}:{qualname}", (str(path.parent),)


def class_ref(cls: type, component: str) -> tuple[str, tuple[str, ...]]:
    """(``module:Class``, directories the importing process needs on PYTHONPATH) of a component's class."""
    qualname = cls.__qualname__
    if "<locals>" in qualname:
        raise InvalidRecipe(f"component '{component}': class {qualname!r} is defined inside a function, so "
                            "another process cannot import it; define it at module level")
    if cls.__module__ != "__main__":
        return f"{cls.__module__}:{qualname}", ()
    return _main_ref(qualname, f"component '{component}': class {qualname!r}")


def by_path(action: Action, where: str) -> tuple[Action, tuple[str, ...]]:
    """A function action of the recipe run as ``__main__``, as the Monitor imports it: by the recipe's path
    (as a component class defined there), with the directories it needs on PYTHONPATH; others as they are."""
    function = action.method
    if action.kind is not ActionKind.FUNCTION or action.imported_by_name \
            or getattr(function, "__module__", None) != "__main__":
        return action, ()
    qualname = getattr(function, "__qualname__", "")
    if not qualname or "<" in qualname or "." in qualname:
        return action, ()  # a lambda, closure or method: refused by to_dict with its own reason
    assert function is not None
    ref, python_path = _main_ref(qualname, f"{where}: function {qualname!r}")
    return Action.imported(ref, function, action.args, dict(action.kwargs)), python_path


def _check_by_path(event: Event) -> tuple[Event, tuple[str, ...]]:
    """A generic event whose check is a function of the recipe run as ``__main__``, as the Monitor imports it
    (`by_path`): a new Event of the same id and options; other events as they are."""
    if event.check is None:
        return event, ()
    check, python_path = by_path(event.check, f"event '{event.name}': check")
    if check is event.check:
        return event, ()
    return Event(check, check_rate=event.check_rate, name=event.name, event_id=event.id, **event.options()), python_path


def _event_dict(event: Event) -> dict[str, Any]:
    try:
        return event.to_dict()
    except SugarError as exc:
        raise InvalidRecipe(str(exc)) from exc


def guard_against_child_bringup() -> None:
    """Refuse to bring a system up inside a process that imported the recipe by path."""
    if os.environ.get(CHILD_ENV):
        raise ChildOfRecipe("this recipe was imported by a component process and brings a system up at import: "
                            'guard the bring-up under `if __name__ == "__main__":`')


# --- the parameters ------------------------------------------------------------------------------------
def _json(data: Any, what: str) -> str:
    return J.dumps(data, what)


def _action_dict(action: Action, where: str) -> dict[str, Any]:
    """The action's JSON; a component method's positional arguments bound to their names here, where the
    method is known (the Monitor that loads the reference cannot name them)."""
    try:
        if action.kind is ActionKind.COMPONENT:
            action = as_kwargs(action)
        return action.to_dict()
    except SugarError as exc:
        raise InvalidRecipe(f"{where}: {exc}") from exc


def _functions(actions: Iterable[Action]) -> list[str]:
    return sorted({a.name for a in actions if a.kind is ActionKind.FUNCTION})


def _component_params(component: BaseComponent) -> ProcessParams:
    name = component.component_name
    ref, python_path = class_ref(type(component), name)
    fallbacks = component.fallbacks
    for action in fallbacks.actions():
        if action.kind is ActionKind.COMPONENT and action.component != name:
            raise InvalidRecipe(f"component '{name}': fallback action '{action.label}' is a method of component "
                                f"'{action.component}'; a fallback runs in its own component: use a method of "
                                f"'{name}' (or an event action)")
    try:
        fallbacks_json = _json(fallbacks.to_dict(), f"component '{name}' fallbacks")
    except SugarError as exc:
        raise InvalidRecipe(f"component '{name}' fallbacks: {exc}") from exc
    params = {
        "component_class": ref,
        "config": _json(component.config.to_dict(), f"component '{name}' config"),
        "inputs": _json([t.to_dict() for t in component.inputs], f"component '{name}' inputs"),
        "outputs": _json([t.to_dict() for t in component.outputs], f"component '{name}' outputs"),
        "fallbacks": fallbacks_json,
        "allowed_functions": _json(_functions(fallbacks.actions()), f"component '{name}' allowed_functions"),
    }
    return ProcessParams(name, params, python_path)


def check_components(components: Sequence[Any]) -> None:
    """Each is a BaseComponent, and no two share a name (nor the Monitor's)."""
    seen: set[str] = set()
    for component in components:
        if not isinstance(component, BaseComponent):
            raise InvalidRecipe(f"components must be BaseComponent instances, got {component!r:.80}")
        name = component.component_name
        if name in seen:
            raise InvalidRecipe(f"component '{name}' is added twice (node names must be unique)")
        if name == MONITOR_NODE:
            raise InvalidRecipe(f"component '{name}' has the name of the Monitor node; rename it")
        seen.add(name)


def check_actions(pairs: Sequence[tuple[Event, list[Action]]], names: Mapping[str, BaseComponent]) -> None:
    """Every component-method action names a component of the recipe and a @component_action of it (what the
    threaded mode's binding refuses, refused in both modes), and every ``respawn`` a component of the recipe
    (a lifecycle built-in may name any lifecycle node of the graph). `names`: the components by name."""
    from ros_sugar.utils.component_action import find_component_action

    known = ", ".join(sorted(names)) or "none"
    for event, actions in pairs:
        for action in actions:
            if action.kind is ActionKind.COMPONENT and action.component not in names:
                raise InvalidRecipe(f"event '{event.name}': action '{action.label}' is a method of component "
                                    f"'{action.component}', which is not added to the launcher; components: {known}")
            if action.kind is ActionKind.COMPONENT and action.component is not None \
                    and find_component_action(type(names[action.component]), action.name) is None:
                raise InvalidRecipe(f"event '{event.name}': action '{action.label}': component '{action.component}' "
                                    f"has no @component_action '{action.name}' (decorate the method with "
                                    "@component_action to make it an action)")
            target = action.kwargs.get("component")
            if action.kind is ActionKind.BUILTIN and action.name == "respawn" and target not in names:
                raise InvalidRecipe(f"event '{event.name}': action 'respawn' names component {target!r}, which is "
                                    f"not added to the launcher (only its processes can be respawned); components: "
                                    f"{known}")


def recipe_params(components: Sequence[BaseComponent], events_actions: Sequence[tuple[Event, list[Action]]],
                  *, options: MonitorOptions | None = None) -> RecipeParams:
    """The parameters of every process of a recipe, or `InvalidRecipe` before anything starts."""
    check_components(components)
    pairs = merge_events_actions(events_actions)
    check_actions(pairs, {c.component_name: c for c in components})
    python_path: list[str] = []
    loaded: list[tuple[Event, list[Action]]] = []
    for event, acts in pairs:
        event, dirs = _check_by_path(event)
        python_path.extend(d for d in dirs if d not in python_path)
        loaded.append((event, []))
        for action in acts:
            action, dirs = by_path(action, f"event '{event.name}'")
            loaded[-1][1].append(action)
            python_path.extend(d for d in dirs if d not in python_path)
    pairs = loaded
    events = [_event_dict(event) for event, _ in pairs]
    checks = [event.check for event, _ in pairs if event.check is not None]
    actions = {event.id: [_action_dict(a, f"event '{event.name}'") for a in acts] for event, acts in pairs}
    monitor = {
        "events": _json(events, "monitor events"),
        "actions": _json(actions, "monitor actions"),
        "allowed_functions": _json(_functions([*(a for _, acts in pairs for a in acts), *checks]),
                                   "monitor allowed_functions"),
        "components": _json({c.component_name: {"heartbeat_timeout": c.config.heartbeat_timeout}
                             for c in components}, "monitor components"),
    }
    monitor.update((options or MonitorOptions()).to_params())
    return RecipeParams(ProcessParams(MONITOR_NODE, monitor, tuple(python_path)),
                        tuple(_component_params(c) for c in components))


# --- params files ------------------------------------------------------------------------------------
def _quoted(text: str) -> str:
    """`text` as a YAML double-quoted scalar, ASCII only: JSON's string syntax for quotes, backslashes and
    control characters, and YAML's own ``\\uXXXX``/``\\UXXXXXXXX`` for the rest (no surrogate pairs,
    which libyaml refuses)."""
    quoted = json.dumps(text, ensure_ascii=False)
    return "".join(c if ord(c) < 0x80 else f"\\u{ord(c):04x}" if ord(c) <= 0xFFFF else f"\\U{ord(c):08x}"
                   for c in quoted)


def node_key(node: str, namespace: str = "") -> str:
    """The fully qualified node name a params file addresses: ``/ns/node``."""
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    return f"{ns}/{node}"


def params_file_text(node: str, params: Mapping[str, str], namespace: str = "") -> str:
    """A ``--params-file`` YAML giving `params` (name -> string) to node `node` in `namespace`."""
    lines = [f"{node_key(node, namespace)}:", "  ros__parameters:"]  # a node name needs no quoting
    lines += [f"    {name}: {_quoted(value)}" for name, value in params.items()]
    return "\n".join(lines) + "\n"


def write_params_file(path: str | os.PathLike[str], node: str, params: Mapping[str, str],
                      namespace: str = "") -> Path:
    """Write `params_file_text` to `path` (UTF-8); return the path."""
    target = Path(path)
    target.write_text(params_file_text(node, params, namespace), encoding="utf-8")
    return target
