"""ROS names (topics, services, nodes) checked by the rules rcl and rmw apply, without rclpy.

The event language must import no rclpy (a Topic is built and checked anywhere), so these
mirror ``rcl_validate_topic_name``, ``rmw_validate_full_topic_name`` and
``rmw_validate_node_name``; ``test_names.py`` holds them to rclpy's own validators. Each
function returns why `name` is refused, or None when ROS takes it.
"""

from __future__ import annotations

import string
from typing import Any

_ALNUM = frozenset(string.ascii_letters + string.digits)
_NAME_CHARS = _ALNUM | {"_"}
SUBSTITUTIONS = frozenset({"node", "ns", "namespace"})
"""The substitutions rcl expands in a topic name (``{node}``); any other fails at expansion."""

MAX_TOPIC_NAME_LENGTH = 255 - 8
"""Longest fully qualified topic or service name (``RMW_TOPIC_MAX_NAME_LENGTH``)."""

MAX_NODE_NAME_LENGTH = 255
"""Longest node name (``RMW_NODE_NAME_MAX_NAME_LENGTH``)."""


def topic_name_error(name: Any) -> str | None:
    """Why ROS refuses `name` as a topic or service name (relative, ``~/private`` or absolute), or None.

    The rules of ``rcl_validate_topic_name`` (ASCII letters, digits, ``_`` and ``/``; no token
    starting with a digit; ``~`` only first; balanced ``{}`` holding a name), plus what the
    expanded name must satisfy whatever the node: a known substitution, no ``//``, and a plain
    name's fully qualified form at most `MAX_TOPIC_NAME_LENGTH` characters.
    """
    if not isinstance(name, str):
        return f"a name is a str, got {type(name).__name__}"
    if not name:
        return "it is empty"
    if name[-1] == "/":
        return "it ends with '/'"
    if name[0].isdigit():
        return "it starts with a digit"
    opening: int | None = None
    for i, char in enumerate(name):
        if char in _NAME_CHARS:
            if opening is not None and char.isdigit() and i == opening + 1:
                return f"substitution at [{opening}] starts with a digit"
        elif char == "/":
            if opening is not None:
                return f"'/' at [{i}] inside a substitution"
        elif char == "~":
            if i != 0:
                return f"'~' at [{i}]: a tilde may only be the first character"
        elif char == "{":
            if opening is not None:
                return f"'{{' at [{i}] inside a substitution"
            opening = i
        elif char == "}":
            if opening is None:
                return f"unmatched '}}' at [{i}]"
            substitution = name[opening + 1:i]
            if substitution not in SUBSTITUTIONS:
                return f"unknown substitution {{{substitution}}} (known: {', '.join(sorted(SUBSTITUTIONS))})"
            opening = None
        else:
            return f"character {char!r} at [{i}] (only ASCII letters, digits, '_' and '/', '~' first, {{}})"
    if opening is not None:
        return f"unmatched '{{' at [{opening}]"
    for i, char in enumerate(name[:-1]):
        if char == "/" and name[i + 1].isdigit():
            return f"token at [{i + 1}] starts with a digit"
    if name[0] == "~" and len(name) > 1 and name[1] != "/":
        return "'~' is followed by '/' (a private name is '~/name')"
    if "//" in name:
        return f"repeated '/' at [{name.index('//')}]"
    if "~" not in name and "{" not in name:
        full = name if name.startswith("/") else f"/{name}"
        if len(full) > MAX_TOPIC_NAME_LENGTH:
            return f"{len(full)} characters fully qualified, more than {MAX_TOPIC_NAME_LENGTH}"
    return None


def node_name_error(name: Any) -> str | None:
    """Why ROS refuses `name` as a node name (``rmw_validate_node_name``), or None."""
    if not isinstance(name, str):
        return f"a node name is a str, got {type(name).__name__}"
    if not name:
        return "it is empty"
    bad = next((i for i, char in enumerate(name) if char not in _NAME_CHARS), None)
    if bad is not None:
        return f"character {name[bad]!r} at [{bad}] (only ASCII letters, digits and '_')"
    if name[0].isdigit():
        return "it starts with a digit"
    if len(name) > MAX_NODE_NAME_LENGTH:
        return f"{len(name)} characters, more than {MAX_NODE_NAME_LENGTH}"
    return None
