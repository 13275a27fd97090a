"""Action: calling functions and coroutines, topic-filled arguments, conversions, JSON references."""

from __future__ import annotations

import asyncio
import json
import os
import re
from collections.abc import Callable
from typing import Any

import pytest
from geometry_msgs.msg import Pose as PoseMsg
from nav_msgs.msg import Odometry as RosOdometry
from std_msgs.msg import Float32 as RosFloat32
from std_msgs.msg import Float64 as Float64Msg
from std_msgs.msg import String as RosString
from std_msgs.msg import String as StringMsg

from ros_sugar import actions
from ros_sugar.core import Action, ActionContext, ComponentFallbacks, Fallback, builtin_registry
from ros_sugar.core.action import ActionKind, Builtin, MissingActionArgument
from ros_sugar.errors import InvalidAction, SerializationError, SugarError
from ros_sugar.io import Topic
from ros_sugar.io.supported_types import Float32, Odometry, String

battery = Topic(name="/battery_level", msg_type=Float32)
odom = Topic(name="/odom", msg_type=Odometry)
mode = Topic(name="/mode", msg_type=String)
calls: list[Any] = []


def notify(level: float, *, tag: str = "") -> bool:
    calls.append((level, tag))
    return True


def with_topics(topics: Any = None) -> bool:
    calls.append(sorted(topics))
    return True


async def slow_notify(level: float) -> str:
    await asyncio.sleep(0.01)
    return f"awaited {level}"


def takes_float(level: float) -> float:
    return level


def takes_odom(msg: RosOdometry) -> float:
    return float(msg.pose.pose.position.x)


def takes_two(a: float, b: float) -> None:
    pass


def takes_untyped(x):  # type: ignore[no-untyped-def]
    return x


@pytest.fixture(autouse=True)
def _clear_calls() -> None:
    calls.clear()


def test_plain_function_runs_with_args_and_kwargs() -> None:
    """Action(f, args, kwargs).execute() calls f and returns its result."""
    assert Action(notify, args=(3.0,), kwargs={"tag": "x"}).execute() is True
    assert calls == [(3.0, "x")]


def test_topic_builder_arguments_are_filled_from_the_triggering_data() -> None:
    """An argument given as topic.msg.field is read from the cache at call time."""
    action = Action(notify, args=(battery.msg.data,), kwargs={"tag": mode.msg.data})
    ctx = ActionContext(topics={"/battery_level": RosFloat32(data=7.5), "/mode": RosString(data="auto")})
    action.execute(ctx)
    assert calls == [(7.5, "auto")]


def test_missing_topic_argument_is_an_error_naming_the_action() -> None:
    """No data on the argument's topic: MissingActionArgument naming action and topic, the function not called."""
    with pytest.raises(MissingActionArgument, match=r"action 'test_action:notify'.*'/battery_level'"):
        Action(notify, args=(battery.msg.data,)).execute(ActionContext(topics={}))
    assert calls == []


def test_topics_keyword_receives_the_cache() -> None:
    """A callable with a `topics` parameter gets the whole topic cache."""
    Action(with_topics).execute(ActionContext(topics={"/a": 1, "/b": 2}))
    assert calls == [["/a", "/b"]]


def test_coroutine_is_really_awaited() -> None:
    """An async def action runs to completion on its own event loop and returns its value."""
    assert Action(slow_notify, args=(2.0,)).execute() == "awaited 2.0"


def test_conversion_feeds_the_only_float_field() -> None:
    """Float32 -> a float parameter: the message's only float field is passed."""
    action = Action(takes_float).converted_for(battery)
    assert action.execute(ActionContext(topics={"/battery_level": RosFloat32(data=4.0)})) == 4.0


def test_conversion_feeds_the_whole_message_for_its_type() -> None:
    """A parameter annotated with the topic's message type gets the message."""
    msg = RosOdometry()
    msg.pose.pose.position.x = 2.5
    action = Action(takes_odom).converted_for(odom)
    assert action.execute(ActionContext(topics={"/odom": msg})) == 2.5


