"""Hostile review of the JSON loaders and the event language's input validation (review2).

Each test states the rule it holds the code to (ARCHITECTURE "Security", docs/json-schema.md,
issue 7). They fail on the reviewed commit: that is the finding. Attacks that held are listed in
the review report, not here.
"""

from __future__ import annotations

import json
import math
import threading
from types import SimpleNamespace
from typing import Any

import pytest

from ros_sugar import actions
from ros_sugar.core import Action, BaseComponentConfig, Condition, ConditionLogicOp, Event
from ros_sugar.core.base_component import BaseComponent
from ros_sugar.core.config import Backoff
from ros_sugar.errors import SugarError
from ros_sugar.io import Topic
from ros_sugar.io.qos import QoSConfig
from ros_sugar.limits import MAX_JSON_CHARS
from ros_sugar.utils import component_action

HUGE = 10**400  # a JSON integer of 401 digits: valid JSON, parsed by json as a Python int


def _event_json() -> dict[str, Any]:
    topic = Topic(name="/battery", msg_type="std_msgs/msg/Float32")
    data: dict[str, Any] = json.loads(Event(topic.msg.data < 10.0, name="low", event_id="x").to_json())
    return data


def _action(kind: str, **fields: Any) -> dict[str, Any]:
    return {"schema": "ros_sugar/action", "version": 1, "kind": kind, "args": [], "kwargs": {}, **fields}


def _builtin(name: str, **kwargs: Any) -> dict[str, Any]:
    return _action("builtin", name=name, kwargs=kwargs)


# --- 1. raw OverflowError from huge JSON integers (numeric range, error quality) -------------------
def test_huge_int_keep_event_delay_is_refused_at_load_with_a_sugar_error() -> None:
    """`"keep_event_delay": 1000…0` (401 digits) is valid JSON; loading raises a raw OverflowError
    (math.isnan on a huge int) instead of a SerializationError naming event.options.keep_event_delay."""
    data = _event_json()
    data["options"]["keep_event_delay"] = HUGE
    with pytest.raises(SugarError, match="keep_event_delay"):
        Event.from_json(json.dumps(data))


def test_huge_int_data_timeout_is_refused_at_load_with_a_sugar_error() -> None:
    """`"data_timeout": 1000…0` in a condition's topics: raw OverflowError from Topic's validator."""
    data = _event_json()
    data["condition"]["topics"]["/battery"]["data_timeout"] = HUGE
    with pytest.raises(SugarError, match="data_timeout"):
        Event.from_json(json.dumps(data))


def test_huge_int_options_in_python_raise_a_sugar_error() -> None:
    """Same values built in Python: Event(..., hold_for=10**400) and Topic(data_timeout=10**400)."""
    topic = Topic(name="/battery", msg_type="std_msgs/msg/Float32")
    with pytest.raises(SugarError):
        Event(topic.msg.data < 10.0, hold_for=HUGE)
    with pytest.raises(SugarError):
        Topic(name="/battery", msg_type="std_msgs/msg/Float32", data_timeout=HUGE)




# --- 2. byte (octet) fields: conditions that can never be written as JSON (round trip) -------------
@pytest.mark.parametrize("build", [
    lambda: Topic(name="/b", msg_type="std_msgs/msg/Byte").msg.data == 1,
    lambda: Topic(name="/b", msg_type="std_msgs/msg/Byte").msg.data.is_in([1, 2]),
    lambda: Topic(name="/b", msg_type="std_msgs/msg/ByteMultiArray").msg.data.contains(1),
    lambda: Topic(name="/b", msg_type="std_msgs/msg/ByteMultiArray").msg.data == [1, 2],
], ids=["byte_eq", "byte_is_in", "byte_seq_contains", "byte_seq_eq"])
def test_conditions_on_byte_fields_round_trip(build: Any) -> None:
    """The reference is normalised to `bytes`, which json cannot write: to_json raises
    SerializationError ("Object of type bytes is not JSON serializable"), also for a condition
    that was just loaded from JSON (`"ref": 1`)."""
    cond = build()
    assert Condition.from_json(cond.to_json()) == cond


