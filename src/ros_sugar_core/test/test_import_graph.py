"""The import graph of the product packages: no cycle, and the layer rules below hold.

Layer rules (a module may import from the layers under it, never from one above):

1. ``ros_sugar.io`` (topics, fields, message types and their JSON) imports nothing from
   ``ros_sugar.core``, ``ros_sugar.actions``, ``ros_sugar.utils`` or ``ros_sugar.testing``.
2. ``ros_sugar.core`` (conditions, events, actions, fallbacks, the component) imports nothing
   from ``ros_sugar.actions`` or ``ros_sugar.testing``: the built-ins register themselves in
   ``ros_sugar.core.builtin_registry`` when ``ros_sugar.actions`` is imported (the package's
   ``__init__`` does it), and JSON loading looks them up there.
3. ``ros_sugar`` imports nothing from ``ros_sugar_monitor`` or ``ros_sugar_examples``.
4. ``ros_sugar_monitor`` imports nothing from ``ros_sugar_examples``.
5. Inside ``ros_sugar_monitor``, the Monitor's modules (``monitor``, ``_routing``, ``health``,
   ``health_episodes``, ``event_polling``, ``recording``, ``monitor_options``, ``_monitor_params``,
   ``partition``, ``event_states``) import nothing of the Launcher's (``launcher``, ``recipe``,
   ``recipe_params``, ``recipe_hosts``, ``run_common``, ``run_threaded``, ``run_processes``,
   ``run_remote``, ``processes``, ``host_agent``, ``host_requests``): the Monitor runs without a Launcher.
6. ``ros_sugar_examples`` may import anything.

The graph is read from the sources with `ast`, nothing is imported: every ``import`` and
``from ... import`` counts, at module level or inside a function, except those under
``if TYPE_CHECKING:`` (never run). ``from pkg import name`` is an edge to ``pkg.name`` when
that is a module, else to ``pkg``. A module's parent packages, which Python imports first, are
not edges (a package's ``__init__`` importing its own modules is no cycle).
"""

from __future__ import annotations

import ast
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2]
PACKAGES = {
    "ros_sugar": SRC / "ros_sugar_core" / "ros_sugar",
    "ros_sugar_monitor": SRC / "ros_sugar_monitor" / "ros_sugar_monitor",
    "ros_sugar_examples": SRC / "ros_sugar_examples" / "ros_sugar_examples",
}
# (importer, imported, rule): no module under `importer` imports a module under `imported`
LAYER_RULES = [
    *(("ros_sugar.io", above, 1) for above in
      ("ros_sugar.core", "ros_sugar.actions", "ros_sugar.utils", "ros_sugar.testing")),
    *(("ros_sugar.core", above, 2) for above in ("ros_sugar.actions", "ros_sugar.testing")),
    *(("ros_sugar", above, 3) for above in ("ros_sugar_monitor", "ros_sugar_examples")),
    ("ros_sugar_monitor", "ros_sugar_examples", 4),
    *((f"ros_sugar_monitor.{low}", f"ros_sugar_monitor.{high}", 5)
      for low in ("monitor", "_routing", "health", "health_episodes", "event_polling", "recording",
                  "monitor_options", "_monitor_params", "partition", "event_states", "_monitor_health",
                  "monitor_topics", "_inline", "_wake_timer", "_trace_values")
      for high in ("launcher", "recipe", "recipe_params", "recipe_hosts", "run_common", "run_threaded",
                   "run_processes", "run_remote", "processes", "host_agent", "host_requests")),
]


