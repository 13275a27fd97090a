"""Evaluate a condition with both evaluators (compiled and tree-walking); they must agree."""

from __future__ import annotations

from typing import Any

from ros_sugar.core import Condition, TopicCache
from ros_sugar.core._compiler import compile_condition


def truth(cond: Condition, cache: dict[str, Any] | TopicCache, now: float | None = None) -> bool | None:
    if isinstance(cache, TopicCache):
        at = cache.clock() if now is None else now
        msgs, times = cache.messages, cache.received
    else:
        at, msgs, times = 0.0, cache, None
    compiled = compile_condition(cond)(msgs, times, at)
    walked = cond.interpret(msgs, times, at)
    assert compiled is walked, f"{cond}: compiled {compiled!r} != interpreted {walked!r}"
    assert cond.truth(cache, now) is compiled
    return compiled