@pytest.mark.parametrize(("fn", "topic", "fragment"), [
    (takes_float, odom, "no float field"),
    (takes_two, battery, "needs a, b: only one parameter"),
    (takes_untyped, battery, "has no type annotation"),
    (takes_odom, battery, "expects nav_msgs/msg/Odometry: no conversion from std_msgs/msg/Float32 (the fields header, "
                          "child_frame_id, pose, twist are not found in it"),
])
def test_ambiguous_or_impossible_conversions_are_refused(fn: Any, topic: Topic, fragment: str) -> None:
    """A conversion that is not unambiguous is refused, naming the choices."""
    with pytest.raises(InvalidAction, match=re.escape(fragment)):
        Action(fn).converted_for(topic)


def test_ambiguous_conversion_names_the_candidate_fields() -> None:
    """Several fields of the wanted kind: refused, listing them."""
    topic = Topic(name="/twist", msg_type="geometry_msgs/msg/Vector3")
    with pytest.raises(InvalidAction, match=r"several float fields \(x, y, z\)"):
        Action(takes_float).converted_for(topic)


def test_no_conversion_needed_leaves_the_action_alone() -> None:
    """An action whose parameters are all given is returned as it is."""
    action = Action(takes_float, args=(1.0,))
    assert action.converted_for(battery) is action


def test_function_action_round_trips_through_the_allowlist() -> None:
    """A module-level function travels as module:function and loads only when allowlisted."""
    action = Action(notify, args=(battery.msg.data,), kwargs={"tag": "low"})
    text = action.to_json()
    assert json.loads(text)["function"] == "test_action:notify"
    with pytest.raises(SerializationError, match="not in the allowlist"):
        Action.from_json(text)
    restored = Action.from_json(text, allowed_functions={"test_action:notify"})
    restored.execute(ActionContext(topics={"/battery_level": RosFloat32(data=1.0)}))
    assert calls == [(1.0, "low")]


def test_an_allowlisted_function_reserializes_under_the_name_it_was_loaded_by() -> None:
    """`os.path:join` loads and is written as `os.path:join` again (not `posixpath:join`, which the
    allowlist refuses), also once converted for a topic: load, dump, load is stable."""
    allowed = ["os.path:join"]
    data = {"schema": "ros_sugar/action", "version": 1, "kind": "function", "function": "os.path:join",
            "args": ["a", "b"], "kwargs": {}}
    action = Action.from_dict(data, allowed_functions=allowed)
    assert action.to_dict() == data and action.label == "os.path:join"
    again = Action.from_json(action.to_json(), allowed_functions=allowed)
    assert again.to_dict() == data and again.execute() == os.path.join("a", "b")


def _factory() -> Callable[[float], float]:
    def made(level: float) -> float:
        return level

    return made


made_by_factory = _factory()  # importable as test_action:made_by_factory; its __qualname__ is _factory.<locals>.made


def test_a_function_keeps_its_allowlisted_name_where_its_qualname_would_not_import() -> None:
    """Loaded by name, a factory-made function is written by that name (not refused as a closure),
    also after converted_for fills its parameter from a topic."""
    allowed = ["test_action:made_by_factory"]
    data = {"schema": "ros_sugar/action", "version": 1, "kind": "function", "function": "test_action:made_by_factory",
            "args": [], "kwargs": {}}
    action = Action.from_dict(data, allowed_functions=allowed)
    assert Action.from_json(action.to_json(), allowed_functions=allowed).to_dict() == data
    converted = action.converted_for(battery)
    assert converted is not action and converted.to_dict()["function"] == "test_action:made_by_factory"
    with pytest.raises(InvalidAction, match="closure"):
        Action(made_by_factory).to_dict()  # built in Python from the object alone, it has no importable name


