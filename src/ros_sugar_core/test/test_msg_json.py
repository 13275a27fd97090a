"""Message fields built from JSON are checked against their types by Sugar itself (not only under
ROS_PYTHON_CHECK_FIELDS=1), and messages round-trip through message_to_dict / dict_to_message."""

from __future__ import annotations

import json
from typing import Any

import pytest
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path
from sensor_msgs.msg import Imu, LaserScan
from std_msgs.msg import Bool, Byte, ByteMultiArray, Float32, Float64MultiArray, Header, Int8, String, UInt64

from ros_sugar import actions
from ros_sugar.core import Action
from ros_sugar.errors import InvalidAction, SerializationError
from ros_sugar.io import Topic
from ros_sugar.io.msg_json import dict_to_message, message_to_dict

BAD: list[tuple[type, dict[str, Any], str]] = [
    (Float32, {"data": "x"}, "m.data: field is float; 'x' (str) is not a number"),
    (Float32, {"data": True}, "m.data: field is float; True (bool) is not a number"),
    (Float32, {"data": 1e39}, "is not within the range of a float32"),
    (Int8, {"data": 1000}, "m.data: field is int8; 1000 (int) is not within the range of int8 [-128, 127]"),
    (Int8, {"data": 1.5}, "is not an integer"),
    (UInt64, {"data": -1}, "not within the range of uint64"),
    (Time, {"sec": 2**70}, "m.sec: field is int32; 1180591620717411303424 (int) is not within the range of int32"),
    (Time, {"nanosec": -1}, "m.nanosec: field is uint32"),
    (String, {"data": 5}, "m.data: field is string; 5 (int) is not a str"),
    (String, {"data": "ok \ud800"}, "m.data: field is string; 'ok \\ud800' (str) is not a str a message can carry "
                                     "('\\ud800' at [3] is a lone surrogate: not UTF-8 text)"),
    (String, {"data": "a\0b"}, "is not a str a message can carry (NUL at [1]: a ROS string ends at the first NUL)"),
    (Bool, {"data": 1}, "m.data: field is boolean; 1 (int) is not a bool"),
    (Byte, {"data": 256}, "not a single byte"),
    (Float64MultiArray, {"data": "abc"}, "m.data: sequence<double> takes a list"),
    (Float64MultiArray, {"data": [1.0, "a"]}, "m.data[1]: field is double; 'a' (str) is not a number"),
    (Imu, {"orientation_covariance": [0.0] * 8}, "m.orientation_covariance: double[9] takes exactly 9 values, got 8"),
    (Header, {"stamp": {"sec": "x"}}, "m.stamp.sec: field is int32"),
    (Header, {"stamp": 3}, "m.stamp: expected an object of builtin_interfaces/msg/Time fields"),
    (Path, {"poses": [{}, {"pose": {"position": {"x": "far"}}}]}, "m.poses[1].pose.position.x: field is double"),
    (Path, {"poses": {}}, "m.poses: sequence<geometry_msgs/PoseStamped> takes a list"),
    (Float32, {"value": 1.0}, "has no field 'value'"),
]


@pytest.mark.parametrize(("cls", "data", "fragment"), BAD, ids=[b[2][:50] for b in BAD])
def test_field_values_are_checked_against_their_types(cls: type, data: dict[str, Any], fragment: str) -> None:
    """A value its field cannot hold is a SerializationError naming the field path, type and value."""
    with pytest.raises(SerializationError) as err:
        dict_to_message(cls, data, "m")
    assert fragment in str(err.value)


def _odometry() -> Odometry:
    msg = Odometry(child_frame_id="base")
    msg.header.stamp.sec = 2**31 - 1
    msg.pose.pose.position.x = 1.5
    msg.pose.covariance[3] = 0.25
    return msg


@pytest.mark.parametrize("msg", [
    _odometry(), LaserScan(ranges=[0.5, 1.0], angle_min=-1.0), Byte(data=b"\x07"), ByteMultiArray(data=[b"a", b"b"]),
    Imu(orientation_covariance=[float(i) for i in range(9)]), Int8(data=-128), UInt64(data=2**64 - 1),
    PoseStamped(), Path(poses=[PoseStamped(), PoseStamped()]),
], ids=lambda m: type(m).__name__)
def test_messages_round_trip_through_json_dicts(msg: Any) -> None:
    """dict_to_message(message_to_dict(m)) == m, also through JSON text."""
    data = json.loads(json.dumps(message_to_dict(msg)))
    assert dict_to_message(type(msg), data, "m") == msg


def test_bad_message_in_action_json_is_refused_at_load() -> None:
    """publish_message with Float32 data "x" in its $msg is refused when loaded, naming the field."""
    topic = Topic(name="/b", msg_type="std_msgs/msg/Float32")
    data = actions.publish_message(topic=topic, msg=Float32(data=1.0)).to_dict()
    data["kwargs"]["msg"]["fields"]["data"] = "x"
    with pytest.raises(SerializationError, match=r"action.kwargs.msg.fields.data: field is float; 'x'"):
        Action.from_dict(data)


def test_strings_a_message_cannot_carry_are_refused_in_action_json() -> None:
    """A lone surrogate (a valid JSON escape) could never be published; a NUL would arrive cut short."""
    from rclpy.serialization import deserialize_message, serialize_message

    with pytest.raises(UnicodeEncodeError):
        serialize_message(String(data="\ud800"))  # what publishing it would do, every time
    assert deserialize_message(serialize_message(String(data="a\0b")), String).data == "a"
    for text in ("\ud800", "a\0b"):
        data = {"schema": "ros_sugar/action", "version": 1, "kind": "component", "component": "nav",
                "method": "say", "args": [{"$msg": "std_msgs/msg/String", "fields": {"data": text}}], "kwargs": {}}
        with pytest.raises(SerializationError, match=r"action.args\[0\].fields.data: field is string"):
            Action.from_json(json.dumps(data))


def test_service_request_dict_is_checked_when_built() -> None:
    """send_srv_request with a request dict of the wrong types fails when the recipe is written."""
    with pytest.raises(SerializationError, match=r"request.data: field is boolean"):
        actions.send_srv_request(srv_name="/s", srv_type="std_srvs/srv/SetBool", srv_request_msg={"data": "yes"})
    with pytest.raises(InvalidAction, match="srv_name must be a ROS service name"):
        actions.send_srv_request(srv_name="", srv_type="std_srvs/srv/SetBool")
