"""Recording and live views against running systems: a real Monitor's firings equal the replay of what it
recorded; Launcher(record=) in multi-process mode; `sugar status` and `sugar events` until SIGINT."""

from __future__ import annotations

import json
import signal
from collections import Counter
from pathlib import Path
from typing import Any

import pytest
from rclpy.context import Context
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from std_msgs.msg import Float32

from ros_sugar import actions
from ros_sugar.core import Action, Event
from ros_sugar.core.base_component import BaseComponent
from ros_sugar.io import Topic
from ros_sugar.testing import Recorder, Spinning, wait_for
from ros_sugar_monitor import Launcher, Monitor
from ros_sugar_monitor.cli.replay import TimelineEntry, replay
from ros_sugar_monitor.processes import ProcessSupervisor, resolve_executable
from ros_sugar_msgs.msg import EventTrace

WAIT = 20.0


def noted() -> bool:
    return True


def _recorded_traces(path: Path) -> list[EventTrace]:
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        return [deserialize_message(m.data, EventTrace)
                for _, _, m in make_reader(f).iter_messages(topics=["/sugar/events"])]


def _live(traces: list[Any]) -> Counter[tuple[str, str]]:
    return Counter((t.event_name, json.dumps(json.loads(t.values_json), sort_keys=True)) for t in traces)


def _replayed(entries: list[TimelineEntry]) -> Counter[tuple[str, str]]:
    return Counter((e.event, json.dumps(e.values, sort_keys=True)) for e in entries)


class _Feed:
    """Publishes `values` on `topic`, one per timer tick (a real stream over time, not a burst)."""

    def __init__(self, node: Node, topic: str, values: list[float], period: float) -> None:
        self.values, self.sent = values, 0
        self._pub = node.create_publisher(Float32, topic, 100)
        self._node = node
        self._timer: Any = None
        self._period = period

    def start(self) -> None:
        self._timer = self._node.create_timer(self._period, self._tick)

    def matched(self) -> bool:
        return self._pub.get_subscription_count() > 0

    def _tick(self) -> None:
        if self.sent < len(self.values):
            self._pub.publish(Float32(data=self.values[self.sent]))
            self.sent += 1
        elif self._timer is not None:
            self._timer.cancel()


def test_replay_of_a_recording_equals_the_live_monitor_s_firings(ros_context: Context, source: Node,
                                                                   tmp_path: Path) -> None:
    """A real Monitor (record=) fed over DDS: its traces, live and in the file, equal the replay's firings,
    hold_for wakes and keep_event_delay included."""
    level = Topic(name="/cli_eq/level", msg_type="std_msgs/msg/Float32")
    other = Topic(name="/cli_eq/other", msg_type="std_msgs/msg/Float32", data_timeout=None)
    events = {Event(level.msg.data < 5.0, on_change=True, name="edge"): Action(noted),
              Event(level.msg.data < 3.0, hold_for=0.15, name="held"): Action(noted),
              Event(other.msg.data > 0.0, keep_event_delay=0.1, name="throttled"): Action(noted)}
    path = tmp_path / "live.mcap"
    monitor = Monitor("cli_eq_monitor", events_actions=events, record=str(path))
    monitor.init_node(context=ros_context)
    watcher = Node("cli_eq_watcher", context=ros_context)
    traces = Recorder(watcher, EventTrace, "/sugar/events", depth=1000)
    wave = [9.0, 4.0, 2.0, 2.5, 1.0, 2.0, 1.0, 2.0, 1.0, 2.0, 6.0,  # below 3 for 0.21 s: the 0.15 s hold completes
            2.0, 1.0, 1.5, 0.5, 1.0, 2.0, 1.0, 2.0, 8.0, 9.0]
    feeds = [_Feed(source, level.name, wave * 2, 0.03), _Feed(source, other.name, [1.0, 0.0, 2.0] * 8, 0.025)]
    try:
        with Spinning(ros_context, monitor, source, watcher):
            wait_for(lambda: all(f.matched() for f in feeds), WAIT, what="the monitor's subscriptions")
            for feed in feeds:
                feed.start()
            total = sum(len(f.values) for f in feeds)
            dispatcher = monitor._dispatcher
            wait_for(lambda: dispatcher.messages == total and dispatcher.wake_at() is None, WAIT,
                     what=f"the monitor to get all {total} messages")
            wait_for(lambda: len(traces.snapshot()) == dispatcher.firings, WAIT,
                     what=f"{dispatcher.firings} traces")
    finally:
        monitor.destroy_node()  # finishes the recording
        watcher.destroy_node()
    live = _live(traces.snapshot())
    assert {name for name, _ in live} == {"edge", "held", "throttled"}
    result = replay(list((e, [a]) for e, a in events.items()), path)
    assert _replayed(result.timeline) == live
    assert _live(_recorded_traces(path)) == live
    assert any(e.topic is None for e in result.timeline if e.event == "held")  # a hold completed by a wake
    assert _independently_decoded(path) == Counter(name for name, _ in live.elements())


