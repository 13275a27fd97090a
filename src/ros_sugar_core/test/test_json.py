"""JSON of conditions and events: everything round-trips; hostile JSON is refused by name."""

from __future__ import annotations

import json
from typing import Any

import pytest
from _truth import truth
from hypothesis import given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Odometry as RosOdometry
from sensor_msgs.msg import LaserScan as RosLaserScan
from std_msgs.msg import Float32 as RosFloat32
from std_msgs.msg import String as RosString

from ros_sugar.core import Condition, Event
from ros_sugar.errors import SerializationError
from ros_sugar.io import QoSConfig, Topic
from ros_sugar.io.supported_types import Float32, LaserScan, Odometry, String

battery = Topic(name="/battery_level", msg_type=Float32, data_timeout=2.5,
                qos_profile=QoSConfig(depth=3, reliability="best_effort"))
odom = Topic(name="/odom", msg_type=Odometry, data_timeout=None)
scan = Topic(name="/scan", msg_type=LaserScan)
mode = Topic(name="/mode", msg_type=String)

LEAVES = [
    battery.msg.data < 10,
    battery.msg.data.is_in([1.0, 2.5]),
    odom.msg.pose.pose.position.x > 5.0,
    odom.msg.pose.covariance[3] == 0.0,
    scan.msg.ranges.contains_all([1.0, 2.0, 3.0]),
    scan.msg.ranges[0] <= 0.3,
    scan.msg.ranges == [1.0, 2.0],
    mode.msg.data.not_contains_any(["err", "warn"]),
    mode.msg.data == "auto",
    Condition.leaf(mode, (), "any"),
]


def trees() -> st.SearchStrategy[Condition]:
    leaf = st.sampled_from(LEAVES)
    return st.recursive(
        leaf,
        lambda children: st.one_of(
            st.builds(lambda c: ~c, children),
            st.builds(lambda a, b: a & b, children, children),
            st.builds(lambda a, b: a | b, children, children),
        ),
        max_leaves=12,
    )


def caches() -> st.SearchStrategy[dict[str, Any]]:
    def build(b: float | None, x: float | None, ranges: list[float] | None, text: str | None) -> dict[str, Any]:
        cache: dict[str, Any] = {}
        if b is not None:
            cache["/battery_level"] = RosFloat32(data=b)
        if x is not None:
            msg = RosOdometry()
            msg.pose.pose.position.x = x
            cache["/odom"] = msg
        if ranges is not None:
            cache["/scan"] = RosLaserScan(ranges=ranges)
        if text is not None:
            cache["/mode"] = RosString(data=text)
        return cache

    small = st.sampled_from([0.0, 0.3, 1.0, 2.0, 2.5, 3.0, 9.0, 11.0])
    return st.builds(build, st.none() | small, st.none() | small, st.none() | st.lists(small, max_size=5),
                     st.none() | st.sampled_from(["auto", "err", "manual warn", ""]))


@settings(max_examples=300, deadline=None, database=None)
@given(trees(), caches())
def test_random_condition_trees_round_trip_and_agree(cond: Condition, cache: dict[str, Any]) -> None:
    """from_json(to_json(c)) == c, evaluates the same, and the compiled evaluator agrees with the tree walk."""
    restored = Condition.from_json(cond.to_json())
    assert restored == cond
    assert restored.to_dict() == cond.to_dict()
    assert truth(restored, cache) is truth(cond, cache)


def test_event_round_trip_keeps_everything() -> None:
    """Name, id, options, condition, topic type, QoS and data_timeout survive JSON."""
    event = Event((battery.msg.data < 10) & ~odom.msg.pose.pose.position.x.is_in([1.0]), on_change=True,
                  handle_once=True, keep_event_delay=1.5, hold_for=0.25, name="low_battery")
    restored = Event.from_json(event.to_json())
    assert (restored.name, restored.id, restored.options()) == (event.name, event.id, event.options())
    assert restored.condition == event.condition
    topic = restored.topics["/battery_level"]
    assert topic.qos_profile == QoSConfig(depth=3, reliability="best_effort") and topic.data_timeout == 2.5
    assert restored.topics["/odom"].data_timeout is None
    assert restored.to_json() == event.to_json()


def test_on_any_event_round_trips() -> None:
    """Event(topic) survives JSON as OnAny."""
    restored = Event.from_json(Event(scan, name="scan_alive").to_json())
    assert restored.condition.operator == "any" and restored.name == "scan_alive"


def _event_dict() -> dict[str, Any]:
    data: dict[str, Any] = json.loads(Event(battery.msg.data < 10, name="low").to_json())
    return data


def _mutate(path: list[Any], value: Any) -> dict[str, Any]:
    data = _event_dict()
    node = data
    for key in path[:-1]:
        node = node[key]
    if value is KeyError:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return data


