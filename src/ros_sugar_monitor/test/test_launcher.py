"""The Launcher with real child processes and real DDS: multi-process bring-up, respawn, give-up,
respawn requests, shutdown without leftovers, refusals; and threaded mode."""

from __future__ import annotations

import json
import logging
import os
import signal
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import rclpy.logging
from lifecycle_msgs.srv import GetState
from rcl_interfaces.srv import GetParameters
from rclpy.context import Context
from rclpy.node import Node
from std_msgs.msg import Float32, Int32, String

from ros_sugar import actions
from ros_sugar.core import Action, Event
from ros_sugar.core.base_component import BaseComponent
from ros_sugar.core.config import Backoff, BaseComponentConfig
from ros_sugar.io import Topic
from ros_sugar.testing import Recorder, Spinning, call_service, wait_for
from ros_sugar_monitor import Launcher
from ros_sugar_monitor.processes import ProcessSupervisor, group_members
from ros_sugar_monitor.recipe_params import MONITOR_NODE, InvalidRecipe
from ros_sugar_monitor.run_threaded import ThreadedRun
from ros_sugar_monitor.testing import group_alive, interrupt_and_expect_a_clean_exit
from ros_sugar_msgs.msg import EventTrace

_HERE = Path(__file__).resolve().parent
FAST = Backoff(initial=0.2, factor=2.0, max_delay=1.0)


def _state(node: Node, name: str, timeout: float = 10.0) -> str:
    answer = call_service(node, GetState, f"/{name}/get_state", GetState.Request(), timeout, retry=True)
    return str(answer.current_state.label)


@pytest.fixture
def launcher() -> Iterator[Launcher]:
    launcher = Launcher(activation_timeout=20.0)
    yield launcher
    launcher.stop()


def test_multiprocess_bringup_respawn_request_and_stop(launcher: Launcher, probe: Node) -> None:
    """Two component processes come up ACTIVE with their params file's config; a request on /sugar/respawn
    replaces one, ACTIVE again; stop() ends every process group."""
    launcher.add_pkg(components=[BaseComponent("nav_a", config=BaseComponentConfig(loop_rate=25.0)),
                                 BaseComponent("nav_b")], multiprocessing=True)
    began = time.monotonic()
    launcher.start()
    took = time.monotonic() - began
    assert _state(probe, "nav_a") == "active" and _state(probe, "nav_b") == "active", f"after {took:.2f}s"
    request = GetParameters.Request(names=["component_class", "config"])
    values = call_service(probe, GetParameters, "/nav_a/get_parameters", request, retry=True).values
    assert values[0].string_value == "ros_sugar.core.base_component:BaseComponent"
    assert json.loads(values[1].string_value)["loop_rate"] == 25.0
    old = launcher.process("nav_a")
    assert old is not None
    pub = probe.create_publisher(String, "/sugar/respawn", 10)
    wait_for(lambda: pub.get_subscription_count() > 0, 10.0, what="the launcher's respawn subscription")
    pub.publish(String(data="nav_a"))
    wait_for(lambda: (p := launcher.process("nav_a")) is not None and p.pid != old.pid, 10.0, what="a new process")
    wait_for(lambda: _state(probe, "nav_a") == "active", 20.0, what="nav_a ACTIVE after the requested respawn")
    assert not group_alive(old.pid)
    pids = [p.pid for p in (launcher.process(n) for n in ("nav_a", "nav_b", "monitor")) if p is not None]
    launcher.stop()
    assert len(pids) == 3 and not any(group_alive(pid) for pid in pids)


