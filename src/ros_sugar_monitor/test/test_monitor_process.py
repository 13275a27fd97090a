"""The `monitor` executable with a params file, against `component` processes, over real DDS: events
reach component methods in their process, outcomes are traced, health is diagnosed and acted on."""

from __future__ import annotations

import json
import os
import signal
import time
from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.context import Context
from rclpy.node import Node
from std_msgs.msg import Float32, Int32, String

from ros_sugar import actions
from ros_sugar.core import Action, Event
from ros_sugar.io import Topic
from ros_sugar.testing import Recorder, Spinning, call_service, wait_for
from ros_sugar_monitor.processes import ManagedProcess, ProcessSupervisor
from ros_sugar_msgs.msg import ComponentStatus, EventTrace
from ros_sugar_msgs.srv import ExecuteMethod

_HERE = Path(__file__).resolve().parent
WAIT = 20.0  # seconds: discovery and process start-up on a loaded 2-core machine


def _env() -> dict[str, str]:
    """Ours (with the session's ROS domain, set by a fixture) and this directory on PYTHONPATH."""
    return {**os.environ, "PYTHONPATH": f"{_HERE}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}


def _params_file(path: Path, events_actions: dict[Event, list[Action]], **params: Any) -> Path:
    values = {"events": json.dumps([e.to_dict() for e in events_actions]),
              "actions": json.dumps({e.id: [a.to_dict() for a in acts] for e, acts in events_actions.items()}),
              **{k: json.dumps(v) for k, v in params.items()}}
    lines = ["/**:", "  ros__parameters:"] + [f"    {k}: {json.dumps(v)}" for k, v in values.items()]
    path.write_text("\n".join(lines) + "\n")
    return path


def _monitor(processes: ProcessSupervisor, params: Path) -> ManagedProcess:
    return processes.run_ros("ros_sugar_monitor", "monitor", "--ros-args", "--params-file", str(params), env=_env())


def _component(processes: ProcessSupervisor, name: str, **config: Any) -> ManagedProcess:
    args = ["--ros-args", "-r", f"__node:={name}", "-p", "component_class:=monitor_recipe:ValueRecorder"]
    if config:
        args += ["-p", f"config:='{json.dumps(config)}'"]
    return processes.run_ros("ros_sugar_monitor", "component", *args, name=name, env=_env())


def _call(node: Node, component: str, method: str) -> Any:
    response = call_service(node, ExecuteMethod, f"/{component}/execute_method", ExecuteMethod.Request(name=method),
                            WAIT, retry=True)  # getters only
    assert response.success, response.error_msg
    return json.loads(response.response_json)


def _activate(node: Node, component: str) -> None:
    """Configure and activate `component` over its lifecycle services, as the Launcher does."""
    from ros_sugar.core.lifecycle_client import LifecycleClient

    client = LifecycleClient(node, f"/{component}")
    try:
        deadline = time.monotonic() + WAIT
        assert client.wait_ready(deadline, lambda: True) and client.bring_to("active", deadline)
    finally:
        client.destroy()


def _status(arrays: Recorder, name: str) -> DiagnosticStatus | None:
    for array in reversed(arrays.snapshot()):
        for status in array.status:
            if status.name == name:
                return status
    return None


def test_events_run_component_methods_in_their_process_and_are_traced(
        tmp_path: Path, ros_context: Context, processes: ProcessSupervisor) -> None:
    """Publisher -> monitor process -> `target.record(value=/level.data)` in the component's process: on_change
    fires once per edge with the triggering value; an action that raises and one that hangs do not stop the
    others; each outcome is an EventTrace; /diagnostics has the component and the Monitor; SIGINT -> 0."""
    level = Topic(name="/level", msg_type="std_msgs/msg/Float32")
    trigger = Topic(name="/trigger", msg_type="std_msgs/msg/Int32")
    low = Event(level.msg.data < 5.0, on_change=True, name="low_level")
    boom = Event(trigger.msg.data == 1, name="boom")
    hang = Event(trigger.msg.data == 2, name="hang")
    fns = ["monitor_recipe:boom", "monitor_recipe:hang"]
    recipe = {low: [Action.component_method("target", "record", kwargs={"value": level.msg.data})],
              boom: [Action.from_dict({"schema": "ros_sugar/action", "version": 1, "kind": "function",
                                       "function": "monitor_recipe:boom"}, allowed_functions=fns),
                     actions.log(msg="after boom")],
              hang: [Action.from_dict({"schema": "ros_sugar/action", "version": 1, "kind": "function",
                                       "function": "monitor_recipe:hang"}, allowed_functions=fns)]}
    params = _params_file(tmp_path / "monitor.yaml", recipe, allowed_functions=fns,
                          components={"target": {"heartbeat_timeout": 2.0}})
    component = _component(processes, "target")
    monitor = _monitor(processes, params)
    node = Node("probe", context=ros_context)
    traces = Recorder(node, EventTrace, "/sugar/events")
    diagnostics = Recorder(node, DiagnosticArray, "/diagnostics")
    level_pub = node.create_publisher(Float32, "/level", 10)
    trigger_pub = node.create_publisher(Int32, "/trigger", 10)
    with Spinning(ros_context, node):
        assert _call(node, "target", "pid") == component.pid
        wait_for(lambda: (level_pub.get_subscription_count() and trigger_pub.get_subscription_count())
                 or monitor.poll() is not None, WAIT, what="the monitor's subscriptions")
        assert monitor.poll() is None, monitor.output()
        trigger_pub.publish(Int32(data=2))  # hangs for ever on a worker
        trigger_pub.publish(Int32(data=1))  # raises
        for value in (9.0, 3.0, 2.0, 8.0, 1.0):  # two edges into < 5: at 3.0 and at 1.0
            level_pub.publish(Float32(data=value))
        wait_for(lambda: len([t for t in traces.snapshot() if t.event_name in ("low_level", "boom")]) >= 4,
                 WAIT, what="traces of both low_level firings and both boom actions")
        assert _call(node, "target", "recorded") == [3.0, 1.0]
        by_event = {(t.event_name, t.action_name): t for t in traces.snapshot()}
        record = by_event[("low_level", "target.record")]
        assert record.success and record.event_id == low.id and record.latency_s > 0
        assert json.loads(record.values_json) in ({"/level.data": 3.0}, {"/level.data": 1.0})
        assert record.trigger_stamp.sec > 0
        failed = by_event[("boom", "monitor_recipe:boom")]
        assert not failed.success and "raised RuntimeError: boom" in failed.outcome
        assert by_event[("boom", "log")].success  # the next action of the event still ran
        assert ("hang", "monitor_recipe:hang") not in by_event  # still hanging, and it blocked nothing
        wait_for(lambda: _status(diagnostics, "sugar/target") is not None
                 and _status(diagnostics, "sugar/monitor") is not None, WAIT, what="/diagnostics")
        target, own = _status(diagnostics, "sugar/target"), _status(diagnostics, "sugar/monitor")
        assert target is not None and own is not None
        # never configured (execute_method needs no lifecycle): its HEALTHY heartbeat alone is not health
        assert target.message.startswith(("STARTING", "INACTIVE")), target.message
        assert "lifecycle unconfigured, not active" in target.message
        assert {kv.key for kv in own.values} >= {"events", "firings", "action_failures"}

        def counted() -> dict[str, str]:  # a later /diagnostics than the messages (1 Hz)
            status = _status(diagnostics, "sugar/monitor")
            values = {kv.key: kv.value for kv in status.values} if status is not None else {}
            return values if values.get("messages", "0") != "0" else {}

        values = wait_for(counted, WAIT, what="the messages counted in /diagnostics")
        assert float(values["evaluation_us_per_message"]) > 0, values
    node.destroy_node()
    assert monitor.stop(signal.SIGINT, timeout=10.0) == 0, monitor.output()
    output = monitor.output()
    assert "Traceback" not in output, output
    assert "event 'low_level' fired: /level.data=3.0" in output, output
    assert "event 'boom': action 'monitor_recipe:boom' raised RuntimeError: boom" in output, output


def test_a_killed_component_is_reported_silent_restarted_then_respawned(
        tmp_path: Path, ros_context: Context, processes: ProcessSupervisor) -> None:
    """kill -9 of a component: SILENT (STALE) on /diagnostics, a lifecycle restart is tried (and fails: nobody
    answers), then a respawn is asked on /sugar/respawn with the component's name."""
    policy = {"start_grace": 10.0, "lifecycle_deadline": 0.6, "max_retries": 3, "stable_after": 1.0,
              "backoff": {"initial": 0.1, "factor": 1.0, "max_delay": 0.1}}
    params = _params_file(tmp_path / "monitor.yaml", {}, components={"victim": {"heartbeat_timeout": 0.5}},
                          health_policy=policy)
    component = _component(processes, "victim", status_rate=20.0)
    monitor = _monitor(processes, params)
    node = Node("probe", context=ros_context)
    diagnostics = Recorder(node, DiagnosticArray, "/diagnostics")
    respawns = Recorder(node, String, "/sugar/respawn")
    with Spinning(ros_context, node):
        _activate(node, "victim")

        def alive() -> bool:
            status = _status(diagnostics, "sugar/victim")
            return status is not None and status.message.startswith("ALIVE")

        wait_for(lambda: alive() or monitor.poll() is not None, WAIT, what="the victim ALIVE in /diagnostics")
        assert monitor.poll() is None, monitor.output()
        component.send_signal(signal.SIGKILL)
        wait_for(lambda: [m.data for m in respawns.snapshot()] == ["victim"], WAIT, what="a respawn request")

        def silent() -> DiagnosticStatus | None:  # the 1 Hz status after the respawn was counted (2 restarts)
            status = _status(diagnostics, "sugar/victim")
            restarts = {kv.key: kv.value for kv in status.values}.get("restarts") if status is not None else None
            return status if status is not None and status.message.startswith("SILENT") and restarts in ("2", "3") \
                else None

        status = wait_for(silent, WAIT, what="the victim SILENT in /diagnostics, its respawn counted")
        assert status.level == DiagnosticStatus.STALE
    node.destroy_node()
    assert monitor.stop(signal.SIGINT, timeout=10.0) == 0, monitor.output()
    output = monitor.output()
    assert "component 'victim': lifecycle restart 1" in output and "lifecycle restart 'restart victim' raised" \
        in output, output
    assert "component 'victim': respawn restart 2" in output, output


def test_bad_parameters_end_the_monitor_with_one_clear_line(tmp_path: Path, processes: ProcessSupervisor) -> None:
    """An actions entry for an event id that does not exist: exit 1, the reason on one line, no traceback."""
    params = tmp_path / "bad.yaml"
    params.write_text('/**:\n  ros__parameters:\n    actions: "{\\"nope\\": []}"\n')
    proc = _monitor(processes, params)
    assert proc.wait(timeout=WAIT) == 1, proc.output()
    output = proc.output()
    assert "monitor: error: actions: 'nope' is not the id of an event in 'events'" in output, output
    assert "Traceback" not in output, output


def test_a_frozen_monitor_discards_its_verdicts_and_restarts_nothing_healthy(
        tmp_path: Path, ros_context: Context, processes: ProcessSupervisor) -> None:
    """The monitor process publishes its own heartbeat (/monitor/status, 5 Hz, HEALTHY, an instance id);
    SIGSTOP for 3 s (heartbeat_timeout 1 s), SIGCONT: it logs once that it was not running, and the healthy
    component gets no restart (without the rule it was judged silent for 3 s and restarted)."""
    params = _params_file(tmp_path / "monitor.yaml", {}, components={"sleeper": {"heartbeat_timeout": 1.0}},
                          health_policy={"start_grace": 10.0, "lifecycle_deadline": 2.0})
    _component(processes, "sleeper", status_rate=10.0)
    monitor = _monitor(processes, params)
    node = Node("probe", context=ros_context)
    diagnostics = Recorder(node, DiagnosticArray, "/diagnostics")
    beats = Recorder(node, ComponentStatus, "/monitor/status", depth=100)

    def alive_after(count: int) -> DiagnosticStatus | None:
        arrays = diagnostics.snapshot()[count:]
        for array in reversed(arrays):
            for status in array.status:
                if status.name == "sugar/sleeper" and status.message.startswith("ALIVE"):
                    return status
        return None

    try:
        with Spinning(ros_context, node):
            _activate(node, "sleeper")
            wait_for(lambda: alive_after(0) or monitor.poll() is not None, WAIT, what="the sleeper ALIVE")
            assert monitor.poll() is None, monitor.output()
            first = wait_for(lambda: len(beats.snapshot()) >= 6 and beats.snapshot(), WAIT, what="6 heartbeats")
            assert {b.status for b in first} == {ComponentStatus.STATUS_HEALTHY}
            assert len({b.instance_id for b in first}) == 1 and first[0].instance_id
            span = (first[5].header.stamp.sec + first[5].header.stamp.nanosec / 1e9
                    - first[0].header.stamp.sec - first[0].header.stamp.nanosec / 1e9)
            assert 0.6 < span < 2.0, span  # 5 periods of 0.2 s
            monitor.send_signal(signal.SIGSTOP)
            time.sleep(3.0)  # the freeze is the input: longer than heartbeat_timeout
            monitor.send_signal(signal.SIGCONT)
            wait_for(lambda: "monitor was not running for" in monitor.output(), WAIT, what="the freeze noticed")
            seen = len(diagnostics.snapshot())
            status = wait_for(lambda: alive_after(seen + 1), WAIT, what="the sleeper ALIVE after the freeze")
            assert {kv.key: kv.value for kv in status.values}["restarts"] == "0", status.message
    finally:
        monitor.send_signal(signal.SIGCONT)
        node.destroy_node()
    assert monitor.stop(signal.SIGINT, timeout=10.0) == 0, monitor.output()
    output = monitor.output()
    assert "restart 1" not in output and "Traceback" not in output, output
    (line,) = [x for x in output.splitlines() if "monitor was not running" in x]
    assert "(frozen?): verdicts discarded, every component gets its start grace again" in line, line
    frozen = float(line.split("monitor was not running for ")[1].split(" s")[0])
    assert 2.5 < frozen < 10.0, line
