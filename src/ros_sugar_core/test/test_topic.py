"""Topic: message types in every accepted form, names, QoS and data_timeout validation."""

from __future__ import annotations

import pytest
from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy
from std_msgs.msg import Float32 as RosFloat32

from ros_sugar.errors import (
    InvalidQoS,
    InvalidTopic,
    InvalidType,
    SerializationError,
    SugarError,
    UnknownField,
    UnknownMessageType,
)
from ros_sugar.io import QoSConfig, Topic
from ros_sugar.io.supported_types import ComponentStatus, Float32, LaserScan, Odometry


@pytest.mark.parametrize("msg_type", [RosFloat32, Float32, "std_msgs/msg/Float32"])
def test_msg_type_accepts_class_wrapper_and_name(msg_type: object) -> None:
    """A ROS class, a wrapper and a pkg/msg/Type string all resolve to the same class."""
    assert Topic(name="/battery_level", msg_type=msg_type).msg_type is RosFloat32


def test_wrappers_resolve_to_their_ros_types() -> None:
    """Wrappers name real ROS types, Sugar's own ComponentStatus included."""
    assert Topic(name="/odom", msg_type=Odometry).type_name == "nav_msgs/msg/Odometry"
    assert Topic(name="/scan", msg_type=LaserScan).type_name == "sensor_msgs/msg/LaserScan"
    assert Topic(name="/a/status", msg_type=ComponentStatus).type_name == "ros_sugar_msgs/msg/ComponentStatus"


@pytest.mark.parametrize(("msg_type", "fragment"), [
    ("std_msgs/msg/Float33", "has no message 'Float33'"),
    ("os/msg/system", "not of the form"),
    ("os/msg/System", "no message package 'os'"),
    ("std_msgs.msg.Float32", "not of the form"),
    ("std_msgs/srv/Float32", "not of the form"),
    ("std_msgs/msg/Float32\n", "not of the form"),  # a pattern ending in `$` would take the newline
    ("collections/msg/OrderedDict", "no message package"),
    (42, "unknown message type 42"),
    (dict, "unknown message type"),
])
def test_unknown_message_types_are_named(msg_type: object, fragment: str) -> None:
    """An unresolvable type is an UnknownMessageType naming it."""
    with pytest.raises(UnknownMessageType, match=fragment) as err:
        Topic(name="/x", msg_type=msg_type)
    assert isinstance(err.value, (SugarError, ValueError))


@pytest.mark.parametrize("name", ["", "battery level", "/1abc", "//x", None, "/battery\n", "/a~b", "/a{b", "/a\0b",
                                  "{foo}/x", "~x", "/" + "a" * 247])
def test_invalid_topic_names_are_refused(name: object) -> None:
    """A name that ROS refuses (a trailing newline, `~` not first, an unmatched brace ...) fails at construction."""
    with pytest.raises(InvalidTopic, match="not a valid ROS topic name") as err:
        Topic(name=name, msg_type=Float32)  # type: ignore[arg-type]
    assert isinstance(err.value, ValueError)


@pytest.mark.parametrize("name", ["/battery", "battery/level", "~", "~/private", "{node}/status", "/{ns}/x",
                                  "/" + "a" * 246])
def test_names_ros_takes_are_taken(name: str) -> None:
    """Relative, private (`~/x`) and substituted (`{node}`) names build, as rclpy takes them."""
    assert Topic(name=name, msg_type=Float32).name == name


@pytest.mark.parametrize("timeout", [0, -1.0, float("nan"), "1", True, float("inf"), 10**400,
                                     pytest.param(10**5000, id="5001_digits")])
def test_invalid_data_timeout_is_refused(timeout: object) -> None:
    """data_timeout must be a finite positive number of seconds (or None): no inf, no int beyond float (one of
    5001 digits, which repr() cannot show, too)."""
    with pytest.raises(InvalidTopic, match="data_timeout"):
        Topic(name="/b", msg_type=Float32, data_timeout=timeout)  # type: ignore[arg-type]


def test_qos_from_rclpy_profile_round_trips() -> None:
    """An rclpy QoSProfile is stored as QoSConfig and converts back to an equal profile."""
    profile = QoSProfile(depth=5, reliability=QoSReliabilityPolicy.BEST_EFFORT,
                         durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)
    topic = Topic(name="/scan", msg_type=LaserScan, qos_profile=profile)
    assert topic.qos_profile == QoSConfig(depth=5, reliability="best_effort", durability="transient_local")
    assert topic.qos_profile.to_profile() == profile


def test_bad_qos_is_named() -> None:
    """A QoS value outside its domain names the policy."""
    with pytest.raises(InvalidQoS, match="reliability 'sometimes'"):
        QoSConfig(reliability="sometimes")
    with pytest.raises(InvalidQoS, match="depth"):
        QoSConfig(depth=0)
    with pytest.raises(InvalidType, match="neither a QoSConfig") as err:
        Topic(name="/x", msg_type=Float32, qos_profile="reliable")
    assert isinstance(err.value, TypeError) and err.value.__cause__ is not None


def test_path_errors_are_sugar_errors_and_builtin_ones() -> None:
    """A bad field is an UnknownField (also AttributeError), a bad index an InvalidType-like TypeError."""
    topic = Topic(name="/odom", msg_type=Odometry)
    with pytest.raises(UnknownField, match="has no field 'pos'") as err:
        topic.msg.pose.pos  # noqa: B018
    assert isinstance(err.value, AttributeError)
    with pytest.raises(SugarError) as err2:
        topic.msg.pose[0]
    assert isinstance(err2.value, TypeError)


def test_qos_depth_is_bounded_by_what_rmw_takes() -> None:
    """Depth 2**31 - 1 reaches rmw; 2**31 is refused when built and when loaded, naming depth."""
    QoSConfig(depth=2**31 - 1).to_profile().get_c_qos_profile()  # the limit is real
    with pytest.raises(TypeError):
        QoSProfile(depth=2**31).get_c_qos_profile()  # and one more is what rclpy cannot take
    with pytest.raises(InvalidQoS, match="at most 2147483647"):
        QoSConfig(depth=2**31)
    with pytest.raises(SerializationError, match=r"qos: QoS depth must be an int >= 1 and at most"):
        QoSConfig.from_dict({"depth": 2**31})
