"""Back-pressure: firings faster than actions run. The queue is bounded; what does not fit is dropped,
counted per event, traced, told once per interval, and /diagnostics shows it and the lag."""

from __future__ import annotations

import threading
from typing import Any

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.context import Context
from rclpy.node import Node
from std_msgs.msg import Float32

import ros_sugar_monitor._monitor_health as health_module
import ros_sugar_monitor.monitor as monitor_module
from ros_sugar.core import Action, Event
from ros_sugar.core.action_runner import ActionRunner
from ros_sugar.io import Topic
from ros_sugar.testing import Recorder, Spinning, wait_for
from ros_sugar_monitor import Monitor
from ros_sugar_monitor._backpressure import DropTally
from ros_sugar_msgs.msg import EventTrace

WAIT = 15.0


def test_drops_are_told_once_per_interval_per_event() -> None:
    tally = DropTally(interval=1.0)
    assert tally.dropped("flood", "queue full", 0.0) == "event 'flood': 1 action(s) dropped (1 in all): queue full"
    assert [tally.dropped("flood", "queue full", t) for t in (0.1, 0.5, 0.9)] == [None, None, None]
    assert tally.dropped("other", "queue full", 0.95) is not None  # each event has its own interval
    assert tally.pending(0.99) == []
    assert tally.pending(1.0) == ["event 'flood': 3 action(s) dropped in the last 1.0 s (4 in all): queue full"]
    assert tally.pending(5.0) == []  # nothing untold
    assert tally.dropped("flood", "queue full", 5.0) == \
        "event 'flood': 1 action(s) dropped in the last 4.0 s (5 in all): queue full"
    assert (tally.total, tally.of("flood"), tally.of("other"), tally.of("none")) == (6, 5, 1, 0)


def test_the_lag_is_the_oldest_queued_jobs_wait() -> None:
    runner = ActionRunner("lag", workers=1, queue_size=4)
    gate = threading.Event()
    try:
        assert runner.oldest_wait() == 0.0
        first = runner.submit(gate.wait, label="busy", timeout=30.0)
        wait_for(lambda: runner.queued == 0, 5.0, what="the worker to take the first job")
        second = runner.submit(lambda: True, label="waiting", timeout=30.0)
        assert runner.oldest_wait(second.queued_at + 2.5) == 2.5
        gate.set()
        assert first.wait(5.0) and second.wait(5.0) and runner.oldest_wait() == 0.0
    finally:
        gate.set()
        runner.shutdown()


def test_a_flood_drops_what_does_not_fit_counts_it_and_says_so(ros_context: Context, source: Node,
                                                               monkeypatch: pytest.MonkeyPatch,
                                                               capfd: pytest.CaptureFixture[str]) -> None:
    """An event on every message, its action held: 4 workers + a queue of 4 take the first 8 firings (none lost
    below capacity: all 8 run once released); the next 12 are dropped: 12 'not run' traces, a count of 12, one
    log line naming the event (not 12), and /diagnostics WARN with actions_dropped=12 and the lag."""
    monkeypatch.setattr(monitor_module, "ACTION_QUEUE", 4)
    monkeypatch.setattr(health_module, "LAG_WARN", 0.2)
    gate = threading.Event()
    ran: list[float] = []

    def held(value: float) -> bool:
        gate.wait(30.0)
        ran.append(value)
        return True

    level = Topic(name="/flood", msg_type="std_msgs/msg/Float32")
    monitor = Monitor(events_actions={Event(level.msg.data >= 0.0, name="flood"): Action(held)}, action_timeout=30.0)
    monitor.init_node(context=ros_context)
    traces = Recorder(source, EventTrace, "/sugar/events", depth=100)
    diagnostics = Recorder(source, DiagnosticArray, "/diagnostics")
    pub = source.create_publisher(Float32, "/flood", 100)
    try:
        with Spinning(ros_context, monitor, source):
            wait_for(lambda: pub.get_subscription_count() > 0, WAIT, what="the monitor on /flood")
            for k in range(1, 21):
                pub.publish(Float32(data=float(k - 1)))
                wait_for(lambda: monitor._dispatcher.firings >= k, WAIT, what=f"firing {k}")  # noqa: B023
            dropped = wait_for(lambda: [t for t in traces.snapshot() if "not run" in t.outcome], WAIT,
                               what="the drops traced")
            wait_for(lambda: len([t for t in traces.snapshot() if "not run" in t.outcome]) == 12, WAIT,
                     what="12 drops traced")
            assert all("queue full (4 waiting)" in t.outcome and t.event_name == "flood" for t in dropped)
            assert monitor._drops.of("flood") == 12

            def own() -> Any:
                for array in reversed(diagnostics.snapshot()):
                    for s in array.status:
                        if s.name == "sugar/monitor" and {kv.key: kv.value for kv in s.values}.get(
                                "actions_dropped") == "12":
                            return s
                return None

            status = wait_for(own, WAIT, what="/diagnostics counting the drops")
            values = {kv.key: kv.value for kv in status.values}
            assert status.level == DiagnosticStatus.WARN and "12 dropped (action queue full)" in status.message
            assert float(values["oldest_queued_s"]) > 0.0 and values["actions_queued"] == "4"
            gate.set()
            wait_for(lambda: len(ran) == 8, WAIT, what="the 8 queued or running actions")
            assert sorted(ran) == [float(k) for k in range(8)]
    finally:
        gate.set()
        monitor.destroy_node()
    err = capfd.readouterr().err
    lines = [x for x in err.splitlines() if "action(s) dropped" in x]
    assert 1 <= len(lines) <= 3 and "event 'flood': " in lines[0], err[-2000:]
    assert len([x for x in err.splitlines() if "queue full" in x]) == len(lines)  # no line per drop


def test_a_firing_is_logged_at_most_once_a_second_per_event() -> None:
    from ros_sugar_monitor._backpressure import FiringLog

    log = FiringLog(interval=1.0)
    assert log.due("a", 0.0) == 0 and [log.due("a", t) for t in (0.1, 0.2, 0.99)] == [None, None, None]
    assert log.due("b", 0.5) == 0  # another event: its own interval
    assert log.due("a", 1.0) == 3 and log.due("a", 1.5) is None and log.due("a", 2.0) == 1


def test_a_burst_of_firings_is_one_line_and_every_firing_is_traced(ros_context: Context, source: Node,
                                                                   capfd: pytest.CaptureFixture[str]) -> None:
    """20 firings within a second: 20 traces, one 'fired' line at INFO, no success line at INFO."""
    level = Topic(name="/burst", msg_type="std_msgs/msg/Float32")
    monitor = Monitor(events_actions={Event(level.msg.data >= 0.0, name="burst"): Action(lambda: True)})
    monitor.init_node(context=ros_context)
    traces = Recorder(source, EventTrace, "/sugar/events", depth=100)
    pub = source.create_publisher(Float32, "/burst", 100)
    try:
        with Spinning(ros_context, monitor, source):
            wait_for(lambda: pub.get_subscription_count() > 0, WAIT, what="the monitor on /burst")
            for k in range(1, 21):
                pub.publish(Float32(data=float(k)))
                wait_for(lambda: monitor._dispatcher.firings >= k, WAIT, what=f"firing {k}")  # noqa: B023
            wait_for(lambda: len(traces.snapshot()) == 20, WAIT, what="20 traces")
    finally:
        monitor.destroy_node()
    err = capfd.readouterr().err
    fired = [x for x in err.splitlines() if "event 'burst' fired" in x]
    assert 1 <= len(fired) <= 2, fired  # (2 if the burst straddles a second)
    assert "ms after the trigger" not in err
