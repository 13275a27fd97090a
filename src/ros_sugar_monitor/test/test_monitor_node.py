"""`Monitor(...)` in this process, with local functions, coroutines and a local component (threaded mode)."""

from __future__ import annotations

import contextlib
import json
import threading
import time
from collections.abc import Iterator
from typing import Any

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


@contextlib.contextmanager
def _running(ros_context: Context, monitor: Monitor, source: Node) -> Iterator[Recorder]:
    """`monitor`'s node made and spun with `source`; yields the recorder of its traces; destroyed after."""
    monitor.init_node(context=ros_context)
    traces = Recorder(source, EventTrace, "/sugar/events")
    try:
        with Spinning(ros_context, monitor, source):
            yield traces
    finally:
        monitor.destroy_node()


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
    try:
        with _running(ros_context, monitor, source) as traces:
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
    with _running(ros_context, monitor, source) as traces:
        _publish(source, "/stale_a", [1.0], monitor)
        wait_for(lambda: monitor._dispatcher.messages >= 1, WAIT, what="/stale_a received")
        time.sleep(0.4)  # the passage of time is the input here: /stale_a goes stale
        _publish(source, "/stale_b", [2.0], monitor)
        wait_for(lambda: monitor._dispatcher.messages >= 2, WAIT, what="/stale_b received")
        assert monitor._dispatcher.firings == 0
        _publish(source, "/stale_a", [3.0], monitor)
        wait_for(lambda: traces.snapshot(), WAIT, what="the firing once both are fresh")
    assert calls.snapshot() == [(3.0, 2.0)]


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
    try:
        with _running(ros_context, monitor, source) as traces:
            _publish(source, "/level_t", [1.0], monitor)
            wait_for(lambda: len(traces.snapshot()) >= 2, WAIT, what="two traces")
        first, second = traces.snapshot()[:2]
        assert not first.success and "timed out after 0.2s" in first.outcome and first.event_name == "any"
        assert second.success and calls.snapshot() == ["after"]
        assert monitor.action_failures == 1 and monitor.actions_run == 2
    finally:
        release.set()


def test_hold_for_fires_from_the_wake_timer_without_another_message(ros_context: Context, source: Node) -> None:
    """One message TRUE, held 0.3 s: the Monitor's wake timer fires the event then, with no new message."""
    calls = Calls()
    level = Topic(name="/level_h", msg_type="std_msgs/msg/Float32", data_timeout=None)

    def held(value: float) -> bool:
        return calls.add(value)

    monitor = Monitor(events_actions={Event(level.msg.data > 0.0, hold_for=0.3, name="held"): Action(held)})
    with _running(ros_context, monitor, source) as traces:
        _publish(source, "/level_h", [2.0], monitor)
        trace = wait_for(lambda: traces.snapshot(), WAIT, what="the held firing")[0]
    assert calls.snapshot() == [2.0] and monitor._dispatcher.messages == 1
    assert trace.success and trace.latency_s < 0.1  # measured from the wake, not from the message


def test_the_wake_timer_takes_a_time_however_far_ahead(ros_context: Context) -> None:
    """A wake-up centuries ahead (rclpy's timer takes an int64 of nanoseconds) sets the timer, no error."""
    from ros_sugar_monitor._wake_timer import WakeTimer as _WakeTimer

    node = Node("waker", context=ros_context)
    fired: list[bool] = []
    wake = _WakeTimer(node, lambda: fired.append(True))
    for ahead in (1e10, 1e300):
        wake.at(time.monotonic() + ahead)
    wake.at(time.monotonic() + 0.01)
    with Spinning(ros_context, node):
        wait_for(lambda: fired, WAIT, what="the near wake-up")
    node.destroy_node()


