"""Short actions run inline on the Monitor's executor thread; one that overruns its budget goes back to a
worker thread, and the next firings still arrive. `InlinePolicy` (pure) and the Monitor with real rclpy."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator

import pytest
from rclpy.context import Context
from rclpy.node import Node
from std_msgs.msg import Float32

from ros_sugar import actions
from ros_sugar.core import Action, Event
from ros_sugar.errors import InvalidConfig
from ros_sugar.io import Topic
from ros_sugar.io.qos import QoSConfig
from ros_sugar.testing import Recorder, Spinning, wait_for
from ros_sugar_monitor import Monitor
from ros_sugar_monitor._inline import TRIALS, WAITED, InlinePolicy
from ros_sugar_msgs.msg import EventTrace

WAIT = 15.0


def test_an_action_runs_inline_after_trials_fast_worker_runs_in_a_row() -> None:
    policy = InlinePolicy(budget=0.001)
    key = ("event", 0)
    for _ in range(TRIALS - 1):
        assert not policy.inline(key)
        assert policy.ran(key, 0.0001, inline=False) is False
    assert policy.ran(key, 0.01, inline=False) is False  # a slow worker run: the streak starts again
    for _ in range(TRIALS):
        assert not policy.inline(key)
        policy.ran(key, 0.0001, inline=False)
    assert policy.inline(key)


def test_an_inline_overrun_goes_back_to_the_workers_said_once() -> None:
    policy = InlinePolicy(budget=0.001)
    key = ("event", 0)
    for _ in range(TRIALS):
        policy.ran(key, 0.0001, inline=False)
    assert policy.inline(key)
    assert policy.ran(key, 0.5, inline=True) is True  # moved: the caller says so
    assert not policy.inline(key)
    for _ in range(TRIALS):
        policy.ran(key, 0.0001, inline=False)
    assert policy.inline(key)
    assert policy.ran(key, None, inline=True) is False  # moved again (a time-out), not said twice
    assert not policy.inline(key)


def test_a_slow_action_never_runs_inline_nor_anything_with_a_zero_budget() -> None:
    policy = InlinePolicy(budget=0.001)
    for _ in range(10):
        policy.ran("slow", 0.5, inline=False)
    assert not policy.inline("slow")
    off = InlinePolicy(budget=0.0)
    off.always("remote")
    for _ in range(10):
        off.ran("fast", 0.0, inline=False)
    assert not off.inline("fast") and not off.inline("remote")
    policy.always("remote")  # a request sent returns at once: inline from the first firing
    assert policy.inline("remote") and policy.ran("remote", 1.0, inline=True) is False and policy.inline("remote")


def test_a_run_that_waited_is_not_fast_however_short() -> None:
    """A function that waits for a service's answer (delivered by the executor thread it would then block)
    returns within the budget on a worker, but most of that time off its CPU: it never runs inline."""
    policy = InlinePolicy(budget=0.001)
    for _ in range(10):
        policy.ran("waits", 0.0005, inline=False, waited=0.0004)
    assert not policy.inline("waits")
    for _ in range(TRIALS):
        policy.ran("computes", 0.0005, inline=False, waited=WAITED / 2)
    assert policy.inline("computes")


def test_builtins_that_wait_for_an_answer_never_run_inline() -> None:
    level = Topic(name="/inline_builtins", msg_type="std_msgs/msg/Float32")
    event = Event(level.msg.data >= 0.0, name="every")
    monitor = Monitor(events_actions={event: [actions.restart(component="far"), actions.log(msg="x"),
                                              actions.update_parameter(component="far", param_name="p",
                                                                       new_value=1)]})
    for i in range(3):
        for _ in range(TRIALS):
            monitor._inline.ran((event.id, i), 0.0, inline=False)
    assert [monitor._inline.inline((event.id, i)) for i in range(3)] == [False, True, False]


def test_a_bad_inline_budget_is_refused_naming_the_field() -> None:
    for bad in (-1.0, True, "1", 5.0):
        with pytest.raises(InvalidConfig, match="inline_budget"):
            Monitor(inline_budget=bad, action_timeout=5.0)


@pytest.fixture
def source(ros_context: Context) -> Iterator[Node]:
    node = Node("inline_source", context=ros_context)
    yield node
    node.destroy_node()


def test_an_overrun_moves_the_action_off_the_executor_and_the_next_firings_arrive(
        ros_context: Context, source: Node, capfd: pytest.CaptureFixture[str]) -> None:
    """Fast runs: the first TRIALS on workers, then on the executor thread. The run for value 5 takes 0.3 s
    (budget 50 ms): the next firings, published meanwhile, all run, on workers again; one WARN line."""
    ran: list[tuple[float, str]] = []

    def act(value: float) -> bool:
        if value == 5.0:
            time.sleep(0.3)
        ran.append((value, threading.current_thread().name))
        return True

    level = Topic(name="/inline_level", msg_type="std_msgs/msg/Float32", qos_profile=QoSConfig(depth=100))
    monitor = Monitor(events_actions={Event(level.msg.data >= 0.0, name="every"): Action(act)},
                      inline_budget=0.05)
    monitor.init_node(context=ros_context)
    traces = Recorder(source, EventTrace, "/sugar/events", depth=100)
    pub = source.create_publisher(Float32, "/inline_level", 100)
    try:
        with Spinning(ros_context, monitor, source):
            wait_for(lambda: pub.get_subscription_count() > 0, WAIT, what="the monitor on /inline_level")
            for k in range(6):
                pub.publish(Float32(data=float(k)))
                # its outcome told (after the run was counted by the policy), or run 5 started
                wait_for(lambda: monitor.actions_run == k + 1 or (k == 5 and monitor._dispatcher.firings == 6),  # noqa: B023
                         WAIT, what=f"run {k}")
            for k in range(6, 9):  # published while the run of 5 holds the executor thread
                pub.publish(Float32(data=float(k)))
            wait_for(lambda: len(ran) == 9, WAIT, what="every firing run")
            wait_for(lambda: len(traces.snapshot()) == 9, WAIT, what="9 traces")
    finally:
        monitor.destroy_node()
    where = dict(ran)
    workers = {v for v, name in where.items() if name.startswith("monitor-actions")}
    assert workers >= {0.0, 1.0, 2.0} and not workers & {3.0, 4.0, 5.0}, ran  # inline once seen fast
    assert {6.0, 7.0, 8.0} <= workers, ran  # moved back after the overrun
    assert sorted(where) == [float(k) for k in range(9)] and all(t.success for t in traces.snapshot())
    err = capfd.readouterr().err
    assert len([x for x in err.splitlines() if "on the executor thread (budget 50 ms)" in x]) == 1, err[-2000:]


def test_no_firing_is_lost_below_capacity(ros_context: Context, source: Node) -> None:
    """A burst of 300 messages on an event on every message, its action inline: 300 runs, 300 traces."""
    ran: list[float] = []

    def keep(value: float) -> bool:
        ran.append(value)
        return True

    level = Topic(name="/inline_burst", msg_type="std_msgs/msg/Float32", qos_profile=QoSConfig(depth=400))
    monitor = Monitor(events_actions={Event(level.msg.data >= 0.0, name="burst"): Action(keep)})
    monitor.init_node(context=ros_context)
    traces = Recorder(source, EventTrace, "/sugar/events", depth=400)
    pub = source.create_publisher(Float32, "/inline_burst", 400)
    try:
        with Spinning(ros_context, monitor, source):
            wait_for(lambda: pub.get_subscription_count() > 0, WAIT, what="the monitor on /inline_burst")
            for k in range(TRIALS):  # seen fast on the workers first
                pub.publish(Float32(data=float(k)))
                wait_for(lambda: monitor.actions_run == k + 1, WAIT, what=f"trial run {k}")  # noqa: B023
            assert monitor._inline.inline((monitor.events[0].id, 0))
            for k in range(TRIALS, 300):
                pub.publish(Float32(data=float(k)))
            wait_for(lambda: len(ran) == 300, WAIT, what="300 runs")
            wait_for(lambda: len(traces.snapshot()) == 300, WAIT, what="300 traces")
    finally:
        monitor.destroy_node()
    assert sorted(ran) == [float(k) for k in range(300)]
    assert monitor.actions_run == 300 and monitor.action_failures == 0 and monitor._drops.total == 0