def _modules() -> dict[str, Path]:
    found: dict[str, Path] = {}
    for package, root in PACKAGES.items():
        for path in sorted(root.rglob("*.py")):
            parts = [package, *path.relative_to(root).with_suffix("").parts]
            if parts[-1] == "__init__":
                parts.pop()
            found[".".join(parts)] = path
    return found


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or \
        (isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _import_nodes(node: ast.AST) -> Iterator[ast.Import | ast.ImportFrom]:
    for child in ast.iter_child_nodes(node):
        if isinstance(child, (ast.Import, ast.ImportFrom)):
            yield child
        elif isinstance(child, ast.If) and _is_type_checking(child.test):
            for other in child.orelse:
                yield from _import_nodes(ast.Module(body=[other], type_ignores=[]))
        else:
            yield from _import_nodes(child)


def _inside(name: str, modules: dict[str, Path]) -> str | None:
    """The deepest product module `name` names (``a.b.c`` imports ``a.b.c``), or None."""
    parts = name.split(".")
    while parts:
        if ".".join(parts) in modules:
            return ".".join(parts)
        parts.pop()
    return None


def import_graph() -> dict[str, set[str]]:
    modules = _modules()
    graph: dict[str, set[str]] = {name: set() for name in modules}
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for node in _import_nodes(ast.parse(path.read_text(), str(path))):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            else:
                base = package.split(".")
                base = base[:len(base) - node.level + 1] if node.level else []
                origin = ".".join([*base, *([node.module] if node.module else [])])
                targets = [f"{origin}.{a.name}" if f"{origin}.{a.name}" in modules else origin for a in node.names]
            for target in targets:
                module = _inside(target, modules)
                if module is not None and module != name:
                    graph[name].add(module)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[tuple[list[str], list[str]]]:
    """(its modules, one cycle through them) of each strongly connected component of more than one module."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                components.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return [(c, _cycle_in(graph, set(c))) for c in components]


def _cycle_in(graph: dict[str, set[str]], component: set[str]) -> list[str]:
    """A path start -> ... -> start inside one strongly connected component (breadth first)."""
    start = min(component)
    came: dict[str, str] = {}
    frontier = [start]
    while frontier:
        nxt = []
        for v in frontier:
            for w in sorted(graph[v] & component):
                if w == start:
                    path = [v]
                    while path[-1] != start:
                        path.append(came[path[-1]])
                    return [start, *reversed(path[:-1]), start] if len(path) > 1 else [start, v, start]
                if w not in came:
                    came[w] = v
                    nxt.append(w)
        frontier = nxt
    raise AssertionError("not a strongly connected component")


def _under(module: str, prefix: str) -> bool:
    return module == prefix or module.startswith(prefix + ".")


def test_the_graph_sees_every_package_and_function_level_imports() -> None:
    graph = import_graph()
    assert {m.split(".")[0] for m in graph} == set(PACKAGES)
    # a function-level import (Action.to_dict's `from . import action_json`) is an edge
    assert "ros_sugar.core.action_json" in graph["ros_sugar.core.action"]


def test_no_import_cycle() -> None:
    found = cycles(import_graph())
    assert not found, "import cycles (counting imports inside functions):\n" + \
        "\n".join(f"  {' -> '.join(cycle)}  (a circle of: {', '.join(members)})" for members, cycle in found)


def broken_rules(graph: dict[str, set[str]]) -> list[str]:
    return [f"rule {rule}: {a} imports {b}" for importer, imported, rule in LAYER_RULES
            for a in sorted(graph) if _under(a, importer) for b in sorted(graph[a]) if _under(b, imported)]


def test_layer_rules() -> None:
    broken = broken_rules(import_graph())
    assert not broken, "layer rules broken (see this test's docstring):\n" + "\n".join("  " + b for b in broken)


def test_cycles_and_rules_are_found() -> None:
    graph = {"a": {"b", "d"}, "b": {"c"}, "c": {"a"}, "d": set(), "e": {"a", "f"}, "f": {"e"}}
    assert cycles(graph) == [(["a", "b", "c"], ["a", "b", "c", "a"]), (["e", "f"], ["e", "f", "e"])]
    assert cycles({"a": {"b"}, "b": set()}) == []
    assert broken_rules({"ros_sugar.core.action_json": {"ros_sugar.actions", "ros_sugar.core.action"},
                         "ros_sugar.io.topic": {"ros_sugar.core.condition"}, "ros_sugar.actions": {"ros_sugar.core"},
                         "ros_sugar_examples.demo": {"ros_sugar_monitor", "ros_sugar.actions"}}) == [
        "rule 1: ros_sugar.io.topic imports ros_sugar.core.condition",
        "rule 2: ros_sugar.core.action_json imports ros_sugar.actions"]


FIRST_IMPORT = """
import {first}
from ros_sugar.core.action import Action
from ros_sugar.io.topic import Topic
log = Action.from_dict({{"schema": "ros_sugar/action", "version": 1, "kind": "builtin", "name": "log",
                        "args": [], "kwargs": {{"msg": "hi"}}}})
topic = Topic(name="/x", msg_type="std_msgs/msg/Float32")
print(log.label, (topic.msg.data < 1.0).operator, topic.any().operator)
"""


@pytest.mark.parametrize("first", ["ros_sugar.io.topic", "ros_sugar.core.action_json", "ros_sugar.core.condition"])
def test_each_layer_is_plugged_in_whatever_module_is_imported_first(first: str) -> None:
    """The built-ins (JSON loading finds them) and the condition builders (topic.msg, topic.any()) are plugged into
    the layers below by importing the package, whichever of its modules a process imports first."""
    out = subprocess.run([sys.executable, "-c", FIRST_IMPORT.format(first=first)], capture_output=True, text=True,
                         timeout=60, check=False)
    assert out.returncode == 0 and out.stdout.split() == ["log", "lt", "any"], out.stdout + out.stderr
