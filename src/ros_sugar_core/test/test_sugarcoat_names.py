"""Sugarcoat's spellings: read-only views on Condition, NONE on a leaf, Event over a list of topics."""

from __future__ import annotations

import json
import operator

import attrs
import pytest
from std_msgs.msg import Float32 as RosFloat32
from std_msgs.msg import String as RosString

from ros_sugar.core import Condition, ConditionLogicOp, Event, TopicCache
from ros_sugar.errors import InvalidCondition, InvalidEventOption, InvalidType, SerializationError
from ros_sugar.io import Topic
from ros_sugar.io.supported_types import Float32, Odometry, String

battery = Topic(name="/battery_level", msg_type=Float32)
mode = Topic(name="/mode", msg_type=String)
odom = Topic(name="/odom", msg_type=Odometry)


@pytest.mark.parametrize(("cond", "func"), [
    (battery.msg.data < 10.0, operator.lt), (battery.msg.data <= 1, operator.le), (battery.msg.data > 1, operator.gt),
    (battery.msg.data >= 1, operator.ge), (battery.msg.data == 1, operator.eq), (battery.msg.data != 1, operator.ne),
])
def test_leaf_views_use_the_seeds_names(cond: Condition, func: object) -> None:
    """topic_name, attribute_path (a list), operator_func (the callable), ref_value, logic_operator NONE."""
    assert cond.topic_name == "/battery_level"
    assert cond.attribute_path == ["data"]
    assert cond.operator_func is func
    assert cond.ref_value == cond.ref
    assert cond.logic_operator is ConditionLogicOp.NONE
    assert cond.sub_conditions == []


def test_nested_path_and_list_reference_views() -> None:
    """attribute_path walks nested fields; ref_value of a choice list is a list."""
    cond = odom.msg.pose.pose.position.x.is_in([1.0, 2.0])
    assert cond.attribute_path == ["pose", "pose", "position", "x"]
    assert cond.ref_value == [1.0, 2.0]


def test_composite_views() -> None:
    """A composite has logic_operator AND/OR/NOT, sub_conditions as a list, and no leaf fields."""
    a, b = battery.msg.data < 10, mode.msg.data == "auto"
    for cond, logic, parts in (((a & b), ConditionLogicOp.AND, [a, b]), ((a | b), ConditionLogicOp.OR, [a, b]),
                               (~a, ConditionLogicOp.NOT, [a])):
        assert cond.logic_operator is logic and cond.sub_conditions == parts
        assert cond.topic_name is None and cond.operator_func is None and cond.attribute_path == []


def test_views_are_read_only() -> None:
    """The views cannot be assigned, and changing the returned list changes nothing."""
    cond = battery.msg.data < 10
    with pytest.raises(AttributeError):
        cond.topic_name = "/other"  # type: ignore[misc]
    with pytest.raises(attrs.exceptions.FrozenInstanceError):
        cond.path = ("x",)  # type: ignore[misc]
    cond.attribute_path.append("x")
    assert cond.attribute_path == ["data"]


def test_none_is_never_a_composite_logic() -> None:
    """ConditionLogicOp.NONE marks leaves: compose refuses it, and JSON refuses "none"."""
    a, b = battery.msg.data < 10, battery.msg.data > 1
    with pytest.raises(InvalidCondition, match="AND, OR or NOT"):
        Condition.compose(ConditionLogicOp.NONE, (a, b))
    with pytest.raises(InvalidCondition, match="marks a leaf"):
        Condition(logic=ConditionLogicOp.NONE, conditions=(a, b))
    data = json.loads((a & b).to_json())
    data["tree"]["logic"] = "none"
    with pytest.raises(SerializationError, match="unknown logic 'none'; expected and, or, not"):
        Condition.from_dict(data)


def test_event_over_several_topics_fires_once_all_have_fresh_data() -> None:
    """Event([a, b]) is OnAny over both: TRUE only when each topic has fresh data."""
    event = Event([battery, mode])
    assert set(event.topics) == {"/battery_level", "/mode"}
    cache = TopicCache(clock=lambda: 0.0)
    cache.put("/battery_level", RosFloat32(data=1.0))
    assert event.evaluate(cache) is False
    cache.put("/mode", RosString(data="x"))
    assert event.evaluate(cache) is True
    assert event.evaluate(cache, now=5.0) is False  # both stale after their data_timeout


def test_event_over_several_topics_round_trips() -> None:
    """Event([a, b]) survives JSON, one topic in a list is Event(topic)."""
    event = Event([battery, mode], name="both_alive")
    restored = Event.from_json(event.to_json())
    assert restored.condition == event.condition and restored.name == "both_alive"
    assert Event([battery]).condition == Event(battery).condition


@pytest.mark.parametrize(("arg", "error"), [([], InvalidType), ([battery, "x"], InvalidType),
                                            ([battery, battery], InvalidEventOption)])
def test_bad_topic_lists_are_refused(arg: list[object], error: type) -> None:
    """An empty list, a non-Topic or a repeated topic is refused."""
    with pytest.raises(error):
        Event(arg)  # type: ignore[arg-type]