def test_lambda_and_closure_cannot_cross_a_process_boundary() -> None:
    """Serializing a lambda or a closure is a clear InvalidAction."""
    with pytest.raises(InvalidAction, match="cannot cross a process boundary: it is a lambda"):
        Action(lambda: True).to_dict()

    def local() -> bool:
        return True

    with pytest.raises(InvalidAction, match="closure or a function defined inside a function"):
        Action(local).to_dict()


def test_non_json_argument_is_named() -> None:
    """An argument that cannot be JSON is refused, naming the argument."""
    with pytest.raises(InvalidAction, match=r"kwargs\['tag'\]: .*object"):
        Action(notify, args=(1.0,), kwargs={"tag": object()}).to_dict()


def test_builtin_actions_round_trip_by_name() -> None:
    """Built-ins serialize by name with JSON arguments, messages and topics included."""
    for action in (actions.log(msg="battery low"),
                   actions.publish_message(topic=battery, msg=RosFloat32(data=3.0)),
                   actions.stop(component="navigator"),
                   actions.update_parameter(component="navigator", param_name="speed", new_value=0.5),
                   actions.send_srv_request(srv_name="/reset", srv_type="std_srvs/srv/Trigger"),
                   actions.respawn(component="navigator"), actions.shutdown_all(reason="mission over")):
        restored = Action.from_json(action.to_json())
        assert restored.kind == "builtin" and restored.name == action.name
        assert restored.to_dict() == action.to_dict()
    restored = Action.from_json(actions.publish_message(topic=battery, msg=RosFloat32(data=3.0)).to_json())
    assert restored.kwargs["msg"] == RosFloat32(data=3.0) and restored.kwargs["topic"] == battery


def test_component_method_reference_needs_binding() -> None:
    """A component-method reference from JSON is unbound: executing it says to bind or dispatch it."""
    ref = Action.component_method("navigator", "stop")
    restored = Action.from_json(ref.to_json())
    assert (restored.kind, restored.component, restored.name) == ("component", "navigator", "stop")
    with pytest.raises(InvalidAction, match="bind it to the component"):
        restored.execute()


def test_fallbacks_round_trip() -> None:
    """ComponentFallbacks serialize every level with its actions and max_retries."""
    fbs = ComponentFallbacks(on_algorithm_fail=Fallback([Action.component_method("lidar", "reset"),
                                                          actions.restart(component="lidar")], max_retries=3),
                             on_giveup=actions.log(msg="gave up"))
    data = json.loads(json.dumps(fbs.to_dict()))
    restored = ComponentFallbacks.from_dict(data)
    assert restored.to_dict() == fbs.to_dict()
    assert restored.on_algorithm_fail is not None and restored.on_algorithm_fail.max_retries == 3


def _retype(data: dict[str, Any], **fields: str) -> None:
    del data["component"], data["method"]
    data.update(fields)


@pytest.mark.parametrize(("mutate", "fragment"), [
    (lambda d: d.update(kind="eval"), "unknown kind 'eval'"),
    (lambda d: _retype(d, kind="builtin", name="os.system"), "unknown built-in action 'os.system'"),
    (lambda d: _retype(d, kind="function", function="os:system"), "'os:system' is not in the allowlist"),
    (lambda d: d.update(args="x"), "args: expected list"),
    (lambda d: d.update(version=9), "reads version 1"),
    (lambda d: d.update(args=[{"$msg": "os/msg/system"}]), "not of the form"),
    (lambda d: d.update(args=[{"$msg": "std_msgs/msg/Float32\n", "fields": {}}]), "not of the form"),
    (lambda d: d.update(component="navigator\n"), "needs a component name (a ROS node name)"),
    (lambda d: d.update(component=""), "needs a component name (a ROS node name), got '': it is empty"),
    (lambda d: d.update(method="stop\n"), "needs a method name (an identifier)"),
    (lambda d: d.update(args=[{"$field": {"topic": {"name": "/b", "msg_type": "std_msgs/msg/Float32"},
                                          "path": ["__class__"]}}]), "no field '__class__'"),
])
def test_hostile_action_json_is_refused(mutate: Any, fragment: str) -> None:
    """Hostile action JSON is a SerializationError naming the field; nothing is imported or run."""
    data = Action.component_method("navigator", "stop").to_dict()
    mutate(data)
    with pytest.raises(SerializationError) as err:
        Action.from_dict(data)
    assert fragment in str(err.value)