def test_a_killed_component_is_respawned_then_given_up(launcher: Launcher, probe: Node,
                                                       caplog: pytest.LogCaptureFixture) -> None:
    """kill -9: respawned and ACTIVE again within the back-off; killed again past max_retries=1: given up, logged."""
    caplog.set_level(logging.INFO, logger="ros_sugar_monitor.launcher")
    launcher.add_pkg(components=[BaseComponent("victim"), BaseComponent("bystander")], multiprocessing=True)
    launcher.on_process_fail(max_retries=1, backoff=FAST, stable_after=120.0)  # the two crashes count as in a row
    launcher.start()
    first = launcher.process("victim")
    assert first is not None
    os.kill(first.pid, signal.SIGKILL)
    wait_for(lambda: (p := launcher.process("victim")) is not None and p.pid != first.pid, 5.0,
             what="the respawn (back-off 0.2 s)")
    wait_for(lambda: _state(probe, "victim") == "active", 20.0, what="victim ACTIVE after the respawn")
    second = launcher.process("victim")
    assert second is not None
    os.kill(second.pid, signal.SIGKILL)
    wait_for(lambda: launcher.respawn_state("victim").gave_up, 5.0, what="the launcher to give up")
    assert any("'victim' exited with -9, crash 2 in a row: giving up" in r.getMessage() for r in caplog.records)
    assert launcher.process("victim") is second and second.poll() == -9
    assert _state(probe, "bystander") == "active"


def test_a_refused_recipe_starts_nothing(processes: ProcessSupervisor) -> None:
    """A lambda action in multi-process mode: one line naming the event, raised by start(), no process started."""
    battery = Topic(name="/battery_level", msg_type=Float32)
    low = Event(battery.msg.data < 10.0, name="low_battery")
    launcher = Launcher()
    launcher.add_pkg(components=[BaseComponent("nav")], events_actions={low: Action(lambda: None)},
                     multiprocessing=True)
    before = {pid for pid, ppid, _ in group_members(os.getpgid(0))}
    with pytest.raises(InvalidRecipe, match=r"^event 'low_battery': .*lambda[^\n]*$"):
        launcher.start()
    assert launcher.process("nav") is None and launcher.process("monitor") is None
    assert {pid for pid, ppid, _ in group_members(os.getpgid(0))} <= before
    with pytest.raises(ValueError, match="no components"):
        Launcher().bringup()


@pytest.mark.parametrize("multiprocessing", [True, False], ids=["multiprocess", "threaded"])
def test_a_respawn_of_a_component_not_added_is_refused_before_anything_starts(multiprocessing: bool) -> None:
    """`actions.respawn(component="navigatr")` (a typo): start() refuses it naming the event and the name,
    and nothing is started (a lifecycle built-in on another node of the graph stays allowed)."""
    trigger = Topic(name="/typo/trigger", msg_type="std_msgs/msg/Int32")
    launcher = Launcher()
    launcher.add_pkg(components=[BaseComponent("navigator")], multiprocessing=multiprocessing, events_actions={
        Event(trigger.msg.data == 5, name="typo"): actions.respawn(component="navigatr"),
        Event(trigger.msg.data == 6, name="elsewhere"): actions.stop(component="nav2_controller")})
    with pytest.raises(InvalidRecipe, match=r"^event 'typo': action 'respawn' names component 'navigatr'"):
        launcher.start()
    assert launcher.process("navigator") is None and not launcher.components[0]._node_started


def test_sigint_to_a_launcher_process_exits_0_and_leaves_no_process(processes: ProcessSupervisor,
                                                                    probe: Node) -> None:
    """A recipe script (one class defined in it, loaded by path): both ACTIVE; SIGINT -> exit 0, nothing left."""
    proc = processes.start([sys.executable, str(_HERE / "launcher_recipe.py")], name="recipe")
    wait_for(lambda: "component(s) up" in proc.output() or proc.poll() is not None, 30.0, what="the recipe up")
    assert proc.poll() is None, proc.output()
    assert _state(probe, "beacon") == "active" and _state(probe, "navigator") == "active"
    interrupt_and_expect_a_clean_exit(proc, children=3)


