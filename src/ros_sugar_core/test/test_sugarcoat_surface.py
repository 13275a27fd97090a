"""Sugarcoat's spellings that Sugar keeps: a Topic composed with Conditions (an OnAny leaf), a single non-tuple
Action argument, bare supported type names, `component.status_topic` and the fallback setters. No ROS graph
(one test makes a node, to prove the setters are refused once it exists)."""

from __future__ import annotations

import itertools
from typing import Any

import pytest
from _truth import truth
from rclpy.context import Context
from std_msgs.msg import Float32 as RosFloat32
from std_msgs.msg import Float64MultiArray as RosArray

from ros_sugar.core import Action, ActionContext, Condition, ConditionLogicOp, Event, Fallback, TopicCache
from ros_sugar.core.base_component import BaseComponent
from ros_sugar.core.config import BaseComponentConfig
from ros_sugar.errors import InvalidAction, InvalidConfig, SugarError, UnknownMessageType
from ros_sugar.io import Topic
from ros_sugar.io import supported_types as st
from ros_sugar_msgs.msg import ComponentStatus

status = Topic(name="/status", msg_type="ComponentStatus", data_timeout=1.0)
array = Topic(name="/array", msg_type="Float64MultiArray", data_timeout=None)
EQ = array.msg.data == [1.0, 2.0, 3.0, 4.0]
FIRST, SECOND = RosArray(data=[1.0, 2.0, 3.0, 4.0]), RosArray(data=[5.0, 6.0, 7.0, 8.0])


def _cache(status_at: float | None, msg: Any) -> TopicCache:
    """/status received at `status_at` (None: never), /array holding `msg` (None: nothing)."""
    cache = TopicCache(clock=lambda: 10.0)
    if status_at is not None:
        cache.put("/status", ComponentStatus(), status_at)
    if msg is not None:
        cache.put("/array", msg, 0.0)
    return cache


def _kleene_and(x: bool | None, y: bool | None) -> bool | None:
    return False if False in (x, y) else None if None in (x, y) else True


def _kleene_or(x: bool | None, y: bool | None) -> bool | None:
    return True if True in (x, y) else None if None in (x, y) else False


# the Topic leaf: TRUE fresh (received at 9.5, timeout 1 s, now 10), UNKNOWN stale (at 5) or missing
LEAF = {9.5: True, 5.0: None, None: None}
ARRAY = {id(FIRST): True, id(SECOND): False, id(None): None}


@pytest.mark.parametrize(("status_at", "msg"), list(itertools.product(LEAF, (FIRST, SECOND, None))))
def test_a_topic_in_a_condition_tree_is_its_three_valued_on_any_leaf(status_at: float | None, msg: Any) -> None:
    """status & eq, eq & status, status | eq, ~status: Kleene logic over the Topic's OnAny leaf (fresh: TRUE;
    stale or missing: UNKNOWN, so ~status is never TRUE), with both evaluators."""
    cache = _cache(status_at, msg)
    leaf, eq = LEAF[status_at], ARRAY[id(msg)]
    assert truth(status & EQ, cache) is _kleene_and(leaf, eq)
    assert truth(EQ & status, cache) is _kleene_and(eq, leaf)
    assert truth(status | EQ, cache) is _kleene_or(leaf, eq)
    assert truth(EQ | status, cache) is _kleene_or(eq, leaf)
    assert truth(~status, cache) is (None if leaf is None else not leaf)
    assert truth(status & array, cache) is _kleene_and(leaf, None if msg is None else True)


def test_topic_compositions_build_the_trees_sugarcoat_builds_and_round_trip_through_json() -> None:
    """A Topic leaf is the `any` leaf of Event(topic); AND/OR stay flat; every tree writes and loads back."""
    assert (status & EQ).logic is ConditionLogicOp.AND
    assert [c.operator for c in (status & EQ).conditions] == ["any", "eq"]
    assert status.any() == Condition.leaf(status, (), "any") == Event(status).condition
    flat = status & EQ & array
    assert flat.logic is ConditionLogicOp.AND and len(flat.conditions) == 3
    assert (status | array) == Event(status).condition | Event(array).condition
    for cond in (status & EQ, EQ | status, ~status, ~(EQ & status) | array, status & array):
        back = Condition.from_json(cond.to_json())
        assert back == cond and str(back) == str(cond)
        event = Event(cond, on_change=True, name="composed")
        assert Event.from_json(event.to_json()).condition == cond


def test_a_topic_composes_only_with_conditions_and_topics() -> None:
    """Topic & 3, Topic | "x", and `and`/`or` on a composition raise TypeError."""
    for bad in (3, "x", None, 1.5):
        with pytest.raises(TypeError):
            status & bad
        with pytest.raises(TypeError):
            status | bad
    with pytest.raises(TypeError):
        bool(status & EQ)


def record(value: Any) -> Any:
    return value