def test_builtins_validate_their_arguments_when_built() -> None:
    """A built-in given a non-component, or a bad parameter name, fails when the recipe is written."""
    for build in (lambda: actions.stop(component=3), lambda: actions.start(component=None),
                  lambda: actions.broadcast_status(component=[]),
                  lambda: actions.update_parameter(component=object(), param_name="x", new_value=1)):
        with pytest.raises(InvalidAction, match="expected a component"):
            build()
    with pytest.raises(InvalidAction, match="param_name must be a non-empty str"):
        actions.update_parameter(component="nav", param_name="", new_value=1)
    for build in (lambda: actions.stop(component=""), lambda: actions.restart(component="a b/../~x"),
                  lambda: actions.broadcast_status(component="nav\n"),
                  lambda: actions.update_parameter(component="1nav", param_name="x", new_value=1)):
        with pytest.raises(InvalidAction, match="is not a ROS node name"):
            build()
    with pytest.raises(InvalidAction, match="srv_name must be a ROS service name"):
        actions.send_srv_request(srv_name="/s\n", srv_type="std_srvs/srv/Trigger")
    with pytest.raises(InvalidAction, match="log: msg must be a str"):
        actions.log(msg=3)  # type: ignore[arg-type]
    deep: list[Any] = []
    for _ in range(5000):
        deep = [deep]
    # values repr() cannot show (it raises RecursionError, or ValueError past 4300 digits) are named too
    with pytest.raises(InvalidAction, match=r"log: msg must be a str, got \[\[\[\[\[\.\.\.\]\]\]\]\]"):
        actions.log(msg=deep)  # type: ignore[arg-type]
    with pytest.raises(InvalidAction, match="new_value <int of 5001 digits> is not a value a ROS parameter"):
        actions.update_parameter(component="nav", param_name="x", new_value=10**5000)


def test_action_refuses_non_callables() -> None:
    """Action('stop') is an InvalidAction."""
    with pytest.raises(InvalidAction, match="takes a callable"):
        Action("stop")  # type: ignore[arg-type]


def _builtin_json(name: str, **kwargs: Any) -> dict[str, Any]:
    return {"schema": "ros_sugar/action", "version": 1, "kind": "builtin", "name": name, "args": [], "kwargs": kwargs}


_FLOAT_TOPIC = {"$topic": battery.to_dict()}


