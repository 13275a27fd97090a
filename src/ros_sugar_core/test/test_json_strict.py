"""Every loader is strict: unknown and duplicate keys, bad allowlists, too-deep or too-long input are refused."""

from __future__ import annotations

import copy
import json
from collections.abc import Callable
from typing import Any

import pytest
from std_msgs.msg import Float32 as RosFloat32

from ros_sugar import actions
from ros_sugar.core import Action, ComponentFallbacks, Condition, ConditionLogicOp, Event, Fallback
from ros_sugar.errors import InvalidAction, InvalidCondition, InvalidType, SerializationError, SugarError
from ros_sugar.io import QoSConfig, Topic
from ros_sugar.io.supported_types import Float32
from ros_sugar.limits import MAX_DEPTH, MAX_JSON_CHARS

battery = Topic(name="/battery_level", msg_type=Float32)


def notify(level: Any = None) -> bool:
    return True


EVENT = Event(battery.msg.data < 10, name="low").to_dict()
PUBLISH = actions.publish_message(topic=battery, msg=RosFloat32(data=1.0)).to_dict()
FIELD_ARG = Action(notify, args=(battery.msg.data,)).to_dict()
FALLBACKS = ComponentFallbacks(on_any_fail=Fallback(actions.log(msg="x"), max_retries=2)).to_dict()


def _with(base: dict[str, Any], path: list[Any], key: str | int, value: Any) -> dict[str, Any]:
    data = copy.deepcopy(base)
    node: Any = data
    for step in path:
        node = node[step]
    node[key] = value
    return data


def _load_event(d: dict[str, Any]) -> Any:
    return Event.from_json(json.dumps(d))


def _load_action(d: dict[str, Any]) -> Any:
    return Action.from_json(json.dumps(d), allowed_functions={"test_json_strict:notify"})


def _load_fallbacks(d: dict[str, Any]) -> Any:
    return ComponentFallbacks.from_dict(d)


UNKNOWN: list[tuple[Callable[[dict[str, Any]], Any], dict[str, Any], str]] = [
    (_load_event, _with(EVENT, [], "nmae", "x"), "event: unknown field(s) 'nmae'"),
    (_load_event, _with(EVENT, ["condition"], "tree2", {}), "event.condition: unknown field(s) 'tree2'"),
    (_load_event, _with(EVENT, ["condition", "topics", "/battery_level"], "data_timeot", 5),
     "event.condition.topics['/battery_level']: unknown field(s) 'data_timeot'"),
    (_load_event, _with(EVENT, ["condition", "topics", "/battery_level"], "name", "/other"),
     "unknown field(s) 'name'"),
    (_load_event, _with(EVENT, ["condition", "topics", "/battery_level", "qos"], "depht", 1),
     "event.condition.topics['/battery_level'].qos: unknown field(s) 'depht'"),
    (_load_event, _with(EVENT, ["condition", "tree"], "reff", 3), "event.condition.tree: unknown field(s) 'reff'"),
    (_load_event, _with(EVENT, ["condition"], "tree", {"logic": "not", "conditions": [EVENT["condition"]["tree"]],
                                                       "op": "lt"}), "event.condition.tree: unknown field(s) 'op'"),
    (_load_action, _with(PUBLISH, [], "function", "os:system"), "action: unknown field(s) 'function'"),
    (_load_action, _with(PUBLISH, ["kwargs", "topic"], "extra", 1), "action.kwargs.topic: unknown field(s) 'extra'"),
    (_load_action, _with(PUBLISH, ["kwargs", "topic", "$topic"], "qos_", {}),
     "action.kwargs.topic.$topic: unknown field(s) 'qos_'"),
    (_load_action, _with(PUBLISH, ["kwargs", "msg"], "feilds", {}), "action.kwargs.msg: unknown field(s) 'feilds'"),
    (_load_action, _with(PUBLISH, ["kwargs", "msg", "fields"], "dta", 1.0), "has no field 'dta'"),
    (_load_action, _with(FIELD_ARG, ["args", 0, "$field"], "paht", []), "action.args[0].$field: unknown field(s)"),
    (_load_action, _with(FIELD_ARG, ["args", 0, "$field", "topic"], "data_timeot", 2),
     "action.args[0].$field.topic: unknown field(s) 'data_timeot'"),
    (_load_action, _with(FIELD_ARG, ["args"], 0, {"$component": "nav", "x": 1}),
     "action.args[0]: unknown field(s) 'x'"),
    (_load_action, _with(FIELD_ARG, ["args"], 0, {"$eval": "1"}), "action.args[0]: unknown reference '$eval'"),
    (_load_fallbacks, _with(FALLBACKS, [], "on_any_failure", None), "fallbacks: unknown field(s) 'on_any_failure'"),
    (_load_fallbacks, _with(FALLBACKS, ["on_any_fail"], "max_retry", 3),
     "fallbacks.on_any_fail: unknown field(s) 'max_retry'"),
    (_load_fallbacks, _with(FALLBACKS, ["on_any_fail", "action", 0], "kwarg", {}),
     "fallbacks.on_any_fail.action[0]: unknown field(s) 'kwarg'"),
]


