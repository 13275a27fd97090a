"""Simulated time (docs/time.md), with real rclpy nodes on ``use_sim_time`` and a ``/clock`` the test drives.

Recipe timing (hold_for, data_timeout, a component's steps) follows ``/clock`` at 10x, at 0.1x, stopped and
across a jump back; liveness (heartbeats, the Monitor's health) keeps the wall rate while ``/clock`` stands
still; a stopped ``/clock`` and a jump back are reported (a line once per episode, ``/diagnostics``).
"""

from __future__ import annotations

import contextlib
import signal
import threading
import time
from collections.abc import Iterator
from typing import Any

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock  # type: ignore[import-untyped]
from std_msgs.msg import Float32

from ros_sugar.core import Action, BaseComponentConfig, Event, clock_watch
from ros_sugar.core.base_component import BaseComponent
from ros_sugar.io import Topic
from ros_sugar.testing import Recorder, Spinning, wait_for
from ros_sugar_monitor import Monitor
from ros_sugar_monitor.health import Health, RestartPolicy
from ros_sugar_monitor.processes import ProcessSupervisor
from ros_sugar_msgs.msg import ComponentStatus

WAIT = 10.0
SIM_TIME = [Parameter("use_sim_time", Parameter.Type.BOOL, True)]
TICK = 0.005  # wall seconds between two /clock messages


class ClockDriver:
    """Publishes ``/clock`` from `node` every `TICK` wall seconds on a thread: sim = base + speed * (wall - since).
    `speed` 0: the same time again and again (a paused simulator); `jump(to)`: the clock steps to `to`."""

    def __init__(self, node: Node, start: float = 100.0, speed: float = 1.0) -> None:
        self._pub = node.create_publisher(Clock, "/clock", 10)
        self._lock = threading.Lock()
        self._base, self._since, self._speed = start, time.monotonic(), speed
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True, name="clock-driver")
        self._thread.start()

    def sim(self, wall: float | None = None) -> float:
        with self._lock:
            return self._base + self._speed * ((time.monotonic() if wall is None else wall) - self._since)

    def set(self, *, speed: float | None = None, at: float | None = None) -> None:
        with self._lock:
            now = time.monotonic()
            self._base = self._base + self._speed * (now - self._since) if at is None else at
            self._since = now
            if speed is not None:
                self._speed = speed

    def close(self) -> None:
        self._stop.set()
        self._thread.join(5.0)

    def _run(self) -> None:
        while not self._stop.wait(TICK):
            t = self.sim()
            msg = Clock()
            msg.clock.sec = int(t)
            msg.clock.nanosec = round((t - int(t)) * 1e9) % 1_000_000_000
            self._pub.publish(msg)


def _sim_of(node: Node) -> float:
    return float(node.get_clock().now().nanoseconds) * 1e-9


@pytest.fixture
def quick_stop(monkeypatch: pytest.MonkeyPatch) -> float:
    """A /clock still for 0.6 wall seconds is stopped (the default, 2 s, would make the tests slow)."""
    monkeypatch.setattr(clock_watch, "STOPPED_AFTER", 0.6)
    return 0.6


@contextlib.contextmanager
def _sim_monitor(ctx: Context, source: Node, monitor: Monitor, speed: float, *nodes: Any) -> Iterator[ClockDriver]:
    """`monitor` on sim time, spun with `source` (and `nodes`), with /clock driven from `source` at `speed`,
    until the monitor's clock reads the driver's."""
    driver = ClockDriver(source, speed=speed)
    try:
        monitor.init_node(context=ctx, parameter_overrides=SIM_TIME)
        with Spinning(ctx, monitor, source, *nodes):
            wait_for(lambda: _sim_of(monitor) >= 100.0, WAIT, what="the monitor on /clock")
            yield driver
    finally:
        driver.close()
        monitor.destroy_node()


class Fired:
    """When the action ran: (wall, the driver's sim time then)."""

    def __init__(self) -> None:
        self.driver: ClockDriver | None = None
        self.times: list[tuple[float, float]] = []

    def note(self) -> bool:
        wall = time.monotonic()
        assert self.driver is not None
        self.times.append((wall, self.driver.sim(wall)))
        return True