@pytest.mark.parametrize(("data", "fragment"), [
    (_builtin_json("log"), "action.kwargs: built-in 'log': missing argument(s) msg; it takes: msg, logger_name"),
    (_builtin_json("log", msg=3), "action: log: msg must be a str, got 3"),
    (_builtin_json("log", msg="bad \ud800"), "log: msg cannot be logged: '\\ud800' at [4] is a lone surrogate"),
    (_builtin_json("log", msg="cut\u0000here"), "log: msg cannot be logged"),
    (_builtin_json("log", msg="x", level="evil"), "unknown argument(s) level"),
    (_builtin_json("stop", component=3), "action: expected a component (or its name), got 3"),
    (_builtin_json("shutdown"), "missing argument(s) component"),
    (_builtin_json("publish_message", topic=_FLOAT_TOPIC, msg=5), "msg must be a std_msgs/msg/Float32, got int"),
    (_builtin_json("publish_message", topic="/b", msg=5), "topic must be a Topic"),
    (_builtin_json("update_parameter", component="nav", param_name="", new_value=1), "param_name must be"),
    (_builtin_json("stop", component=""), "action: component name '' is not a ROS node name: it is empty"),
    (_builtin_json("restart", component="a b/../~x"), "is not a ROS node name: character ' ' at [1]"),
    (_builtin_json("broadcast_status", component=""), "is not a ROS node name"),
    (_builtin_json("send_srv_request", srv_name="not a service name!", srv_type="std_srvs/srv/Trigger"),
     "srv_name must be a ROS service name, got 'not a service name!'"),
    (_builtin_json("publish_message", topic={"$topic": {**battery.to_dict(), "name": "/cmd\n"}},
                   msg={"$msg": "std_msgs/msg/Float32", "fields": {"data": 1.0}}),
     "action.kwargs.topic.$topic: topic name '/cmd\\n' is not a valid ROS topic name"),
    (_builtin_json("send_srv_request", srv_name="/s", srv_type="std_srvs/srv/Nope"), "has no service 'Nope'"),
    ({**_builtin_json("log", msg="x"), "args": ["positional"]}, "takes keyword arguments only"),
])
def test_builtins_from_json_run_the_constructors_checks(data: dict[str, Any], fragment: str) -> None:
    """A built-in loads only through its own validating constructor: bad arguments are refused at load."""
    with pytest.raises(SerializationError) as err:
        Action.from_json(json.dumps(data))
    assert fragment in str(err.value)


@pytest.mark.parametrize("value", [{"a": 1}, None, [1, "a"], [True, 1], [1, 2.5], 2**64, -(2**63) - 1, [[1]],
                                   float("nan"), "\ud800", "a\0b", b"\x01", [b"ab"], object()],
                         ids=["dict", "null", "mixed_list", "bool_int", "int_float", "2**64", "below_int64",
                              "nested_list", "nan", "surrogate", "nul", "bytes", "long_byte", "object"])
def test_update_parameter_refuses_values_no_parameter_can_hold(value: Any) -> None:
    """new_value must fit a ROS parameter type (bool, int64, float64, str, or a list of one): refused when
    built and when loaded, naming new_value."""
    with pytest.raises(InvalidAction, match=r"new_value .* is not a value a ROS parameter can hold"):
        actions.update_parameter(component="nav", param_name="speed", new_value=value)
    try:
        data = _builtin_json("update_parameter", component="nav", param_name="speed", new_value=value)
        text = json.dumps(data, allow_nan=False)
    except (TypeError, ValueError):
        return  # not a JSON value at all
    with pytest.raises(SerializationError, match="action: update_parameter 'speed': new_value"):
        Action.from_json(text)


@pytest.mark.parametrize("value", [True, -(2**63), 2**63 - 1, 0.5, "fast", [], [True, False], [1, 2], [0.5, 1.5],
                                   ["a", "b"]])
def test_update_parameter_values_a_parameter_holds_round_trip(value: Any) -> None:
    """Every ROS parameter type JSON can carry builds, and loads back with the same value."""
    action = actions.update_parameter(component="nav", param_name="speed", new_value=value)
    assert Action.from_json(action.to_json()).kwargs["new_value"] == value


def test_update_parameter_takes_bytes_and_topic_fields_in_python() -> None:
    """byte[] (a list of single bytes) and a topic field of a parameter type build; a message field does not."""
    assert actions.update_parameter(component="nav", param_name="p", new_value=[b"\x01"]).kwargs["new_value"]
    actions.update_parameter(component="nav", param_name="speed", new_value=battery.msg.data)
    with pytest.raises(InvalidAction, match="is no parameter type"):
        actions.update_parameter(component="nav", param_name="pose", new_value=odom.msg.pose)