@pytest.mark.parametrize(("load", "data", "fragment"), UNKNOWN, ids=[u[2] for u in UNKNOWN])
def test_unknown_keys_are_refused_at_every_level_naming_the_path(load: Any, data: dict[str, Any],
                                                                 fragment: str) -> None:
    """A misspelt or extra key is a SerializationError naming where it is, never silently a default."""
    with pytest.raises(SerializationError) as err:
        load(data)
    assert fragment in str(err.value)


def _compact(data: dict[str, Any]) -> str:
    return json.dumps(data, separators=(",", ":"))


@pytest.mark.parametrize(("text", "fragment"), [
    ('{"schema":"ros_sugar/event","name":"a","name":"b"}', "event: duplicate key 'name'"),
    (_compact(EVENT).replace('"depth":10', '"depth":10,"depth":1'),
     "event.condition.topics./battery_level.qos: duplicate key 'depth'"),
    (_compact(EVENT).replace('"hold_for":0.0', '"hold_for":0.0,"hold_for":5'), "event.options: duplicate key"),
])
def test_duplicate_keys_are_refused_naming_the_path(text: str, fragment: str) -> None:
    """A key given twice in one object is refused (json would silently keep the last)."""
    with pytest.raises(SerializationError) as err:
        Event.from_json(text)
    assert fragment in str(err.value)


def test_duplicate_keys_in_actions_and_fallbacks_are_refused() -> None:
    """The same strict parser serves actions (and so fallbacks in their params)."""
    text = _compact(PUBLISH).replace('"kind":"builtin"', '"kind":"builtin","kind":"function"')
    with pytest.raises(SerializationError, match="action: duplicate key 'kind'"):
        Action.from_json(text)


def test_qos_and_topic_from_dict_sit_next_to_to_dict_and_round_trip() -> None:
    """Topic.from_dict(topic.to_dict()) == topic; QoSConfig likewise; a wrong type names the field."""
    topic = Topic(name="/scan", msg_type="sensor_msgs/msg/LaserScan", data_timeout=None,
                  qos_profile=QoSConfig(depth=2, durability="transient_local"))
    assert Topic.from_dict(json.loads(json.dumps(topic.to_dict()))) == topic
    assert QoSConfig.from_dict(topic.qos_profile.to_dict()) == topic.qos_profile
    assert QoSConfig.from_dict({}) == QoSConfig()
    with pytest.raises(SerializationError, match=r"qos.depth: expected int"):
        QoSConfig.from_dict({"depth": "10"})
    with pytest.raises(SerializationError, match=r"topic: .*not a valid ROS topic name") as err:
        Topic.from_dict({**topic.to_dict(), "name": "bad name"})
    assert isinstance(err.value.__cause__, SugarError)


@pytest.mark.parametrize("allowlist", ["xx test_json_strict:notify xx", "test_json_strict:notify", None, 3,
                                       {"test_json_strict:notify": True}, [b"test_json_strict:notify"],
                                       ["not a name"], ["test_json_strict:notify\n"]])