def test_sigint_during_the_bring_up_exits_0_at_once(processes: ProcessSupervisor) -> None:
    """SIGINT while a component's configure hangs (activation_timeout a minute): the bring-up is cut short,
    everything is shut down, exit 0 with no traceback and no process left, well before the timeout."""
    proc = processes.start([sys.executable, str(_HERE / "launcher_recipe.py"), "--stuck"], name="recipe")
    wait_for(lambda: "configuring for ever" in proc.output() or proc.poll() is not None, 30.0,
             what="the stuck configure under way")
    interrupt_and_expect_a_clean_exit(proc, children=3)
    assert "bring-up cut short" in proc.output(), proc.output()



def test_threaded_mode_brings_components_up_and_down() -> None:
    """Threaded: each component on its own context in this process, ACTIVE after start(), FINALIZED after stop();
    launcher.fallback_rate sets every component's rate of fallback checks."""
    a, b = BaseComponent("thr_a"), BaseComponent("thr_b")
    launcher = Launcher()
    launcher.add_pkg(components=[a, b], components_to_activate_on_start=[a], activate_all_components_on_start=False)
    launcher.fallback_rate = 4.0
    with pytest.raises(ValueError, match="fallback_rate must be a rate in Hz > 0"):
        launcher.fallback_rate = 0
    try:
        launcher.start()
        assert (a.lifecycle_state, b.lifecycle_state) == ("active", "unconfigured")
        assert a.context is not b.context
        # Sugarcoat's fallback_rate reaches every component: its fallback checks run at 4 Hz
        assert launcher.fallback_rate == 4.0 and a.config.fallback_rate == b.config.fallback_rate == 4.0
        assert a._fallback_timer.timer_period_ns == 250_000_000
    finally:
        launcher.stop()
    assert a.lifecycle_state == "finalized"


class _Counting(BaseComponent):
    """Counts its activations (a lifecycle restart adds one)."""

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.activations = 0

    def on_activate(self, state: Any) -> Any:
        self.activations += 1
        return super().on_activate(state)


def _namespaced_recipe(ns: str) -> tuple[Launcher, _Counting]:
    worker = _Counting("worker")
    trigger = Topic(name=f"/ns_test/{ns}/trigger", msg_type="std_msgs/msg/Int32", data_timeout=None)
    launcher = Launcher(namespace=ns, activation_timeout=20.0)
    launcher.add_pkg(components=[worker], events_actions={
        Event(trigger.msg.data == 5, name=f"{ns}_respawn"): actions.respawn(component=worker),
        Event(trigger.msg.data == 9, name=f"{ns}_finish"): actions.shutdown_all(reason=f"{ns} is done")})
    return launcher, worker


def test_process_level_actions_stay_in_their_launchers_namespace(ros_context: Context) -> None:
    """Two recipes in two namespaces on one domain (threaded): robot_a's respawn and shutdown_all reach
    robot_a's Launcher only (the requests' topics resolve in the namespace)."""
    a, worker_a = _namespaced_recipe("robot_a")
    b, worker_b = _namespaced_recipe("robot_b")
    node = Node("ns_probe", context=ros_context)
    trigger_a = node.create_publisher(Int32, "/ns_test/robot_a/trigger", 10)
    traces = Recorder(node, EventTrace, "/robot_a/sugar/events")  # the trace topic is the namespace's too
    try:
        with Spinning(ros_context, node):
            a.start()
            b.start()
            wait_for(lambda: trigger_a.get_subscription_count() > 0, 20.0, what="robot_a's monitor")
            assert worker_a.activations == worker_b.activations == 1
            trigger_a.publish(Int32(data=5))
            trace = wait_for(lambda: [t for t in traces.snapshot() if t.event_name == "robot_a_respawn"], 20.0,
                             what="robot_a's respawn traced")[0]
            assert trace.success, trace.outcome
            wait_for(lambda: worker_a.activations == 2, 20.0, what="robot_a's worker restarted")
            trigger_a.publish(Int32(data=9))
            assert a.wait(20.0) and a.shutdown_reason == "shutdown_all: 'robot_a is done'"
            assert not b.wait(1.0) and b.shutdown_reason is None  # absence: a bounded look, after a's has come
            assert worker_b.activations == 1
    finally:
        a.stop()
        b.stop()
        node.destroy_node()