def _publisher(source: Node, name: str) -> Any:
    pub = source.create_publisher(Float32, name, 10)
    wait_for(lambda: pub.get_subscription_count() > 0, WAIT, what=f"the monitor on {name}")
    return pub


def _sensor(source: Node, name: str) -> float:
    """1.0 on `name` every 20 ms of wall time from now on (a sensor: each message also makes the Monitor look at
    its wake times); the wall time of the first."""
    pub = _publisher(source, name)
    pub.publish(Float32(data=1.0))
    source.create_timer(0.02, lambda: pub.publish(Float32(data=1.0)))  # the source's clock: the system's
    return time.monotonic()


@pytest.mark.parametrize(("speed", "hold", "wall_range"), [(10.0, 2.0, (0.1, 1.5)), (0.1, 0.15, (1.0, 5.0))],
                         ids=["10x", "0.1x"])
def test_hold_for_is_held_on_the_sim_clock(ros_context: Context, source: Node, speed: float, hold: float,
                                           wall_range: tuple[float, float]) -> None:
    """hold_for=2 at 10x fires after 0.2 wall seconds, not 2; hold_for=0.15 at 0.1x after 1.5, not 0.15."""
    level = Topic(name="/sim_level", msg_type="std_msgs/msg/Float32", data_timeout=30.0)
    fired = Fired()
    monitor = Monitor(events_actions={Event(level.msg.data > 0.0, hold_for=hold, name="held"): Action(fired.note)})
    with _sim_monitor(ros_context, source, monitor, speed) as driver:
        fired.driver = driver
        sent = _sensor(source, "/sim_level")
        wait_for(lambda: fired.times, WAIT, what="the hold to fire")
    wall, sim = fired.times[0]
    assert wall_range[0] <= wall - sent <= wall_range[1], wall - sent
    assert sim - driver.sim(sent) >= hold - 10 * TICK * speed


def test_data_timeout_ages_on_the_sim_clock(ros_context: Context, source: Node) -> None:
    """At 0.1x a message with data_timeout=0.2 is still fresh 0.5 wall seconds later (0.05 sim seconds): the AND
    with the second topic's message fires."""
    a = Topic(name="/sim_a", msg_type="std_msgs/msg/Float32", data_timeout=0.2)
    b = Topic(name="/sim_b", msg_type="std_msgs/msg/Float32", data_timeout=30.0)
    fired = Fired()
    monitor = Monitor(events_actions={Event((a.msg.data > 0.0) & (b.msg.data > 0.0), name="both"): Action(fired.note)})
    with _sim_monitor(ros_context, source, monitor, 0.1) as driver:
        fired.driver = driver
        pub_a, pub_b = _publisher(source, "/sim_a"), _publisher(source, "/sim_b")
        pub_a.publish(Float32(data=1.0))
        time.sleep(0.5)  # the input of this test: wall time passing (0.05 s of sim time), not a wait for something
        pub_b.publish(Float32(data=1.0))
        wait_for(lambda: fired.times, WAIT, what="the AND to fire on fresh (sim) data")


def _clock_status(diagnostics: Recorder, level: bytes, fragment: str) -> DiagnosticStatus | None:
    for array in reversed(diagnostics.snapshot()):
        for status in array.status:
            if status.name == "sugar/monitor/clock" and status.level == level and fragment in status.message:
                return status
    return None