def test_allowlist_must_be_a_collection_of_exact_names(allowlist: Any) -> None:
    """A str (substring match!), a dict, None or non-names as allowlist are a TypeError, before any import."""
    text = Action(notify).to_json()
    with pytest.raises(InvalidType) as err:
        Action.from_json(text, allowed_functions=allowlist)
    assert isinstance(err.value, TypeError)
    with pytest.raises(InvalidType):
        ComponentFallbacks.from_dict(FALLBACKS, allowed_functions=allowlist)


def test_exact_allowlist_entries_load_and_nothing_else() -> None:
    """A list, tuple, set or frozenset of exact names works; a near miss does not."""
    text = Action(notify).to_json()
    for allowlist in (["test_json_strict:notify"], ("test_json_strict:notify",), {"test_json_strict:notify"},
                      frozenset({"test_json_strict:notify"})):
        assert Action.from_json(text, allowed_functions=allowlist).execute() is True
    with pytest.raises(SerializationError, match="not in the allowlist"):
        Action.from_json(text, allowed_functions=["test_json_strict:notify_", "test_json_strict:notif"])


def _nots(depth: int) -> Condition:
    cond = battery.msg.data < 10
    for _ in range(depth - 1):
        cond = ~cond
    return cond


def test_condition_depth_limit_is_the_same_in_python_and_json() -> None:
    """MAX_DEPTH levels build, serialize and load; one more is refused when built and when loaded."""
    deepest = _nots(MAX_DEPTH)
    assert Condition.from_json(deepest.to_json()) == deepest and deepest.depth() == MAX_DEPTH
    with pytest.raises(InvalidCondition, match=f"deeper than {MAX_DEPTH} levels"):
        _ = ~deepest
    data = json.loads(deepest.to_json())
    data["tree"] = {"logic": "not", "conditions": [data["tree"]]}
    with pytest.raises(SerializationError, match=f"deeper than {MAX_DEPTH} levels"):
        Condition.from_json(json.dumps(data))


def test_very_deep_python_condition_fails_early_with_a_clear_error() -> None:
    """A 5000-deep NOT chain never gets built (no RecursionError later in Event, to_json or evaluate)."""
    with pytest.raises(InvalidCondition, match="deeper than"):
        _nots(5000)
    with pytest.raises(InvalidCondition, match="deeper than"):
        _nots(40)


def _nested(depth: int) -> Any:
    value: Any = 1
    for _ in range(depth):
        value = [value]
    return value


def test_action_argument_depth_limit_is_the_same_in_python_and_json() -> None:
    """Arguments nested MAX_DEPTH deep round-trip; deeper ones are refused when built and when loaded."""
    action = Action(notify, args=(_nested(MAX_DEPTH),), kwargs={"level": {"a": _nested(MAX_DEPTH - 1)}})
    restored = Action.from_json(action.to_json(), allowed_functions={"test_json_strict:notify"})
    assert restored.args == action.args and restored.kwargs == action.kwargs
    for args, kwargs in (((_nested(MAX_DEPTH + 1),), {}), ((), {"level": _nested(600)})):
        with pytest.raises(InvalidAction, match=f"nested deeper than {MAX_DEPTH} levels"):
            Action(notify, args=args, kwargs=kwargs)
    data = json.loads(action.to_json())
    data["args"] = [_nested(600)]
    with pytest.raises(SerializationError, match=r"action.args\[0\](\[0\])+: argument nested deeper than"):
        Action.from_json(json.dumps(data), allowed_functions={"test_json_strict:notify"})


def test_json_text_size_is_bounded() -> None:
    """Text beyond MAX_JSON_CHARS is refused before parsing."""
    with pytest.raises(SerializationError, match="longer than the limit"):
        Event.from_json("[" + " " * MAX_JSON_CHARS + "]")


def test_what_to_json_writes_from_json_reads() -> None:
    """One size limit both ways: to_json writes up to MAX_JSON_CHARS, which loads; one more is refused on writing."""
    overhead = len(actions.log(msg="").to_json())
    largest = actions.log(msg="x" * (MAX_JSON_CHARS - overhead))
    assert len(largest.to_json()) == MAX_JSON_CHARS
    assert Action.from_json(largest.to_json()).kwargs["msg"] == largest.kwargs["msg"]
    with pytest.raises(SerializationError, match=f"longer than the limit of {MAX_JSON_CHARS} that loading takes"):
        actions.log(msg="x" * (MAX_JSON_CHARS - overhead + 1)).to_json()