def test_an_on_any_trace_carries_the_message_or_for_a_large_one_its_type_and_size(ros_context: Context,
                                                                                  source: Node) -> None:
    """OnAny reads the whole message: a small one is in the trace's values; one serialized beyond
    TRACE_MESSAGE_BYTES is named by type and size only."""
    from std_msgs.msg import Float32MultiArray

    from ros_sugar_monitor._trace_values import TRACE_MESSAGE_BYTES

    small = Topic(name="/any_small", msg_type="std_msgs/msg/Float32")
    large = Topic(name="/any_large", msg_type="std_msgs/msg/Float32MultiArray")
    monitor = Monitor(events_actions={Event(small, name="small"): Action(lambda: True),
                                      Event(large, name="large"): Action(lambda: True)})
    with _running(ros_context, monitor, source) as traces:
        _publish(source, "/any_small", [1.5], monitor)
        pub = source.create_publisher(Float32MultiArray, "/any_large", 10)
        wait_for(lambda: pub.get_subscription_count() > 0, WAIT, what="the monitor on /any_large")
        pub.publish(Float32MultiArray(data=[0.5] * TRACE_MESSAGE_BYTES))
        wait_for(lambda: len(traces.snapshot()) >= 2, WAIT, what="both traces")
    by_name = {t.event_name: json.loads(t.values_json) for t in traces.snapshot()}
    assert by_name["small"] == {"/any_small": {"$msg": "std_msgs/msg/Float32", "fields": {"data": 1.5}}}
    large_value = by_name["large"]["/any_large"]
    assert large_value["$msg"] == "std_msgs/msg/Float32MultiArray" and "fields" not in large_value
    assert large_value["bytes"] > 4 * TRACE_MESSAGE_BYTES


def test_shutdown_all_without_a_launcher_fails_saying_so_and_the_monitor_goes_on(ros_context: Context,
                                                                                source: Node) -> None:
    """A process-level action with no Launcher listening: a failed trace naming why; later events still run."""
    from ros_sugar import actions

    calls = Calls()
    level = Topic(name="/level_s", msg_type="std_msgs/msg/Float32")
    monitor = Monitor(events_actions={Event(level.msg.data > 5.0, name="finish"): actions.shutdown_all(),
                                      Event(level.msg.data < 5.0, name="low"): Action(lambda: calls.add("low"))})
    with _running(ros_context, monitor, source) as traces:
        _publish(source, "/level_s", [9.0, 1.0], monitor)
        wait_for(lambda: len(traces.snapshot()) >= 2, WAIT, what="both traces")
    finish = next(t for t in traces.snapshot() if t.event_name == "finish")
    assert not finish.success and "nothing listens on '/sugar/shutdown'" in finish.outcome
    assert calls.snapshot() == ["low"] and monitor.action_failures == 1


def test_a_component_the_launcher_says_it_started_gets_the_start_grace_again(ros_context: Context,
                                                                            source: Node) -> None:
    """A component heard once, then silent: a `/sugar/started` with its name (the Launcher started a new
    process) makes it STARTING; announced again before it is heard (a crash loop, a spoofer), its grace is
    not extended: NEVER_HEARD once it ends. A name not watched is ignored."""
    from std_msgs.msg import String

    from ros_sugar_monitor.health import Health, RestartPolicy
    from ros_sugar_monitor.monitor import STARTED_QOS, STARTED_TOPIC
    from ros_sugar_msgs.msg import ComponentStatus

    monitor = Monitor(components={"ghost": 0.3},
                      health_policy=RestartPolicy(start_grace=0.5, lifecycle_deadline=60.0, respawn=False))

    def health() -> Health:
        return Health(monitor.verdicts()[0].health)

    with _running(ros_context, monitor, source):
        status = source.create_publisher(ComponentStatus, "/ghost/status", 10)
        wait_for(lambda: status.get_subscription_count() > 0, WAIT, what="the monitor on /ghost/status")
        status.publish(ComponentStatus(status=ComponentStatus.STATUS_HEALTHY))
        wait_for(lambda: health() is Health.SILENT, WAIT, what="the ghost heard, then silent")
        pub = source.create_publisher(String, STARTED_TOPIC, STARTED_QOS)
        wait_for(lambda: pub.get_subscription_count() > 0, WAIT, what="the monitor on /sugar/started")
        pub.publish(String(data="someone_else"))
        pub.publish(String(data="ghost"))
        wait_for(lambda: health() is Health.STARTING, WAIT, what="the ghost STARTING")
        announced = time.monotonic()
        while health() is Health.STARTING and time.monotonic() < announced + WAIT:
            pub.publish(String(data="ghost"))  # again and again, never heard: the grace does not grow
            time.sleep(0.05)  # pacing the spoofer, not a wait for a result
        assert health() is Health.NEVER_HEARD


