"""EventIndex: a topic maps to exactly the events that read it."""

from __future__ import annotations

import pytest

from ros_sugar.core import Event, EventIndex
from ros_sugar.errors import InvalidCondition
from ros_sugar.io import Topic
from ros_sugar.io.supported_types import Float32, Int32, LaserScan


def test_events_are_indexed_by_every_topic_they_read() -> None:
    """An event over two topics is found from both; unrelated topics find nothing."""
    battery = Topic(name="/battery_level", msg_type=Float32)
    scan = Topic(name="/scan", msg_type=LaserScan)
    low = Event(battery.msg.data < 10, name="low")
    both = Event((battery.msg.data < 5) & (scan.msg.ranges[0] < 0.3), name="both")
    alive = Event(scan, name="alive")
    index = EventIndex([low, both, alive])
    assert index.events_for("/battery_level") == (low, both)
    assert index.events_for("/scan") == (both, alive)
    assert index.events_for("/other") == ()
    assert set(index.topics) == {"/battery_level", "/scan"}
    assert len(index) == 3


def test_conflicting_types_for_one_topic_are_refused() -> None:
    """Two events reading one topic name as two types is an error naming both types."""
    a = Event(Topic(name="/x", msg_type=Float32).msg.data < 1, name="a")
    b = Event(Topic(name="/x", msg_type=Int32).msg.data < 1, name="b")
    with pytest.raises(InvalidCondition, match=r"std_msgs/msg/Int32.*std_msgs/msg/Float32"):
        EventIndex([a, b])


def test_an_event_is_indexed_once() -> None:
    """Adding the same event twice is refused."""
    event = Event(Topic(name="/x", msg_type=Float32).msg.data < 1, name="a")
    index = EventIndex([event])
    with pytest.raises(InvalidCondition, match="already indexed"):
        index.add(event)