def _independently_decoded(path: Path) -> Counter[str]:
    """The file's EventTraces decoded by mcap_ros2 (as Foxglove does, from the schemas in the file)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        return Counter(decoded.event_name for _, channel, _, decoded in reader.iter_decoded_messages()
                       if channel.topic == "/sugar/events")


def test_launcher_records_and_sugar_status_and_events_watch_it(tmp_path: Path, processes: ProcessSupervisor,
                                                              ros_context: Context, source: Node) -> None:
    """Multi-process Launcher(record=): `sugar events` prints each trace, `sugar status` the component ACTIVE
    and HEALTHY; both exit 0 on SIGINT; the recording replays to the Monitor's own traces."""
    battery = Topic(name="/cli_live/battery", msg_type="std_msgs/msg/Float32")
    path = tmp_path / "run.mcap"
    launcher = Launcher(activation_timeout=20.0, record=path)
    nav = BaseComponent("cli_nav", outputs=[battery])
    low = Event(battery.msg.data < 5.0, on_change=True, name="low_battery")
    launcher.add_pkg(components=[nav], multiprocessing=True,
                     events_actions={low: actions.log(msg="battery low")})
    sugar = str(resolve_executable("ros_sugar_monitor", "sugar"))
    try:
        launcher.start()
        events = processes.start([sugar, "events"], name="sugar-events")
        status = processes.start([sugar, "status", "--interval", "0.5"], name="sugar-status")
        feed = _Feed(source, battery.name, [9.0, 4.0] * 200, 0.05)  # until `sugar events` has discovered the Monitor
        with Spinning(ros_context, source):
            wait_for(feed.matched, WAIT, what="the monitor's subscription")
            feed.start()
            wait_for(lambda: events.output().count("low_battery") >= 2, WAIT, what="two traces in sugar events")
            feed.values = feed.values[: feed.sent]  # no more
        try:
            wait_for(lambda: any(line.split()[:4] == ["cli_nav", "active", "HEALTHY", "ALIVE"]
                                 for line in status.output().splitlines()), WAIT, what="cli_nav in sugar status")
        except TimeoutError:
            pytest.fail(f"sugar status did not show cli_nav ACTIVE and HEALTHY: {status.output()[-1500:]}")
        for proc in (events, status):
            proc.send_signal(signal.SIGINT)
            assert proc.wait(10.0) == 0, proc.output()
            assert "Traceback" not in proc.output(), proc.output()
        assert "low_battery  /cli_live/battery.data=4.0  -> log ok" in events.output()
    finally:
        launcher.stop()
    traces = _recorded_traces(path)
    assert len(traces) >= 2 and {t.values_json for t in traces} == {'{"/cli_live/battery.data": 4.0}'}
    result = replay(launcher.events_actions, path)
    assert _replayed(result.timeline) == _live(traces)


def _episode(component: str, source: str, state: str, attempts: list[tuple[str, str]], *, episode: int = 1,
             detail: str = "", escalations: tuple[str, ...] = ()) -> Any:
    from ros_sugar.core.recovery_record import EpisodeRecord

    record = EpisodeRecord(component=component, source=source, episode=episode, level=2, trigger="step raised",
                           started=0.0, started_wall=1_700_000_000.0)
    for i, (action, outcome) in enumerate(attempts):
        record.begin(action, float(i))
        record.end(outcome, float(i) + 0.5)
    for line in escalations:
        record.escalate(line)
    record.move(state, detail)
    msg = record.to_msg()
    msg.header.stamp.sec = 1_700_000_010
    return msg