def test_a_byte_condition_loaded_from_json_serializes_again() -> None:
    text = json.dumps({"schema": "ros_sugar/condition", "version": 1,
                       "topics": {"/b": {"msg_type": "std_msgs/msg/Byte"}},
                       "tree": {"topic": "/b", "path": ["data"], "op": "eq", "ref": 1}})
    assert json.loads(Condition.from_json(text).to_json())["tree"]["ref"] == 1


# --- 3. names ROS refuses are accepted, and fail later with rclpy's exceptions ----------------------
@pytest.mark.parametrize("name", ["/battery\n", "/a~b", "/a{b"])
def test_topic_names_that_ros_rejects_are_refused(name: str) -> None:
    """The topic-name regex ends in `$` (matches before a trailing newline), allows `~` mid-name and
    unbalanced braces. rclpy's validate_topic_name refuses all three; create_subscription/publisher
    then raise InvalidTopicNameException (not a SugarError), e.g. in publish_message's prepare
    during a component's init_node."""
    from rclpy.exceptions import InvalidTopicNameException
    from rclpy.validate_topic_name import validate_topic_name

    with pytest.raises(InvalidTopicNameException):  # ROS's own verdict: the name really is invalid
        validate_topic_name(name)
    with pytest.raises(SugarError):
        Topic(name=name, msg_type="std_msgs/msg/Float32")


def test_topic_name_with_newline_is_refused_at_load() -> None:
    data = _action("builtin", name="publish_message", kwargs={
        "topic": {"$topic": {"name": "/cmd\n", "msg_type": "std_msgs/msg/Float32"}},
        "msg": {"$msg": "std_msgs/msg/Float32", "fields": {"data": 1.0}}})
    with pytest.raises(SugarError, match="name"):
        Action.from_dict(data)


@pytest.mark.parametrize(("name", "kwargs"), [
    ("send_srv_request", {"srv_name": "not a service name!", "srv_type": "std_srvs/srv/Trigger"}),
    ("stop", {"component": ""}),
    ("restart", {"component": "a b/../~x"}),
    ("broadcast_status", {"component": ""}),
])
def test_builtins_refuse_names_that_are_not_ros_names(name: str, kwargs: dict[str, Any]) -> None:
    """A service name / component (node) name is only checked to be a str: these load, then
    create_client raises rclpy's InvalidServiceNameException in prepare (init_node) or at run time.
    Action.component_method refuses non-identifiers; the built-ins should be as strict."""
    with pytest.raises(SugarError):
        Action.from_dict(_builtin(name, **kwargs))


# --- 4. a string field value that can never be published ---------------------------------------------
def test_a_lone_surrogate_in_a_msg_string_field_is_refused() -> None:
    """`"\\ud800"` is a valid JSON escape; the String loads, and publishing it raises
    UnicodeEncodeError ("surrogates not allowed") in rclpy at run time, every time."""
    text = json.dumps(_action("component", component="nav", method="say",
                              args=[{"$msg": "std_msgs/msg/String", "fields": {"data": "\ud800"}}]))
    with pytest.raises(SugarError, match="data"):
        Action.from_json(text)


# --- 5. execute_method kwargs_json: depth not bounded like every other action argument ---------------




# --- 6. the `component` executable reads its config with plain json.loads ---------------------------


# --- 7. config values in range for Python's validators, out of range for what uses them --------------








# --- 8. QoS depth is unbounded ---------------------------------------------------------------------
def test_qos_depth_beyond_what_rmw_takes_is_refused_at_load() -> None:
    """depth 2**31 loads; QoSProfile(depth=2**31).get_c_qos_profile() (create_subscription /
    create_publisher) raises a raw TypeError "incompatible constructor arguments"."""
    with pytest.raises(SugarError, match="depth"):
        QoSConfig.from_dict({"depth": 2**31})