HOSTILE = [
    (_mutate(["condition", "tree", "op"], "__import__"), "unknown operator '__import__'"),
    (_mutate(["condition", "tree", "op"], "lambda: 1"), "unknown operator"),
    (_mutate(["condition", "topics", "/battery_level", "msg_type"], "os/msg/system"), "not of the form"),
    (_mutate(["condition", "topics", "/battery_level", "msg_type"], "os/msg/System"), "no message package 'os'"),
    (_mutate(["condition", "topics", "/battery_level", "msg_type"], "subprocess/msg/Popen"), "no message package"),
    (_mutate(["condition", "topics", "/battery_level", "msg_type"], 7), "msg_type: expected str"),
    (_mutate(["condition", "tree", "path"], ["__class__"]), "no field '__class__'"),
    (_mutate(["condition", "tree", "path"], "data"), "path: expected list"),
    (_mutate(["condition", "tree", "path"], [{"x": 1}]), "path[0]"),
    (_mutate(["condition", "tree", "ref"], "ten"), "reference 'ten' (str) is not a number"),
    (_mutate(["condition", "tree", "topic"], "/nope"), "'/nope' is not declared"),
    (_mutate(["condition", "tree"], [1, 2]), "tree: expected dict"),
    (_mutate(["condition", "tree"], {"logic": "xor", "conditions": []}), "unknown logic 'xor'"),
    (_mutate(["condition", "tree"], {"logic": "not", "conditions": []}), "NOT takes exactly one"),
    (_mutate(["condition", "tree"], {"logic": "and", "conditions": "abc"}), "conditions: expected list"),
    (_mutate(["condition", "schema"], "evil"), "schema: expected 'ros_sugar/condition'"),
    (_mutate(["version"], 3), "reads versions 1 (an event on a condition) and 2 (an event on a check), got 3"),
    (_mutate(["version"], True), "version: expected int"),
    (_mutate(["name"], KeyError), "missing field 'name'"),
    (_mutate(["options", "hold_for"], -3), "hold_for must be a number of seconds >= 0"),
    (_mutate(["options", "hold_for"], 1e308), "hold_for must be a number of seconds >= 0 and <= 9223372036"),
    (_mutate(["options", "keep_event_delay"], 10**400), "event: event 'low': keep_event_delay must be a number"),
    (_mutate(["options", "exec"], "rm -rf /"), "event.options: unknown field(s) 'exec'"),
    (_mutate(["options", "on_change"], "yes"), "on_change: expected bool"),
    (_mutate(["condition", "topics", "/battery_level", "qos", "depth"], -1), "depth must be an int >= 1"),
    (_mutate(["condition", "topics", "/battery_level", "data_timeout"], "1"), "data_timeout: expected"),
    (_mutate(["condition", "topics", "/battery_level", "data_timeout"], 10**400), "data_timeout must be a number"),
    (_mutate(["condition", "topics", "/battery_level", "qos", "depth"], 2**31), "depth must be an int >= 1 and at"),
    (_mutate(["condition", "topics"], {"/b\n": {"msg_type": "std_msgs/msg/Float32"}}), "not a valid ROS topic"),
    (_mutate(["condition", "topics"], {"bad name": {"msg_type": "std_msgs/msg/Float32"}}), "not a valid ROS topic"),
]


@pytest.mark.parametrize(("data", "fragment"), HOSTILE, ids=[h[1] for h in HOSTILE])
def test_hostile_event_json_is_refused_with_the_field_named(data: dict[str, Any], fragment: str) -> None:
    """Malformed or hostile JSON raises SerializationError naming the field; nothing is executed."""
    with pytest.raises(SerializationError) as err:
        Event.from_json(json.dumps(data))
    assert fragment in str(err.value)
    assert str(err.value).startswith("event")


@pytest.mark.parametrize(("text", "fragment"), [
    ("{not json", "malformed JSON"),
    ("[]", "expected a JSON object"),
    ('"x"', "expected a JSON object"),
    ("[" * 100000 + "]" * 100000, "nested too deeply"),
])
def test_malformed_json_text_is_refused(text: str, fragment: str) -> None:
    """Bad JSON text is a SerializationError, never a traceback from json internals."""
    with pytest.raises(SerializationError, match=fragment):
        Event.from_json(text)


def test_too_deep_condition_tree_is_refused() -> None:
    """A tree deeper than the limit is refused before any recursion trouble."""
    leaf = json.loads((battery.msg.data < 10).to_json())["tree"]
    node = leaf
    for _ in range(200):
        node = {"logic": "not", "conditions": [node]}
    data = json.loads((battery.msg.data < 10).to_json())
    data["tree"] = node
    with pytest.raises(SerializationError, match="deeper than 32"):
        Condition.from_json(json.dumps(data))


BYTE = Topic(name="/byte", msg_type="std_msgs/msg/Byte")
BYTES = Topic(name="/bytes", msg_type="std_msgs/msg/ByteMultiArray")


@pytest.mark.parametrize("cond", [BYTE.msg.data == 1, BYTE.msg.data == b"\x01", BYTE.msg.data.is_in([1, 2]),
                                  BYTES.msg.data.contains(1), BYTES.msg.data == [1, 2]],
                         ids=["eq", "eq_bytes", "is_in", "seq_contains", "seq_eq"])
def test_byte_references_round_trip_as_ints(cond: Condition) -> None:
    """A reference on an octet field (held as bytes) is written as its int 0..255 and loads back equal."""
    text = cond.to_json()
    assert Condition.from_json(text) == cond
    ref = json.loads(text)["tree"]["ref"]
    assert all(type(r) is int and 0 <= r <= 255 for r in (ref if isinstance(ref, list) else [ref]))


def test_a_byte_condition_loaded_from_json_serializes_again() -> None:
    """`"ref": 1` on std_msgs/Byte loads, evaluates against a received byte and writes `"ref": 1` again."""
    from std_msgs.msg import Byte

    text = json.dumps({"schema": "ros_sugar/condition", "version": 1,
                       "topics": {"/byte": {"msg_type": "std_msgs/msg/Byte"}},
                       "tree": {"topic": "/byte", "path": ["data"], "op": "eq", "ref": 1}})
    cond = Condition.from_json(text)
    assert cond.evaluate({"/byte": Byte(data=b"\x01")}) and not cond.evaluate({"/byte": Byte(data=b"\x02")})
    assert json.loads(cond.to_json())["tree"]["ref"] == 1
