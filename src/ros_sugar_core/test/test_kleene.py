"""Three-valued logic: missing and stale data are UNKNOWN, and AND/OR/NOT follow Kleene."""

from __future__ import annotations

import itertools
from typing import Any

import pytest
from _truth import truth
from std_msgs.msg import Float32 as RosFloat32

from ros_sugar.core import Condition, ConditionLogicOp, TopicCache
from ros_sugar.io import Topic
from ros_sugar.io.supported_types import Float32

a_topic = Topic(name="/a", msg_type=Float32, data_timeout=1.0)
b_topic = Topic(name="/b", msg_type=Float32, data_timeout=None)
A = a_topic.msg.data > 0
B = b_topic.msg.data > 0

# /a and /b hold 1.0 (TRUE), -1.0 (FALSE) or nothing (UNKNOWN)
STATES: dict[bool | None, Any] = {True: RosFloat32(data=1.0), False: RosFloat32(data=-1.0), None: None}


def _cache(a: bool | None, b: bool | None) -> dict[str, Any]:
    return {name: STATES[v] for name, v in (("/a", a), ("/b", b)) if STATES[v] is not None}


def k_and(x: bool | None, y: bool | None) -> bool | None:
    if x is False or y is False:
        return False
    return None if x is None or y is None else True


def k_or(x: bool | None, y: bool | None) -> bool | None:
    if x is True or y is True:
        return True
    return None if x is None or y is None else False


VALUES = [True, False, None]


@pytest.mark.parametrize(("a", "b"), list(itertools.product(VALUES, VALUES)))
def test_kleene_truth_tables(a: bool | None, b: bool | None) -> None:
    """AND, OR and NOT over TRUE/FALSE/UNKNOWN give Kleene's tables; evaluate() is True only for TRUE."""
    cache = _cache(a, b)
    assert truth(A & B, cache) is k_and(a, b)
    assert truth(A | B, cache) is k_or(a, b)
    assert truth(~A, cache) is (None if a is None else not a)
    assert truth(~(A & B), cache) is (None if k_and(a, b) is None else not k_and(a, b))
    assert (A | B).evaluate(cache) is (k_or(a, b) is True)


def test_not_over_missing_data_is_unknown_not_true() -> None:
    """~(x < 10) with no message at all does not fire: UNKNOWN, not TRUE."""
    cond = ~(a_topic.msg.data < 10)
    assert truth(cond, {}) is None
    assert cond.evaluate({}) is False


def test_stale_data_is_unknown_and_fresh_data_counts_again() -> None:
    """A message older than the topic's data_timeout reads UNKNOWN; a new message restores it."""
    now = [100.0]
    cache = TopicCache(clock=lambda: now[0])
    cache.put("/a", RosFloat32(data=1.0))
    assert truth(A, cache) is True
    now[0] = 101.0  # exactly data_timeout old: still fresh
    assert truth(A, cache) is True
    now[0] = 101.01
    assert truth(A, cache) is None
    assert truth(~A, cache) is None
    cache.put("/a", RosFloat32(data=1.0))
    assert truth(A, cache) is True


def test_each_topic_honours_its_own_timeout() -> None:
    """In one condition, /a (1 s) goes stale while /b (never stale) does not."""
    cache = TopicCache(clock=lambda: 0.0)
    cache.put("/a", RosFloat32(data=1.0), received_at=0.0)
    cache.put("/b", RosFloat32(data=1.0), received_at=0.0)
    assert truth(A & B, cache, now=5.0) is None
    assert truth(A | B, cache, now=5.0) is True
    assert truth(B, cache, now=1e9) is True


def test_plain_mapping_treats_entries_as_fresh() -> None:
    """A plain dict has no arrival times: every entry counts as fresh."""
    assert truth(A, {"/a": RosFloat32(data=1.0)}) is True


def test_nary_and_short_circuits_on_false() -> None:
    """A False part decides AND without reading the parts after it."""
    cond: Condition = A & B & (a_topic.msg.data < 100)
    assert len(cond.conditions) == 3  # flattened
    assert truth(cond, {"/a": RosFloat32(data=-1.0)}) is False


def test_condition_cannot_be_used_as_bool() -> None:
    """`and`, `or`, `if` and chained comparisons fail loudly with a hint."""
    with pytest.raises(TypeError, match=r"& \| ~"):
        _ = A and B
    with pytest.raises(TypeError, match=r"\(x > 0\) & \(x < 5\)"):
        _ = 0 < a_topic.msg.data < 5
    with pytest.raises(TypeError, match="cannot combine"):
        Condition.compose(ConditionLogicOp.AND, (A, "x"))  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        _ = A & 1