def test_builtins_are_registered_where_they_are_defined() -> None:
    """ros_sugar.actions.BUILTINS maps each name to run and its constructor, read-only, and registers each in the
    core's registry, where JSON loading finds it; core.action keeps no table of its own."""
    import ros_sugar.core.action as action_module

    assert set(actions.BUILTINS) == {"log", "publish_message", "start", "stop", "restart", "shutdown",
                                     "update_parameter", "send_srv_request", "broadcast_status", "respawn",
                                     "shutdown_all"}
    assert actions.BUILTINS["log"].build is actions.log
    with pytest.raises(TypeError):
        actions.BUILTINS["evil"] = actions.BUILTINS["log"]  # type: ignore[index]
    assert not hasattr(action_module, "BUILTINS") and not hasattr(action_module, "register_builtin")
    assert all(builtin_registry.lookup(name) is b for name, b in actions.BUILTINS.items())
    with pytest.raises(TypeError):
        builtin_registry.REGISTERED["evil"] = actions.BUILTINS["log"]  # type: ignore[index]


def test_a_builtin_registered_in_the_core_loads_from_json_and_a_taken_name_is_refused() -> None:
    """JSON loading finds any registered built-in by name (none of it is in action_json); a second built-in
    under a taken name is refused, naming it; registering the same one again is harmless."""
    seen: list[str] = []

    def echo(*, text: str) -> Action:
        return Action.builtin_action(extra["test_echo"], text=text)

    extra = builtin_registry.register([Builtin("test_echo", lambda _c, *, text: seen.append(text), echo)])
    try:
        loaded = Action.from_dict({"schema": "ros_sugar/action", "version": 1, "kind": "builtin",
                                   "name": "test_echo", "args": [], "kwargs": {"text": "hi"}})
        loaded.execute()
        assert seen == ["hi"] and loaded.kind is ActionKind.BUILTIN
        builtin_registry.register(extra.values())
        with pytest.raises(InvalidAction, match="'log' is registered already"):
            builtin_registry.register([Builtin("log", lambda _c: None, echo)])
        assert builtin_registry.lookup("log") is actions.BUILTINS["log"]
    finally:
        builtin_registry._REGISTERED.pop("test_echo")


def test_an_action_s_kind_is_an_enum_member_written_as_its_string() -> None:
    """Each constructor gives an ActionKind member (a str enum), JSON writes the plain string, and loading gives
    the member back."""
    cases = [(Action(notify), ActionKind.FUNCTION), (actions.log(msg="x"), ActionKind.BUILTIN),
             (Action.component_method("navigator", "stop"), ActionKind.COMPONENT)]
    for action, kind in cases:
        assert action.kind is kind and action.kind == kind.value
        data = action.to_dict()
        assert type(json.loads(json.dumps(data))["kind"]) is str and data["kind"] == kind.value
        assert Action.from_dict(data, allowed_functions=[Action(notify).name]).kind is kind

def test_shutdown_builtin_round_trips() -> None:
    """actions.shutdown serializes by name and loads back equal."""
    action = actions.shutdown(component="navigator")
    assert Action.from_json(action.to_json()).to_dict() == action.to_dict()


def test_process_level_actions_refuse_bad_arguments_when_built_and_when_loaded() -> None:
    """respawn needs a ROS node name, shutdown_all a sendable str: refused at construction and at JSON load."""
    with pytest.raises(InvalidAction, match="is not a ROS node name"):
        actions.respawn(component="bad name")
    with pytest.raises(InvalidAction, match="reason must be a str"):
        actions.shutdown_all(reason=3)  # type: ignore[arg-type]
    with pytest.raises(InvalidAction, match="lone surrogate"):
        actions.shutdown_all(reason="\ud800")
    good = actions.respawn(component="navigator").to_dict()
    good["kwargs"]["component"] = "9lives"
    with pytest.raises(SugarError, match="is not a ROS node name"):
        Action.from_dict(good)


