"""Sugar's limits: the same at construction (Python) and at load (JSON)."""

from __future__ import annotations

from typing import Any

MAX_DEPTH = 32
"""Deepest condition tree (levels, a leaf is 1) and deepest action argument (nested lists/dicts)."""

MAX_JSON_CHARS = 1 << 20
"""Longest JSON text one object (an event, an action, fallbacks) is read from: 1 MiB."""

INT64_MIN, INT64_MAX = -(1 << 63), (1 << 63) - 1


def nesting_depth(value: Any) -> int:
    """Levels of lists, tuples and dicts in `value` (a scalar is 0), counted only up to MAX_DEPTH + 1.

    Iterative, so no value is too deep to measure.
    """
    deepest = 0
    stack: list[tuple[Any, int]] = [(value, 0)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, (list, tuple, dict)):
            depth += 1
            deepest = max(deepest, depth)
            if depth > MAX_DEPTH:
                return depth
            stack.extend((v, depth) for v in (item.values() if isinstance(item, dict) else item))
    return deepest