def test_a_1khz_burst_fires_every_edge_exactly_once_in_order(ros_context: Context, source: Node) -> None:
    """1,000 messages at 1 kHz alternating 0, 1 (a rising edge every other message): the on_change event
    fires exactly 500 times, and each firing's action gets the value of its own message: none lost, none
    duplicated (actions of different firings run on a pool, so their order is not asserted)."""
    from std_msgs.msg import Float32 as RosFloat32

    from ros_sugar.io.qos import QoSConfig

    calls = Calls()
    signal_topic = Topic(name="/edges", msg_type="std_msgs/msg/Float32", qos_profile=QoSConfig(depth=1000))
    rising = Event(signal_topic.msg.data > 0.5, on_change=True, name="rising")

    def record(value: float) -> bool:
        return calls.add(value)

    monitor = Monitor(events_actions={rising: Action(record)})
    with _running(ros_context, monitor, source):
        pub = source.create_publisher(RosFloat32, "/edges", 1000)
        wait_for(lambda: pub.get_subscription_count() > 0, WAIT, what="the monitor on /edges")
        period, next_at = 0.001, time.monotonic()
        for i in range(1000):
            # odd messages are the edges; each carries its index so that order and identity show
            pub.publish(RosFloat32(data=float(i) if i % 2 else 0.0))
            next_at += period
            time.sleep(max(0.0, next_at - time.monotonic()))  # pacing the publisher, not a wait
        wait_for(lambda: monitor._dispatcher.messages >= 1000, WAIT, what="all 1000 messages evaluated")
        wait_for(lambda: len(calls.snapshot()) >= 500, WAIT, what="500 actions")
    assert monitor._dispatcher.messages == 1000 and monitor._dispatcher.firings == 500
    assert sorted(calls.snapshot()) == [float(i) for i in range(1, 1000, 2)]


class Flapping(BaseComponent):
    """Fails 80% of every 0.5 s and is healthy the rest, whatever is done to it (a restart does not fix it)."""

    def _execution_step(self) -> None:
        if time.monotonic() % 0.5 < 0.4:
            self.health_status.set_fail_component(msg="flaps")
        else:
            self.health_status.set_healthy()


def _diagnostic(arrays: Recorder, name: str) -> Any:
    for array in reversed(arrays.snapshot()):
        for status in array.status:
            if status.name == name:
                return status
    return None