# --- 9. size limit not the same at construction and at load ------------------------------------------
def test_what_to_json_writes_from_json_reads() -> None:
    """actions.log(msg=1 MiB) builds and serializes (1048696 chars) but does not load: "JSON text of
    1048696 characters is longer than the limit". Either refuse at construction / to_json, or load it."""
    action = actions.log(msg="x" * MAX_JSON_CHARS)
    try:
        text = action.to_json()
    except SugarError:
        return  # refused on the way out: symmetric
    Action.from_json(text)


# --- 10. function actions: from_json(to_json(x)) is not idempotent -----------------------------------
def test_an_allowlisted_function_reserializes_under_the_allowlisted_name() -> None:
    """`os.path:join` (allowlisted) loads, then to_json writes `posixpath:join` (its __module__), which
    the same allowlist refuses: a Monitor that forwards a loaded action cannot reload it."""
    allowed = ["os.path:join"]
    action = Action.from_dict(_action("function", function="os.path:join", args=["a", "b"]),
                              allowed_functions=allowed)
    again = Action.from_json(action.to_json(), allowed_functions=allowed)
    assert again.to_dict() == action.to_dict()


# --- 11. Python accepts what JSON can never carry ----------------------------------------------------
def test_infinite_event_and_topic_durations_are_refused_at_construction() -> None:
    """Event(keep_event_delay=inf) and Topic(data_timeout=inf) build; to_json then fails
    ("Out of range float values are not JSON compliant"). One limit at construction and load."""
    topic = Topic(name="/battery", msg_type="std_msgs/msg/Float32")
    with pytest.raises(SugarError):
        Event(topic.msg.data < 10.0, keep_event_delay=math.inf)
    with pytest.raises(SugarError):
        Topic(name="/battery", msg_type="std_msgs/msg/Float32", data_timeout=math.inf)


def test_condition_constructor_validates_or_to_json_raises_a_sugar_error() -> None:
    """`Condition` is a public attrs class: Condition().to_json() raises a bare AssertionError, and
    Condition(logic=AND, conditions=(one,)) serializes to JSON that from_json refuses."""
    with pytest.raises(SugarError):
        Condition().to_json()
    leaf = Topic(name="/battery", msg_type="std_msgs/msg/Float32").msg.data < 1.0
    with pytest.raises(SugarError):
        Condition(logic=ConditionLogicOp.AND, conditions=(leaf,))


# --- 12. update_parameter takes values no ROS parameter can hold --------------------------------------
@pytest.mark.parametrize("value", [{"a": 1}, None, [1, "a"], 2**64], ids=["dict", "null", "mixed_list", "2**64"])
def test_update_parameter_refuses_values_no_parameter_can_hold(value: Any) -> None:
    """These load and fail only when the action runs (rclpy's Parameter raises TypeError / the
    int64 field refuses 2**64). Built-ins should be checked at load (issue 7 #14)."""
    with pytest.raises(SugarError, match="new_value"):
        Action.from_dict(_builtin("update_parameter", component="nav", param_name="speed", new_value=value))


# --- 13. interface names: not exactly of the form pkg/msg/Type ----------------------------------------
def test_a_type_name_with_a_trailing_newline_is_refused() -> None:
    """`_TYPE_NAME` ends in `$`, which matches before a final newline: "std_msgs/msg/Float32\\n" resolves."""
    with pytest.raises(SugarError):
        Topic(name="/battery", msg_type="std_msgs/msg/Float32\n")


# --- 14. dicts passed to from_dict with keys JSON cannot have -----------------------------------------
def test_non_string_keys_in_action_arguments_raise_a_sugar_error() -> None:
    """A nested argument {1: 2}: `k.startswith("$")` raises a raw AttributeError."""
    with pytest.raises(SugarError):
        Action.from_dict(_action("component", component="nav", method="go", args=[{1: 2}]))


def test_non_string_kwargs_keys_are_refused_not_stringified() -> None:
    """kwargs {1: 2} load into a component action and to_json silently writes {"1": 2}."""
    with pytest.raises(SugarError):
        Action.from_dict(_action("component", component="nav", method="go", kwargs={1: 2}))