def test_a_stopped_clock_holds_recipe_timing_and_is_reported_once(ros_context: Context, source: Node,
                                                                  quick_stop: float) -> None:
    """/clock paused: a hold does not complete (however many wall seconds pass), one WARN line says so and
    /diagnostics shows the clock WARN; /clock running again: one line, and the hold completes in sim time."""
    level = Topic(name="/sim_paused", msg_type="std_msgs/msg/Float32", data_timeout=30.0)
    fired = Fired()
    monitor = Monitor(events_actions={Event(level.msg.data > 0.0, hold_for=0.3, name="held"): Action(fired.note)})
    diagnostics = Recorder(source, DiagnosticArray, "/diagnostics")
    with _sim_monitor(ros_context, source, monitor, 1.0) as driver:
        fired.driver = driver
        driver.set(speed=0.0)
        _sensor(source, "/sim_paused")
        stopped = wait_for(lambda: _clock_status(diagnostics, DiagnosticStatus.WARN, "stopped"), WAIT,
                           what="/diagnostics to say the clock stopped")
        assert not fired.times  # more than 0.3 wall seconds after the message: the hold waits for /clock
        assert {kv.key: kv.value for kv in stopped.values}["use_sim_time"] == "True"
        warnings = [line for line in monitor._recipe_clock.lines if line.level == "warning"]
        assert len(warnings) == 1 and "/clock stopped" in warnings[0].text
        resumed = time.monotonic()
        driver.set(speed=1.0)
        wait_for(lambda: fired.times, WAIT, what="the hold to complete once /clock runs")
        assert fired.times[0][0] - resumed >= 0.3 - 0.05
        wait_for(lambda: any(line.level == "info" for line in monitor._recipe_clock.lines), WAIT,
                 what="the line 'moves again'")
        assert [line.level for line in monitor._recipe_clock.lines] == ["warning", "info"]


def test_a_jump_back_is_reported_and_a_hold_completes_in_sim_seconds(ros_context: Context, source: Node) -> None:
    """/clock steps back 90 s 0.5 s into a 0.8 s hold: the jump is one WARN line and a WARN clock status in
    /diagnostics, and the hold completes 0.8 sim seconds after it started (not 90 s later; nor 0.8 s after the
    jump: the Monitor's wake timer is set again when its clock jumps)."""
    level = Topic(name="/sim_jump", msg_type="std_msgs/msg/Float32", data_timeout=30.0)
    fired = Fired()
    monitor = Monitor(events_actions={Event(level.msg.data > 0.0, hold_for=0.8, name="held"): Action(fired.note)})
    diagnostics = Recorder(source, DiagnosticArray, "/diagnostics")
    with _sim_monitor(ros_context, source, monitor, 1.0) as driver:
        fired.driver = driver
        pub = _publisher(source, "/sim_jump")  # one message: the hold is completed by the wake timer alone
        sent = time.monotonic()
        pub.publish(Float32(data=1.0))
        wait_for(lambda: _sim_of(monitor) >= driver.sim(sent) + 0.5, WAIT, what="0.5 s of the hold")
        driver.set(at=10.0)
        wait_for(lambda: fired.times, WAIT, what="the hold to complete after the jump")
        assert 0.8 - 0.05 <= fired.times[0][0] - sent < 1.05, fired.times[0][0] - sent  # 0.8 s after the jump: 1.3
        wait_for(lambda: _clock_status(diagnostics, DiagnosticStatus.WARN, "jumped back"), WAIT,
                 what="/diagnostics to say the clock jumped back")
        assert [line.level for line in monitor._recipe_clock.lines] == ["warning"]
        assert "jumped back" in monitor._recipe_clock.lines[0].text


class Stepper(BaseComponent):
    def __init__(self, name: str, config: BaseComponentConfig) -> None:
        super().__init__(name, config=config)
        self.steps = 0

    def _execution_step(self) -> None:
        self.steps += 1


FAST = BaseComponentConfig(loop_rate=10, status_rate=20, heartbeat_timeout=0.5)


def _steps_over(component: Stepper, wall: float) -> int:
    before, until = component.steps, time.monotonic() + wall
    time.sleep(wall)  # the input: wall time passing while the test counts steps
    assert time.monotonic() >= until
    return component.steps - before