def test_a_flapping_local_component_is_restarted_by_the_policy_then_given_up(ros_context: Context,
                                                                              source: Node) -> None:
    """A real component failing 80% of the time with HEALTHY heartbeats between (threaded, one process),
    RestartPolicy(failure_timeout=1.0): the Monitor restarts it, max_retries (3) times, then gives up: ERROR in
    /diagnostics, and one closed "gave_up" record (source monitor, 3 attempts) on sugar/recoveries."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

    from ros_sugar.core import Backoff
    from ros_sugar.core.config import BaseComponentConfig
    from ros_sugar_monitor.health import RestartPolicy
    from ros_sugar_msgs.msg import RecoveryEpisode

    flapper = Flapping("flapper", config=BaseComponentConfig(loop_rate=50.0, status_rate=10.0))
    flapper.init_node(context=ros_context)
    policy = RestartPolicy(failure_timeout=1.0, start_grace=5.0, lifecycle_deadline=1.0, respawn=False,
                           max_retries=3, backoff=Backoff(initial=0.1, factor=1.0, max_delay=0.1))
    monitor = Monitor(components={"flapper": 1.0}, health_policy=policy, component_instances={"flapper": flapper})
    records = Recorder(source, RecoveryEpisode, "/sugar/recoveries", depth=100)
    diagnostics = Recorder(source, DiagnosticArray, "/diagnostics")
    try:
        assert flapper.drive_lifecycle("start")
        with _running(ros_context, monitor, source):
            wait_for(lambda: monitor.verdicts()[0].gave_up, 30.0, what="the flapper given up")
            verdict = monitor.verdicts()[0]
            assert verdict.restarts == 3 and "gave up after 3 restart(s)" in verdict.detail, verdict
            closed = wait_for(lambda: [r for r in records.snapshot() if r.closed], WAIT, what="the closing record")
            status = wait_for(lambda: (s := _diagnostic(diagnostics, "sugar/flapper")) is not None
                              and s.level == DiagnosticStatus.ERROR and s, WAIT, what="ERROR in /diagnostics")
        (record,) = closed
        assert (record.source, record.state, record.component, record.episode) == ("monitor", "gave_up", "flapper", 1)
        assert [a.action for a in record.attempts] == ["lifecycle restart"] * 3
        assert [a.outcome for a in record.attempts] == ["unverified"] * 3
        assert "failing" in record.trigger and "give-up" in record.escalations
        assert "given up" in status.message
        values = {kv.key: kv.value for kv in status.values}
        assert values["recoveries"] == "1" and values["recoveries_gave_up"] == "1"
        assert values["last_recovery"] == "given up"
    finally:
        flapper.destroy_node()


def test_a_healthy_status_of_a_foreign_instance_does_not_keep_a_silent_component_alive(ros_context: Context,
                                                                                       source: Node) -> None:
    """The Launcher announced "ghost real-1"; the real ghost is heard once, then silent; another publisher
    sends HEALTHY statuses with instance id "stale-0" on /ghost/status all along: the verdict is SILENT."""
    from std_msgs.msg import String

    from ros_sugar_monitor.health import Health, RestartPolicy
    from ros_sugar_monitor.monitor import STARTED_QOS, STARTED_TOPIC
    from ros_sugar_msgs.msg import ComponentStatus

    monitor = Monitor(components={"ghost": 0.5},
                      health_policy=RestartPolicy(start_grace=30.0, lifecycle_deadline=60.0, respawn=False))
    spoofer = Node("spoofer", context=ros_context)
    try:
        with _running(ros_context, monitor, source):
            status = source.create_publisher(ComponentStatus, "/ghost/status", 10)
            started = source.create_publisher(String, STARTED_TOPIC, STARTED_QOS)
            stale = spoofer.create_publisher(ComponentStatus, "/ghost/status", 10)
            wait_for(lambda: status.get_subscription_count() and started.get_subscription_count(), WAIT,
                     what="the monitor's subscriptions")
            started.publish(String(data="ghost real-1"))
            wait_for(lambda: monitor._health.expected_instance("ghost") == "real-1", WAIT, what="the announcement")
            status.publish(ComponentStatus(status=ComponentStatus.STATUS_HEALTHY, instance_id="real-1"))
            wait_for(lambda: monitor.verdicts()[0].health is Health.ALIVE, WAIT, what="the ghost ALIVE")
            with Spinning(ros_context, spoofer):
                spoofer.create_timer(0.05, lambda: stale.publish(ComponentStatus(
                    status=ComponentStatus.STATUS_HEALTHY, instance_id="stale-0")))
                verdict = wait_for(lambda: (v := monitor.verdicts()[0]).health is Health.SILENT and v, WAIT,
                                   what="the ghost SILENT despite the stale instance's heartbeats")
                assert verdict.age is not None and verdict.age >= 0.5
                wait_for(lambda: stale.get_subscription_count() > 0, WAIT, what="the stale publisher matched")
                heard_since = monitor.verdicts()[0].age
                wait_for(lambda: (monitor.verdicts()[0].age or 0.0) > (heard_since or 0.0) + 0.5, WAIT,
                         what="0.5 s more of the stale heartbeats")
                assert monitor.verdicts()[0].health is Health.SILENT
    finally:
        spoofer.destroy_node()


def test_a_give_up_of_another_source_is_error_in_diagnostics_until_healthy(ros_context: Context,
                                                                            source: Node) -> None:
    """A closed "gave_up" record of the Launcher on sugar/recoveries for a watched, failing component: ERROR in
    /diagnostics, "given up", counted; once the component is heard healthy after it: OK again."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

    from ros_sugar.core.recovery_record import EpisodeRecord
    from ros_sugar_msgs.msg import ComponentStatus, RecoveryEpisode

    monitor = Monitor(components={"crasher": 2.0})
    diagnostics = Recorder(source, DiagnosticArray, "/diagnostics")
    level = {"value": ComponentStatus.STATUS_FAILURE_SYSTEM_LEVEL}
    with _running(ros_context, monitor, source):
        status = source.create_publisher(ComponentStatus, "/crasher/status", 10)
        recoveries = source.create_publisher(RecoveryEpisode, "/sugar/recoveries", 10)
        source.create_timer(0.1, lambda: status.publish(ComponentStatus(status=level["value"], msg="no input")))
        wait_for(lambda: recoveries.get_subscription_count() > 0, WAIT, what="the monitor on /sugar/recoveries")
        record = EpisodeRecord(component="crasher", source="launcher", episode=1, level=2, trigger="exit 1",
                               started=0.0, started_wall=time.time())
        record.begin("respawn", 0.0)
        record.end("failed", 0.1)
        record.move("gave_up", "5 respawns in 10 s")
        recoveries.publish(record.to_msg())

        def level_of(wanted: int) -> Any:
            s = _diagnostic(diagnostics, "sugar/crasher")
            return s if s is not None and s.level == wanted else None

        error = wait_for(lambda: level_of(DiagnosticStatus.ERROR), WAIT, what="ERROR in /diagnostics")
        assert "given up by the launcher: 5 respawns in 10 s" in error.message, error.message
        values = {kv.key: kv.value for kv in error.values}
        assert (values["recoveries"], values["recoveries_gave_up"], values["last_recovery_source"]) == \
            ("1", "1", "launcher")
        level["value"] = ComponentStatus.STATUS_HEALTHY
        ok = wait_for(lambda: level_of(DiagnosticStatus.OK), WAIT, what="OK once heard healthy")
        assert "given up" not in ok.message