def test_to_json_writes_strict_json() -> None:
    """A NaN in an argument cannot be written: no NaN/Infinity token ever leaves to_json."""
    action = actions.publish_message(topic=battery, msg=RosFloat32(data=float("nan")))
    with pytest.raises(SerializationError, match="cannot be written as JSON"):
        action.to_json()
    with pytest.raises(SerializationError, match="cannot be written as JSON"):
        Action(notify, args=(float("inf"),)).to_json()


def test_loader_errors_keep_their_cause() -> None:
    """A SerializationError wrapping a validation error chains it (raise ... from exc)."""
    data = copy.deepcopy(EVENT)
    data["condition"]["tree"]["ref"] = "ten"
    with pytest.raises(SerializationError) as err:
        Event.from_dict(data)
    assert isinstance(err.value.__cause__, SugarError)


def _component_action(**fields: Any) -> dict[str, Any]:
    return {"schema": "ros_sugar/action", "version": 1, "kind": "component", "component": "nav", "method": "go",
            "args": [], "kwargs": {}, **fields}


@pytest.mark.parametrize(("data", "fragment"), [
    (_component_action(args=[{1: 2}]), "action.args[0]: key 1 (int) is not a string"),
    (_component_action(args=[{"a": [{None: 2}]}]), "action.args[0].a[0]: key None (NoneType) is not a string"),
    (_component_action(kwargs={1: 2}), "action.kwargs: key 1 (int) is not a string"),
    ({**EVENT, "condition": {**EVENT["condition"], "topics": {1: {}}}}, "event.condition.topics: key 1 (int)"),
], ids=["nested_arg", "deeper_arg", "kwargs", "topics"])
def test_dicts_with_keys_json_cannot_have_are_refused(data: dict[str, Any], fragment: str) -> None:
    """from_dict takes Python dicts: a non-str key is a SerializationError naming it, never an AttributeError
    nor silently stringified."""
    load = Event.from_dict if data.get("schema") == "ros_sugar/event" else Action.from_dict
    with pytest.raises(SerializationError) as err:
        load(data)
    assert fragment in str(err.value)


def test_action_kwargs_keys_are_parameter_names() -> None:
    """Action(fn, kwargs={1: 2}) is refused when built (the call would be a TypeError, its JSON {"1": 2})."""
    with pytest.raises(InvalidAction, match="kwargs keys are parameter names"):
        Action(notify, kwargs={1: 2})  # type: ignore[dict-item]


def test_the_condition_constructor_checks_what_loading_checks() -> None:
    """Condition(...) directly is validated as topic.msg.x < v and JSON are: no Condition that to_json cannot
    write, or that from_json would refuse, is ever built."""
    leaf = battery.msg.data < 1.0
    for build, fragment in [
        (lambda: Condition(), "a leaf condition reads a Topic, got None"),
        (lambda: Condition(logic=ConditionLogicOp.AND, conditions=(leaf,)), "AND takes at least two conditions"),
        (lambda: Condition(logic=ConditionLogicOp.NOT, conditions=(leaf, leaf)), "NOT takes exactly one"),
        (lambda: Condition(logic=ConditionLogicOp.OR, conditions=(leaf, leaf), topic=battery), "not a topic"),
        (lambda: Condition(topic=battery, path=("data",), operator="lt", ref=1.0, conditions=(leaf,)), "a leaf"),
        (lambda: Condition(topic=battery, path=("data",), operator="__import__", ref=1), "unknown operator"),
        (lambda: Condition(topic=battery, path=("datum",), operator="lt", ref=1), "no field 'datum'"),
        (lambda: Condition(topic=battery, path=("data",), operator="lt", ref="ten"), "is not a number"),
    ]:
        with pytest.raises(SugarError, match=fragment):
            build()
    direct = Condition(topic=battery, path=("data",), operator="lt", ref=1)
    assert direct == (battery.msg.data < 1) and Condition.from_json(direct.to_json()) == direct
    both = Condition(logic=ConditionLogicOp.AND, conditions=[leaf, direct])  # type: ignore[arg-type]
    assert Condition.from_json(both.to_json()) == both
