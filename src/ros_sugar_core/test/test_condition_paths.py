"""topic.msg paths: validated at construction, nested, indexed; errors name the bad step."""

from __future__ import annotations

import pytest
from _truth import truth
from nav_msgs.msg import Odometry as RosOdometry
from sensor_msgs.msg import LaserScan as RosLaserScan

from ros_sugar.core import Condition
from ros_sugar.io import Topic
from ros_sugar.io.supported_types import Float32, LaserScan, Odometry

odom = Topic(name="/odom", msg_type=Odometry)
scan = Topic(name="/scan", msg_type=LaserScan)
battery = Topic(name="/battery_level", msg_type=Float32)


def test_nested_path_reads_the_nested_field() -> None:
    """odom.msg.pose.pose.position.x > 5.0 reads that field of the message."""
    cond = odom.msg.pose.pose.position.x > 5.0
    assert cond.path == ("pose", "pose", "position", "x")
    msg = RosOdometry()
    msg.pose.pose.position.x = 6.0
    assert truth(cond, {"/odom": msg}) is True
    msg.pose.pose.position.x = 4.0
    assert truth(cond, {"/odom": msg}) is False


def test_unknown_field_names_the_step_and_the_valid_fields() -> None:
    """A typo fails at once with the bad step and the fields that exist."""
    with pytest.raises(AttributeError) as err:
        _ = odom.msg.pose.pose.positon
    text = str(err.value)
    assert "'/odom.pose.pose.positon'" in text and "no field 'positon'" in text
    assert "position, orientation" in text


def test_attribute_on_a_scalar_is_refused() -> None:
    """A step past a scalar field says the field is not a message."""
    with pytest.raises(AttributeError, match="float has no field 'value': it is not a message"):
        _ = battery.msg.data.value


def test_index_on_scalar_and_non_int_index_are_refused() -> None:
    """Indexing needs a sequence and an int."""
    with pytest.raises(TypeError, match="not a sequence"):
        _ = battery.msg.data[0]
    with pytest.raises(TypeError, match="int index"):
        _ = scan.msg.ranges[1.0]  # type: ignore[index]
    with pytest.raises(AttributeError, match="no field '0'"):
        _ = scan.msg.ranges["0"]


def test_string_index_reaches_a_field_shadowed_by_a_builder_method() -> None:
    """msg["name"] is the field `name`, and dunder names are never message fields."""
    assert (odom.msg["pose"]["pose"].position.x > 1).path == ("pose", "pose", "position", "x")
    with pytest.raises(AttributeError, match="no field '__class__'"):
        _ = odom.msg["__class__"]


def test_fixed_array_index_is_checked_against_its_size() -> None:
    """float64[36] covariance accepts [35] and [-36], refuses [36]."""
    assert (odom.msg.pose.covariance[35] > 0).path[-1] == 35
    _ = odom.msg.pose.covariance[-36]
    with pytest.raises(IndexError, match=r"\[36\] out of range for double\[36\]"):
        _ = odom.msg.pose.covariance[36]


def test_indexed_sequence_element_and_out_of_range_at_run_time_is_unknown() -> None:
    """ranges[2] < 1.0 reads element 2; a shorter message makes the leaf UNKNOWN, not an error."""
    cond = scan.msg.ranges[2] < 1.0
    assert truth(cond, {"/scan": RosLaserScan(ranges=[5.0, 5.0, 0.5])}) is True
    assert truth(cond, {"/scan": RosLaserScan(ranges=[5.0])}) is None
    assert truth(~cond, {"/scan": RosLaserScan(ranges=[5.0])}) is None


def test_numpy_array_element_gives_a_real_bool() -> None:
    """covariance (a numpy array) element comparisons evaluate to True/False, not numpy.bool_."""
    msg = RosOdometry()
    msg.pose.covariance[0] = 2.0
    assert truth(odom.msg.pose.covariance[0] > 1.0, {"/odom": msg}) is True
    assert truth(odom.msg.pose.covariance[1] > 1.0, {"/odom": msg}) is False


def test_whole_message_or_sub_message_cannot_be_compared() -> None:
    """Comparing a message (not a field) is an InvalidCondition."""
    with pytest.raises(ValueError, match="whole message"):
        _ = odom.msg.pose.pose.position == 1.0


def test_builder_refuses_truthiness_and_in() -> None:
    """A bare field in `if` or `in` is a TypeError with a hint."""
    with pytest.raises(TypeError, match="compare it"):
        bool(battery.msg.data)
    with pytest.raises(TypeError, match="is_in"):
        _ = 1.0 in battery.msg.data


def test_read_returns_the_field_value() -> None:
    """A builder reads its path from a message (used to fill action arguments)."""
    msg = RosOdometry()
    msg.pose.pose.position.y = 3.5
    assert odom.msg.pose.pose.position.y.read(msg) == 3.5


def test_condition_is_immutable() -> None:
    """Conditions are values: attributes cannot be reassigned."""
    cond = battery.msg.data < 10
    with pytest.raises(AttributeError):
        cond.ref = 3  # type: ignore[misc]
    assert cond == (battery.msg.data < 10.0)
    assert isinstance(cond, Condition)