def test_a_process_level_action_without_a_launcher_fails_saying_so() -> None:
    """No node in the context: InvalidAction; the request is never silently dropped."""
    with pytest.raises(InvalidAction, match="needs a node"):
        actions.shutdown_all().execute()


def test_topics_goes_only_to_a_callable_that_names_it() -> None:
    """`topics=` is given to a parameter of that name, not to a callable that merely takes **kwargs
    (json.dumps(obj, **kw) raised TypeError on 'topics')."""
    context = ActionContext(topics={"/a": 1})

    def named(topics: Any = None) -> Any:
        return dict(topics)

    def loose(**kwargs: Any) -> Any:
        return kwargs

    assert Action(json.dumps, args=([1],)).execute(context) == "[1]"
    assert Action(named).execute(context) == {"/a": 1}
    assert Action(loose).execute(context) == {}


def as_float64(x: Float64Msg) -> float:
    return float(x.data)


def as_pose(p: PoseMsg) -> float:
    return float(p.position.x)


def as_string(s: StringMsg) -> str:
    return str(s.data)


def test_a_parameter_of_another_message_type_is_converted() -> None:
    """Float32 -> Float64: built from the fields found by name and kind; Odometry -> Pose: the one field of that
    type (pose.pose); both survive JSON (a process boundary)."""
    f32 = Topic(name="/f32", msg_type="std_msgs/msg/Float32")
    odom = Topic(name="/odom", msg_type="nav_msgs/msg/Odometry")
    to64 = Action(as_float64).converted_for(f32)
    assert to64.execute(ActionContext(topics={"/f32": RosFloat32(data=2.5)})) == 2.5
    to_pose = Action(as_pose).converted_for(odom)
    assert repr(to_pose.kwargs["p"]) == "</odom.pose.pose: geometry_msgs/msg/Pose>"
    msg = RosOdometry()
    msg.pose.pose.position.x = 3.0
    assert to_pose.execute(ActionContext(topics={"/odom": msg})) == 3.0
    for action, topics in ((to64, {"/f32": RosFloat32(data=-1.5)}), (to_pose, {"/odom": msg})):
        again = Action.from_json(action.to_json(), allowed_functions=[action.name])
        assert again.execute(ActionContext(topics=topics)) == action.execute(ActionContext(topics=topics))


def test_a_message_type_with_no_conversion_is_refused_with_the_fields_named() -> None:
    """Odometry -> String: no field of that type, `data` not found by name and type: refused, naming both."""
    odom = Topic(name="/odom", msg_type="nav_msgs/msg/Odometry")
    with pytest.raises(InvalidAction, match=r"parameter 's' expects std_msgs/msg/String: no conversion from "
                                            r"nav_msgs/msg/Odometry \(the fields data are not found in it by name "
                                            r"and type; its fields are header, child_frame_id, pose, twist\)"):
        Action(as_string).converted_for(odom)


@pytest.mark.parametrize(("source", "target", "field"), [
    ("std_msgs/msg/Int64", "std_msgs/msg/UInt8", "data"),  # 300 would wrap to 44
    ("std_msgs/msg/Float64", "std_msgs/msg/Float32", "data"),  # 1e300 would be inf
    ("std_msgs/msg/UInt8MultiArray", "std_msgs/msg/Int8MultiArray", "data"),  # 200 would not fit
])
def test_a_narrowing_conversion_is_refused(source: str, target: str, field: str) -> None:
    """Built by name and kind only where every source value fits the target's field: no narrowing."""
    from ros_sugar.io.msg_types import import_msg_type

    target_class = import_msg_type(target)

    def takes(x: Any) -> Any:
        return x

    takes.__annotations__ = {"x": target_class}
    with pytest.raises(InvalidAction, match=rf"expects {target}: no conversion from {source} \(the fields "
                                            rf".*{field}.* are not found in it by name and type"):
        Action(takes).converted_for(Topic(name="/n", msg_type=source))