def test_a_healthy_heartbeat_of_an_unconfigured_component_is_not_healthy_in_diagnostics(
        ros_context: Context, source: Node) -> None:
    """A real component that heartbeats HEALTHY but was never configured: past start_grace it is INACTIVE
    and WARN in /diagnostics, its lifecycle state said; once started, ALIVE and OK. No restart is given
    for it: an inactive component is not in trouble by itself."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

    from ros_sugar_monitor.health import Health, RestartPolicy

    calls = Calls()
    local = Local("idle_one", calls)
    local.init_node(context=ros_context)
    monitor = Monitor(components={"idle_one": 1.0}, health_policy=RestartPolicy(start_grace=0.5, respawn=False),
                      component_instances={"idle_one": local})
    diagnostics = Recorder(source, DiagnosticArray, "/diagnostics")

    def status_of(level: int) -> Any:
        s = _diagnostic(diagnostics, "sugar/idle_one")
        return s if s is not None and s.level == level else None

    try:
        with _running(ros_context, monitor, source), Spinning(ros_context, local):
            warn = wait_for(lambda: status_of(DiagnosticStatus.WARN), WAIT, what="WARN for the unconfigured one")
            values = {kv.key: kv.value for kv in warn.values}
            assert (values["health"], values["lifecycle"]) == ("INACTIVE", "unconfigured"), values
            assert "heartbeat HEALTHY but lifecycle unconfigured, not active" in warn.message
            assert local.lifecycle_state == "unconfigured" and monitor.verdicts()[0].restarts == 0
            assert local.drive_lifecycle("start")
            ok = wait_for(lambda: status_of(DiagnosticStatus.OK), WAIT, what="OK once active")
            assert {kv.key: kv.value for kv in ok.values}["lifecycle"] == "active"
            assert monitor.verdicts()[0].health is Health.ALIVE and monitor.verdicts()[0].restarts == 0
    finally:
        local.destroy_node()


def test_an_argument_from_a_topic_the_condition_does_not_read_is_its_latest_message(ros_context: Context,
                                                                                 source: Node) -> None:
    """Event(/cmd == "go"): Action(go_to, args=(/odom x,)): the Monitor subscribes to /odom too, and the
    argument is the latest /odom message when /cmd fires; `topics=` is the whole cache (both topics)."""
    from nav_msgs.msg import Odometry
    from std_msgs.msg import String

    calls = Calls()
    cmd = Topic(name="/cmd_go", msg_type="std_msgs/msg/String")
    odom = Topic(name="/odom_go", msg_type="nav_msgs/msg/Odometry")

    def go_to(x: float, topics: Any = None) -> bool:
        return calls.add((x, sorted(topics)))

    monitor = Monitor(events_actions={Event(cmd.msg.data == "go", name="go"):
                                      Action(go_to, args=(odom.msg.pose.pose.position.x,))})
    assert set(monitor._dispatcher.topics) == {"/cmd_go", "/odom_go"}
    with _running(ros_context, monitor, source) as traces:
        odom_pub = source.create_publisher(Odometry, "/odom_go", 10)
        cmd_pub = source.create_publisher(String, "/cmd_go", 10)
        wait_for(lambda: odom_pub.get_subscription_count() and cmd_pub.get_subscription_count(), WAIT,
                 what="the monitor on both topics")
        for x in (1.5, 2.5):
            position = Odometry()
            position.pose.pose.position.x = x
            odom_pub.publish(position)
        wait_for(lambda: "/odom_go" in monitor._dispatcher.cache
                 and monitor._dispatcher.cache["/odom_go"].pose.pose.position.x == 2.5, WAIT, what="the latest /odom")
        cmd_pub.publish(String(data="go"))
        wait_for(lambda: traces.snapshot(), WAIT, what="the firing")
    assert calls.snapshot() == [(2.5, ["/cmd_go", "/odom_go"])] and traces.snapshot()[0].success


def test_a_tool_that_joins_late_still_gets_the_recent_firings(ros_context: Context, source: Node) -> None:
    """/sugar/events is durable (transient local, EVENTS_DEPTH): a subscriber made after two firings, with the
    same QoS, receives both, in order."""
    from ros_sugar_monitor.monitor import EVENTS_QOS

    level = Topic(name="/level_late", msg_type="std_msgs/msg/Float32")
    monitor = Monitor(events_actions={Event(level.msg.data > 0.0, name="late"): Action(lambda: True)})
    late: list[Any] = []
    with _running(ros_context, monitor, source) as traces:
        _publish(source, "/level_late", [1.0, 2.0], monitor)
        wait_for(lambda: len(traces.snapshot()) == 2, WAIT, what="two firings")
        source.create_subscription(EventTrace, "/sugar/events", late.append, EVENTS_QOS)
        wait_for(lambda: len(late) == 2, WAIT, what="the late subscriber to get both")
    assert [json.loads(t.values_json) for t in late] == [{"/level_late.data": 1.0}, {"/level_late.data": 2.0}]


def test_a_monitor_made_after_an_announcement_still_counts_that_instance(ros_context: Context,
                                                                        source: Node) -> None:
    """sugar/started is durable: announcements sent before a (respawned) Monitor's subscription matched reach it,
    in order, so it counts the latest process (it ignored the new one, judged the component silent, and had a
    healthy process respawned: seen in the ten-kill-9s test)."""
    from std_msgs.msg import String

    from ros_sugar_monitor.monitor import STARTED_QOS, STARTED_TOPIC

    started = source.create_publisher(String, STARTED_TOPIC, STARTED_QOS)
    started.publish(String(data="late_one late-1"))
    started.publish(String(data="late_one late-2"))  # the latest process
    monitor = Monitor(components={"late_one": 1.0})
    with _running(ros_context, monitor, source):
        wait_for(lambda: monitor._health.expected_instance("late_one") == "late-2", WAIT,
                 what="the announcement sent before the monitor existed")