def test_sugar_status_shows_each_components_episode_and_sugar_events_each_closed_one(ros_context: Context,
                                                                                     source: Node) -> None:
    """RecoveryEpisode records on /sugar/recoveries: `sugar status` shows the component's current episode
    ("recovering 2 attempts (fallbacks)"), then "given up (fallbacks)"; `sugar events` prints one line per
    closed record (component, source, trigger, attempts with outcomes, final state), none for an open one."""
    import io

    from ros_sugar_monitor.cli.live import EventsView, StatusView
    from ros_sugar_msgs.msg import RecoveryEpisode

    status_out, events_out = io.StringIO(), io.StringIO()
    status = StatusView(ros_context, out=status_out, interval=0.2)
    events = EventsView(ros_context, out=events_out)
    pub = source.create_publisher(RecoveryEpisode, "/sugar/recoveries", 10)
    try:
        with Spinning(ros_context, source, status, events):
            wait_for(lambda: pub.get_subscription_count() >= 2, WAIT, what="both views on /sugar/recoveries")
            pub.publish(_episode("cli_worker", "fallbacks", "recovering",
                                 [("cli_worker.restart", "unverified"), ("cli_worker.restart", "running")]))
            wait_for(lambda: "recovering 2 attempts (fallbacks)" in status_out.getvalue(), WAIT,
                     what="the open episode in sugar status")
            pub.publish(_episode("cli_worker", "fallbacks", "gave_up",
                                 [("cli_worker.restart", "unverified")] * 3 + [("cli_worker.shutdown", "failed")],
                                 detail="every action spent", escalations=("restart x3 spent -> shutdown",
                                                                           "give-up")))
            wait_for(lambda: "given up (fallbacks)" in status_out.getvalue(), WAIT, what="the give-up in sugar status")
            wait_for(lambda: "recovery  cli_worker" in events_out.getvalue(), WAIT, what="the closed record's line")
    finally:
        status.destroy_node()
        events.destroy_node()
    row = [line for line in status_out.getvalue().splitlines() if line.startswith("cli_worker")][-1]
    assert "given up (fallbacks)" in row, row
    (line,) = [x for x in events_out.getvalue().splitlines() if "recovery  " in x]  # only the closed one
    assert "recovery  cli_worker (fallbacks, episode 1)  trigger: step raised  attempts: " in line, line
    assert "cli_worker.restart unverified (0.0 s), cli_worker.restart unverified (1.0 s)" in line, line
    assert "cli_worker.shutdown failed (3.0 s)" in line and "escalations: restart x3 spent -> shutdown; give-up" \
        in line, line
    assert line.endswith("-> gave_up: every action spent"), line


def test_the_monitor_records_the_recovery_records(ros_context: Context, source: Node, tmp_path: Path) -> None:
    """Monitor(record=): each RecoveryEpisode on /sugar/recoveries is in the MCAP file, decodable."""
    from mcap.reader import make_reader

    from ros_sugar_msgs.msg import RecoveryEpisode

    path = tmp_path / "recoveries.mcap"
    monitor = Monitor("cli_rec_monitor", record=str(path))
    monitor.init_node(context=ros_context)
    pub = source.create_publisher(RecoveryEpisode, "/sugar/recoveries", 10)
    try:
        with Spinning(ros_context, monitor, source):
            wait_for(lambda: pub.get_subscription_count() > 0, WAIT, what="the monitor on /sugar/recoveries")
            pub.publish(_episode("cli_rec", "launcher", "recovering", [("respawn", "failed")]))
            pub.publish(_episode("cli_rec", "launcher", "gave_up", [("respawn", "failed")] * 2, detail="budget"))
            wait_for(lambda: monitor._recorder is not None and monitor._recorder.written >= 2, WAIT,
                     what="both records written")
    finally:
        monitor.destroy_node()
    with open(path, "rb") as f:
        got = [deserialize_message(m.data, RecoveryEpisode)
               for _, _, m in make_reader(f).iter_messages(topics=["/sugar/recoveries"])]
    assert [(r.component, r.state, r.closed, len(r.attempts)) for r in got] == [
        ("cli_rec", "recovering", False, 1), ("cli_rec", "gave_up", True, 2)]


def test_sugar_status_shows_a_gone_component_as_gone(ros_context: Context, source: Node,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    """A real component, active and heartbeating, then destroyed: `sugar status` stops showing it active and
    HEALTHY: its lifecycle becomes '?', its health SILENT, 'no heartbeat for N s' (STALE_AFTER shortened)."""
    import io

    import ros_sugar_monitor.cli.live as live
    from ros_sugar.core.base_component import BaseComponent

    monkeypatch.setattr(live, "STALE_AFTER", 0.6)
    out = io.StringIO()
    component = BaseComponent("gone_worker")
    component.init_node(context=ros_context)
    status = live.StatusView(ros_context, out=out, interval=0.2)
    try:
        with Spinning(ros_context, source, status):
            with Spinning(ros_context, component):
                assert component.start()
                wait_for(lambda: any(r[:3] == ["gone_worker", "active", "HEALTHY"] for r in status.rows()), WAIT,
                         what="the worker active and HEALTHY")
            component.destroy_node()  # (its spin ended first)
            try:
                row = wait_for(lambda: next((r for r in status.rows() if r[0] == "gone_worker" and r[1] == "?"
                                             and r[2] == "SILENT"), None), WAIT, what="the worker shown gone")
            except TimeoutError:
                raise AssertionError(status.rows()) from None
            assert row[-1].startswith("no heartbeat for "), row
    finally:
        status.destroy_node()