def test_an_action_takes_a_single_non_tuple_argument() -> None:
    """args=x is args=(x,) for any x that is not a tuple or list (Sugarcoat's Union[Tuple, List, Any]); a
    topic field as the one argument is read from the triggering data; lists and tuples still spread."""
    topic = Topic(name="/f", msg_type="Float32")
    assert Action(record, args=5).args == (5,)
    assert Action(record, args="hello").args == ("hello",)
    assert Action(record, args={"a": 1}).args == ({"a": 1},)
    assert Action(record, args=None).args == (None,)
    assert Action(record, args=[1, 2]).args == (1, 2) == Action(record, args=(1, 2)).args
    action = Action(record, args=topic.msg.data)
    assert action.execute(ActionContext(topics={"/f": RosFloat32(data=0.5)})) == 0.5
    back = Action.from_json(action.to_json(), allowed_functions=[f"{__name__}:record"])
    assert back.execute(ActionContext(topics={"/f": RosFloat32(data=2.5)})) == 2.5


@pytest.mark.parametrize("name", [n for n in st.__all__ if n != "SupportedType"])
def test_every_supported_type_resolves_by_its_bare_name(name: str) -> None:
    """Topic(msg_type="Float32") is Topic(msg_type=Float32): the wrapper's ROS class, written as pkg/msg/Type."""
    wrapper = getattr(st, name)
    topic = Topic(name="/t", msg_type=name)
    assert topic.msg_type is wrapper.ros_type() is Topic(name="/t", msg_type=wrapper).msg_type
    assert topic.to_dict()["msg_type"] == wrapper.ros_type_name
    assert Topic.from_dict(topic.to_dict()) == topic


@pytest.mark.parametrize("bad", ["Floot", "float32", "SupportedType", "Twist2", "Trigger", "import_msg_type"])
def test_an_unknown_bare_type_name_is_refused_listing_what_is_accepted(bad: str) -> None:
    """A bare name outside ros_sugar.io.supported_types: UnknownMessageType naming it and every accepted name."""
    with pytest.raises(UnknownMessageType) as err:
        Topic(name="/t", msg_type=bad)
    text = str(err.value)
    assert f"{bad!r}" in text and "'pkg/msg/Type'" in text
    assert all(n in text for n in ("Float32", "Odometry", "ComponentStatus", "LaserScan"))
    assert "SupportedType," not in text
    assert Topic(name="/t", msg_type="nav_msgs/msg/Odometry").msg_type is st.Odometry.ros_type()


class Worker(BaseComponent):
    def _execution_step(self) -> None:
        pass


def _reset(worker: Worker) -> bool:
    return True


def test_status_topic_is_the_components_heartbeat_topic() -> None:
    """<name>/status, ComponentStatus, stale after heartbeat_timeout; events on it build and round-trip."""
    worker = Worker("worker", config=BaseComponentConfig(heartbeat_timeout=2.0))
    topic = worker.status_topic
    assert (topic.name, topic.msg_type, topic.data_timeout) == ("worker/status", ComponentStatus, 2.0)
    event = Event(topic.msg.status == ComponentStatus.STATUS_FAILURE_ALGORITHM_LEVEL, on_change=True)
    assert Event.from_json(event.to_json()).condition == event.condition
    assert Event(worker.status_topic).condition == topic.any()


SETTERS = {"on_fail": "on_any_fail", "on_system_fail": "on_system_fail", "on_component_fail": "on_component_fail",
           "on_algorithm_fail": "on_algorithm_fail", "on_giveup": "on_giveup"}


@pytest.mark.parametrize("setter", SETTERS)
def test_each_fallback_setter_sets_its_slot(setter: str) -> None:
    """component.on_X(action, max_retries=) is fallbacks.<slot> = Fallback(action, max_retries); the default
    retries are Sugarcoat's (None: forever; on_giveup: 1); the other slots are untouched."""
    worker = Worker("worker")
    before = worker.fallbacks
    action = Action(worker.broadcast_status)
    getattr(worker, setter)(action)
    slot = SETTERS[setter]
    assert getattr(worker.fallbacks, slot) == Fallback(action, max_retries=1 if setter == "on_giveup" else None)
    getattr(worker, setter)([action, action], max_retries=3)
    assert getattr(worker.fallbacks, slot) == Fallback([action, action], max_retries=3)
    others = [s for s in SETTERS.values() if s != slot]
    assert all(getattr(worker.fallbacks, s) == getattr(before, s) for s in others)


def test_fallback_setters_refuse_bad_input_naming_the_component_and_change_nothing(ros_context: Context) -> None:
    """A bad max_retries or a non-Action: InvalidAction naming the component and the slot, fallbacks unchanged;
    once the node started: InvalidConfig (read-only)."""
    worker = Worker("worker")
    before = worker.fallbacks
    for bad_call in (lambda: worker.on_fail(Action(worker.broadcast_status), max_retries=0),
                     lambda: worker.on_giveup("restart"),  # type: ignore[arg-type]
                     lambda: worker.on_algorithm_fail([])):
        with pytest.raises(InvalidAction, match="component 'worker': on_"):
            bad_call()
        assert worker.fallbacks == before
    worker.init_node(context=ros_context)
    try:
        with pytest.raises(InvalidConfig, match="read-only once the node started"):
            worker.on_component_fail(Action(worker.broadcast_status))
    finally:
        worker.destroy_node()


def test_every_refusal_is_a_sugar_error() -> None:
    """The errors above are SugarErrors (one except clause catches them all)."""
    for bad in (lambda: Topic(name="/t", msg_type="Nope"), lambda: Worker("w").on_fail(Action(record), 0)):
        with pytest.raises(SugarError):
            bad()