def test_steps_follow_the_sim_clock_and_heartbeats_the_wall_clock(ros_context: Context, source: Node) -> None:
    """A 10 Hz step loop on sim time: about 50 steps in 0.5 wall s at 10x, none with /clock paused, while its
    heartbeats (20 Hz) go on at the wall rate in both."""
    comp = Stepper("sim_stepper", FAST)
    comp.init_node(context=ros_context, parameter_overrides=SIM_TIME)
    status = Recorder(source, ComponentStatus, "/sim_stepper/status")
    driver = ClockDriver(source, speed=10.0)
    try:
        with Spinning(ros_context, comp, source):
            wait_for(lambda: _sim_of(comp) >= 100.0, WAIT, what="the component on /clock")
            assert comp.start()
            wait_for(lambda: comp.steps >= 2, WAIT, what="steps")
            fast = _steps_over(comp, 0.5)
            assert fast >= 12, fast  # 50 at 10x on an idle machine; wall-paced: 5
            driver.set(speed=0.0)
            settled = [_sim_of(comp)]  # /clock still: the component's clock no longer moves

            def still() -> bool:
                settled.append(_sim_of(comp))
                return settled[-1] == settled[-2]

            wait_for(still, WAIT, what="/clock still", poll=0.2)
            wait_for(lambda: len(status.snapshot()) > 0, WAIT, what="a heartbeat")
            beats = len(status.snapshot())
            paused = _steps_over(comp, 0.5)
            assert paused <= 1, paused  # wall-paced: 5
            assert len(status.snapshot()) - beats >= 2  # 10 at 20 Hz (4 seen under load); a sim-time timer: 0
    finally:
        driver.close()
        comp.destroy_node()


def test_a_paused_simulator_is_not_a_dead_robot(ros_context: Context, source: Node, quick_stop: float) -> None:
    """Monitor and component on sim time, /clock paused for 2.5 wall s (five heartbeat_timeouts): the component
    stays ALIVE and is not restarted, the Monitor's own heartbeat (5 Hz, for the Launcher) goes on, and the clock
    is reported stopped."""
    comp = Stepper("sim_alive", FAST)
    comp.init_node(context=ros_context, parameter_overrides=SIM_TIME)
    policy = RestartPolicy(start_grace=0.5, failure_timeout=1.0, lifecycle_deadline=1.0, respawn=False)
    monitor = Monitor(components={"sim_alive": 0.5}, component_instances={"sim_alive": comp}, health_policy=policy)
    try:
        with _sim_monitor(ros_context, source, monitor, 1.0, comp) as driver:
            assert comp.start()
            wait_for(lambda: [v.health for v in monitor.verdicts()] == [Health.ALIVE], WAIT, what="ALIVE")
            own = Recorder(source, ComponentStatus, "/monitor/status")
            wait_for(lambda: own.snapshot(), WAIT, what="the monitor's heartbeat")
            driver.set(speed=0.0)
            beats = len(own.snapshot())
            until = time.monotonic() + 2.5
            while time.monotonic() < until:  # watched the whole time, not only at the end
                verdict = monitor.verdicts()[0]
                assert verdict.health is Health.ALIVE and verdict.restarts == 0, verdict
                time.sleep(0.05)
            assert any("/clock stopped" in line.text for line in monitor._recipe_clock.lines)
            assert len(own.snapshot()) - beats >= 8  # 12 at 5 Hz; on the sim clock: none
    finally:
        comp.destroy_node()


def test_a_component_process_on_sim_time_beats_at_the_wall_rate_while_clock_stands_still(
        ros_context: Context, source: Node, processes: ProcessSupervisor) -> None:
    """``component --ros-args -p use_sim_time:=true`` with /clock paused at 100 s: its heartbeats are stamped on
    /clock (the process is on sim time) and still come at 5 Hz."""
    driver = ClockDriver(source, speed=0.0)
    status = Recorder(source, ComponentStatus, "/simproc/status")
    proc = processes.run_ros("ros_sugar_monitor", "component", "--ros-args", "-r", "__node:=simproc",
                             "-p", "use_sim_time:=true")
    try:
        with Spinning(ros_context, source):
            def on_clock() -> list[Any]:
                return [m for m in status.snapshot() if m.header.stamp.sec == 100]

            wait_for(on_clock, WAIT, what="a heartbeat stamped on /clock")
            first = time.monotonic()
            wait_for(lambda: len(on_clock()) >= 6, 3.0, what="five more heartbeats, /clock standing still")
            assert time.monotonic() - first < 2.0
    finally:
        driver.close()
    assert proc.stop(signal.SIGTERM) == 0, proc.output()
