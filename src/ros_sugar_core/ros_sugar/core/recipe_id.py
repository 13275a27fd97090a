"""Which recipe a status, an announcement or a request comes from: the Launcher's recipe id; no ROS.

Each `Launcher` run draws a recipe id (8 hex digits, `new_recipe_id`) and gives it to every process
it starts (``SUGAR_RECIPE_ID``, `RECIPE_ENV`). Two recipes that share a namespace (the same node
names on one domain) then keep apart where messages are concerned:

- a process instance id the Launcher makes ends in ``@<recipe id>`` (`instance_id`), so a Monitor
  counts the heartbeats and the ``sugar/started`` announcements of its own recipe's processes only
  (`of_recipe`);
- a request to the Launcher (``sugar/respawn``, ``sugar/shutdown``) from a node of a recipe is
  tagged ``"<text> @<recipe id>"`` (`tagged`); a Launcher ignores a request tagged by another
  recipe (`split_tag`); an untagged request (``ros2 topic pub``, a test) is anyone's and is served.
  A node's recipe (`recipe_of`): its ``sugar_recipe_id`` (a Monitor's), else the recipe whose Launcher
  made its rclpy Context (threaded mode: `register`), else ``SUGAR_RECIPE_ID``.

What no id can separate is a service name: a request to ``/ns/worker/execute_method`` reaches every
server of that name. That is why a second recipe in the same namespace is warned about loudly.
"""

from __future__ import annotations

import os
import re
import secrets
import threading
import weakref
from typing import Any

RECIPE_ENV = "SUGAR_RECIPE_ID"  # set by the Launcher for each process it starts
_TAG = re.compile(r"(?P<text>.*) @(?P<recipe>[0-9a-f]{8})", re.DOTALL)  # fullmatch

__all__ = ["RECIPE_ENV", "env_recipe_id", "instance_id", "new_recipe_id", "of_recipe", "recipe_of", "register",
           "split_tag", "tagged"]

_contexts: weakref.WeakKeyDictionary[Any, str] = weakref.WeakKeyDictionary()  # rclpy Context -> recipe id
_contexts_lock = threading.Lock()


def new_recipe_id() -> str:
    """A fresh recipe id: 8 hex digits."""
    return secrets.token_hex(4)


def env_recipe_id() -> str:
    """The recipe id of this process (``SUGAR_RECIPE_ID``, set by the Launcher that started it), or ""."""
    value = os.environ.get(RECIPE_ENV, "")
    return value if _TAG.fullmatch(f"x @{value}") else ""


def register(context: Any, recipe: str) -> None:
    """The nodes of rclpy `context` belong to recipe `recipe` (a threaded Launcher's contexts)."""
    with _contexts_lock:
        _contexts[context] = recipe


def recipe_of(node: Any) -> str:
    """The recipe id of `node` (see the module doc), or "" when it belongs to none known."""
    own = getattr(node, "sugar_recipe_id", "")
    if isinstance(own, str) and own:
        return own
    with _contexts_lock:
        known = _contexts.get(getattr(node, "context", None)) if getattr(node, "context", None) is not None else None
    return known or env_recipe_id()


def instance_id(name: str, start: int, recipe: str) -> str:
    """The id of start number `start` of process `name` of recipe `recipe`: ``<name>-<start>-<hex>@<recipe>``."""
    return f"{name}-{start}-{secrets.token_hex(4)}@{recipe}"


def of_recipe(instance: str, recipe: str) -> bool:
    """Whether process instance `instance` was started by recipe `recipe` (any instance, without a recipe)."""
    return not recipe or instance.endswith(f"@{recipe}")


def tagged(text: str, recipe: str) -> str:
    """`text` as a request of recipe `recipe` (unchanged without one)."""
    return f"{text} @{recipe}" if recipe else text


def split_tag(data: str) -> tuple[str, str]:
    """(the request's text, the recipe id it is tagged with, or "")."""
    match = _TAG.fullmatch(data)
    return (match["text"], match["recipe"]) if match else (data, "")
