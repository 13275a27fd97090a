"""Sugar's limits: the same at construction (Python) and at load (JSON)."""

from __future__ import annotations

import math
import threading
from typing import Any

MAX_DEPTH = 32
"""Deepest condition tree (levels, a leaf is 1) and deepest action argument (nested lists/dicts)."""

MAX_JSON_CHARS = 1 << 20
"""Longest JSON text one object (an event, an action, fallbacks) is read from: 1 MiB."""

INT64_MIN, INT64_MAX = -(1 << 63), (1 << 63) - 1

MAX_SECONDS = threading.TIMEOUT_MAX
"""Longest duration or delay Sugar takes (about 292 years): the longest wait a thread can be told to do."""

MAX_QOS_DEPTH = (1 << 31) - 1
"""Deepest QoS history: rclpy hands ``depth`` to rmw through a C int (2**31 is a TypeError there)."""


def finite_real(value: Any) -> float | None:
    """`value` (an int or a float, not a bool) as a finite float, or None: NaN, infinities, an int
    beyond float64 (a 401-digit JSON integer), a bool or a str are no number of seconds."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    try:
        number = float(value)
    except OverflowError:
        return None
    return number if math.isfinite(number) else None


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
