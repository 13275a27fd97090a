"""`Monitor(...)` in this process, with local functions, coroutines and a local component (threaded mode)."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from typing import Any

import pytest
from rclpy.context import Context
from rclpy.node import Node
from std_msgs.msg import Float32

from ros_sugar.core import Action, Event
from ros_sugar.core.base_component import BaseComponent
from ros_sugar.io import Topic
from ros_sugar.testing import Recorder, Spinning, wait_for
from ros_sugar.utils import component_action
from ros_sugar_monitor import Monitor
from ros_sugar_msgs.msg import EventTrace

WAIT = 10.0


class Calls:
    """What the actions were called with, from whichever thread."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self.items: list[Any] = []

    def add(self, item: Any) -> bool:
        with self._lock:
            self.items.append(item)
        return True

    def snapshot(self) -> list[Any]:
        with self._lock:
            return list(self.items)


class Local(BaseComponent):
    def __init__(self, name: str, calls: Calls) -> None:
        super().__init__(name)
        self.calls = calls

    @component_action
    def note(self, value: float, tag: str = "") -> bool:
        return self.calls.add((self.component_name, value, tag, threading.current_thread().name))


@pytest.fixture
def source(ros_context: Context) -> Iterator[Node]:
    node = Node("source", context=ros_context)
    yield node
    node.destroy_node()


def _publish(node: Node, topic: str, values: list[float], monitor: Monitor) -> None:
    pub = node.create_publisher(Float32, topic, 10)
    wait_for(lambda: pub.get_subscription_count() > 0, WAIT, what=f"the monitor on {topic}")
    for value in values:
        pub.publish(Float32(data=value))


def test_local_function_coroutine_and_component_get_the_triggering_value(ros_context: Context,
                                                                        source: Node) -> None:
    """A function (value converted from the single topic), a coroutine and a local component method (a
    positional topic argument) all run off the executor thread with the value that fired, in order."""
    calls = Calls()
    level = Topic(name="/level_a", msg_type="std_msgs/msg/Float32")

    def plain(value: float) -> bool:
        return calls.add(("plain", value, threading.current_thread().name))

    async def coro(topics: Any = None) -> bool:
        return calls.add(("coro", float(topics["/level_a"].data)))

    local = Local("local_one", calls)
    local.init_node(context=ros_context)
    low = Event(level.msg.data < 5.0, name="low")
    monitor = Monitor(events_actions={low: [Action(plain), Action(coro), Action(local.note, args=(level.msg.data,),
                                                                                   kwargs={"tag": "t"})]},
                      component_instances={"local_one": local})
    monitor.init_node(context=ros_context)
    traces = Recorder(source, EventTrace, "/sugar/events")
    try:
        with Spinning(ros_context, monitor, source):
            _publish(source, "/level_a", [7.0, 4.0], monitor)
            wait_for(lambda: len(traces.snapshot()) >= 3, WAIT, what="three traces")
        items = calls.snapshot()
        assert [i[:2] for i in items] == [("plain", 4.0), ("coro", 4.0), ("local_one", 4.0)]
        assert items[2][2] == "t"
        assert all(i[-1].startswith("monitor-actions") for i in (items[0], items[2]))
        assert [t.action_name for t in traces.snapshot()] == ["test_monitor_node:test_local_function_coroutine_and_"
                                                              "component_get_the_triggering_value.<locals>.plain",
                                                              "test_monitor_node:test_local_function_coroutine_and_"
                                                              "component_get_the_triggering_value.<locals>.coro",
                                                              "local_one.note"]
        assert all(t.success for t in traces.snapshot())
    finally:
        monitor.destroy_node()
        local.destroy_node()


def test_stale_data_does_not_fire(ros_context: Context, source: Node) -> None:
    """An AND over two topics does not fire when one side's data is older than its data_timeout; it fires
    once both are fresh again."""
    calls = Calls()
    a = Topic(name="/stale_a", msg_type="std_msgs/msg/Float32", data_timeout=0.3)
    b = Topic(name="/stale_b", msg_type="std_msgs/msg/Float32", data_timeout=None)
    both = Event((a.msg.data > 0.0) & (b.msg.data > 0.0), name="both")

    def hit(topics: Any = None) -> bool:
        return calls.add((topics["/stale_a"].data, topics["/stale_b"].data))

    monitor = Monitor(events_actions={both: Action(hit)})
    monitor.init_node(context=ros_context)
    traces = Recorder(source, EventTrace, "/sugar/events")
    try:
        with Spinning(ros_context, monitor, source):
            _publish(source, "/stale_a", [1.0], monitor)
            wait_for(lambda: monitor._dispatcher.messages >= 1, WAIT, what="/stale_a received")
            time.sleep(0.4)  # the passage of time is the input here: /stale_a goes stale
            _publish(source, "/stale_b", [2.0], monitor)
            wait_for(lambda: monitor._dispatcher.messages >= 2, WAIT, what="/stale_b received")
            assert monitor._dispatcher.firings == 0
            _publish(source, "/stale_a", [3.0], monitor)
            wait_for(lambda: traces.snapshot(), WAIT, what="the firing once both are fresh")
        assert calls.snapshot() == [(3.0, 2.0)]
    finally:
        monitor.destroy_node()


def test_a_timed_out_action_is_traced_and_the_next_one_runs(ros_context: Context, source: Node) -> None:
    """An action past its deadline is reported as timed out (trace and count); the event's next action runs."""
    calls = Calls()
    release = threading.Event()
    level = Topic(name="/level_t", msg_type="std_msgs/msg/Float32")

    def stuck() -> bool:
        release.wait()
        return True

    def after() -> bool:
        return calls.add("after")

    monitor = Monitor(events_actions={Event(level, name="any"): [Action(stuck), Action(after)]}, action_timeout=0.2)
    monitor.init_node(context=ros_context)
    traces = Recorder(source, EventTrace, "/sugar/events")
    try:
        with Spinning(ros_context, monitor, source):
            _publish(source, "/level_t", [1.0], monitor)
            wait_for(lambda: len(traces.snapshot()) >= 2, WAIT, what="two traces")
        first, second = traces.snapshot()[:2]
        assert not first.success and "timed out after 0.2s" in first.outcome and first.event_name == "any"
        assert second.success and calls.snapshot() == ["after"]
        assert monitor.action_failures == 1 and monitor.actions_run == 2
    finally:
        release.set()
        monitor.destroy_node()


def test_hold_for_fires_from_the_wake_timer_without_another_message(ros_context: Context, source: Node) -> None:
    """One message TRUE, held 0.3 s: the Monitor's wake timer fires the event then, with no new message."""
    calls = Calls()
    level = Topic(name="/level_h", msg_type="std_msgs/msg/Float32", data_timeout=None)

    def held(value: float) -> bool:
        return calls.add(value)

    monitor = Monitor(events_actions={Event(level.msg.data > 0.0, hold_for=0.3, name="held"): Action(held)})
    monitor.init_node(context=ros_context)
    traces = Recorder(source, EventTrace, "/sugar/events")
    try:
        with Spinning(ros_context, monitor, source):
            _publish(source, "/level_h", [2.0], monitor)
            trace = wait_for(lambda: traces.snapshot(), WAIT, what="the held firing")[0]
        assert calls.snapshot() == [2.0] and monitor._dispatcher.messages == 1
        assert trace.success and trace.latency_s < 0.1  # measured from the wake, not from the message
    finally:
        monitor.destroy_node()