def test_a_respawn_that_does_not_come_up_is_a_crash_then_given_up(launcher: Launcher, probe: Node, tmp_path: Path,
                                                                  monkeypatch: pytest.MonkeyPatch,
                                                                  caplog: pytest.LogCaptureFixture,
                                                                  importable_here: None) -> None:
    """A respawned process whose activation fails is not left INACTIVE: it is killed and counted as a crash,
    respawned within the budget, then given up (logged)."""
    monkeypatch.setenv("SUGAR_TEST_MARKER", str(tmp_path / "activated"))
    sys.path.insert(0, str(_HERE))
    import faulty_components

    caplog.set_level(logging.INFO, logger="ros_sugar_monitor.launcher")
    launcher.add_pkg(components=[faulty_components.FailsActivationOnceRespawned("driver")], multiprocessing=True)
    launcher.on_process_fail(max_retries=2, backoff=FAST, stable_after=600.0)
    launcher.start()
    first = launcher.process("driver")
    assert first is not None and _state(probe, "driver") == "active"
    pub = probe.create_publisher(String, "/sugar/respawn", 10)
    wait_for(lambda: pub.get_subscription_count() > 0, 10.0, what="the launcher's respawn subscription")
    pub.publish(String(data="driver"))  # respawn 1 (requested); its process fails to activate: crash -> 2
    wait_for(lambda: launcher.respawn_state("driver").gave_up, 120.0, what="the launcher to give up")
    killed = [r for r in caplog.records if "did not come up after a respawn: killed" in r.getMessage()]
    assert len(killed) == 2, [r.getMessage() for r in caplog.records]
    assert any("crash 3 in a row: giving up" in r.getMessage() for r in caplog.records)
    assert len([r for r in caplog.records if "respawned 'driver'" in r.getMessage()]) == 2


def test_the_monitors_log_level_is_the_recipes_to_set_in_both_modes() -> None:
    """Launcher(monitor_log_level="warn"): threaded, the Monitor's own logger is at WARN (its components' are
    not); multi-process, its process gets --log-level warn; a level that is none is refused, naming it."""
    from rclpy.impl.logging_severity import LoggingSeverity

    from ros_sugar_monitor.recipe_params import InvalidRecipe

    with pytest.raises(InvalidRecipe, match=r"Launcher: monitor_log_level 'loud' is not one of debug, info, warn"):
        Launcher(monitor_log_level="loud")
    launcher = Launcher(monitor_log_level="WARN")
    launcher.add_pkg(components=[BaseComponent("quiet_worker")], multiprocessing=False)
    try:
        launcher.start()
        assert isinstance(launcher.run, ThreadedRun)
        monitor = launcher.run.monitor_node
        assert monitor is not None
        assert monitor.get_logger().get_effective_level() == LoggingSeverity.WARN
        worker = launcher.components[0]
        assert worker.get_logger().get_effective_level() != LoggingSeverity.WARN
    finally:
        launcher.stop()
        # the level is the process's "monitor" logger's: put back, or the next test's Monitor inherits WARN
        rclpy.logging.set_logger_level(MONITOR_NODE, LoggingSeverity.UNSET)
    multi = Launcher(monitor_log_level="warn")
    multi.add_pkg(components=[BaseComponent("quiet_proc")], multiprocessing=True)
    try:
        multi.start()
        proc = multi.process("monitor")
        assert proc is not None
        at = proc.argv.index("--log-level")
        assert proc.argv[at + 1] == "warn"
    finally:
        multi.stop()
