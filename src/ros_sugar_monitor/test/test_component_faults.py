"""The `component` executable under faults, in real child processes: hostile requests, hung steps and
fallbacks at SIGTERM, and a 1 kHz input kept whole while the component is busy elsewhere."""

from __future__ import annotations

import json
import os
import signal
import sys
import time
from pathlib import Path
from typing import Any

import pytest
from lifecycle_msgs.srv import ChangeState, GetState
from rclpy.context import Context
from rclpy.node import Node
from std_msgs.msg import Header

from ros_sugar.core import Action, ComponentFallbacks, Fallback
from ros_sugar.core.lifecycle_client import LifecycleClient
from ros_sugar.io import Topic
from ros_sugar.testing import Recorder, Spinning, call_service, wait_for
from ros_sugar_monitor.processes import ManagedProcess, ProcessSupervisor
from ros_sugar_msgs.msg import ComponentStatus
from ros_sugar_msgs.srv import ExecuteMethod

_HERE = Path(__file__).resolve().parent
SIGNAL_DEADLINE = 5.0  # seconds a component process has to exit after SIGINT/SIGTERM
WAIT = 20.0  # seconds a lifecycle call may take


def _start(processes: ProcessSupervisor, name: str, cls: str | None = None, **config: Any) -> ManagedProcess:
    args = ["--ros-args", "-r", f"__node:={name}"]
    if cls is not None:
        args += ["-p", f"component_class:=faulty_components:{cls}"]
    if config:
        args += ["-p", f"config:='{json.dumps(config)}'"]
    env = {**os.environ, "PYTHONPATH": f"{_HERE}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    return processes.run_ros("ros_sugar_monitor", "component", *args, env=env)


def _activate(node: Node, name: str) -> None:
    """Configure and activate `name` through the Launcher's client (a lost answer is seen in the state)."""
    client = LifecycleClient(node, f"/{name}")
    try:
        assert client.wait_ready(time.monotonic() + WAIT, alive=lambda: True), f"{name} never answered get_state"
        for label in ("configure", "activate"):
            assert client.change(label, time.monotonic() + WAIT), label
    finally:
        client.destroy()


def _state(node: Node, name: str) -> str:
    return str(call_service(node, GetState, f"/{name}/get_state", GetState.Request(), retry=True).current_state.label)


def _stopped_in_time(proc: ManagedProcess, sig: int) -> tuple[int, float, str]:
    began = time.monotonic()
    code = proc.stop(sig, timeout=SIGNAL_DEADLINE)
    return code, time.monotonic() - began, proc.output()


def test_a_hostile_request_does_not_kill_the_component_process(ros_context: Context,
                                                               processes: ProcessSupervisor) -> None:
    """kwargs_json of 200,000 brackets: success=False naming the limit; the process lives, its state holds."""
    proc = _start(processes, "target")
    node = Node("attacker", context=ros_context)
    with Spinning(ros_context, node):
        _activate(node, "target")
        deep = ExecuteMethod.Request(name="broadcast_status", kwargs_json="[" * 100000 + "]" * 100000)
        response = call_service(node, ExecuteMethod, "/target/execute_method", deep)
        assert response.success is False and "the limit is 65536" in response.error_msg
        assert proc.poll() is None, proc.output()
        assert _state(node, "target") == "active"
        assert call_service(node, ExecuteMethod, "/target/execute_method",
                     ExecuteMethod.Request(name="broadcast_status")).success
    node.destroy_node()
    code, _, output = _stopped_in_time(proc, signal.SIGTERM)
    assert code == 0 and "Traceback" not in output, output


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_hung_step_is_reported_and_a_signal_still_ends_the_process(ros_context: Context,
                                                                     processes: ProcessSupervisor, sig: int) -> None:
    """A step that never returns: 'step hung' on the status topic, lifecycle services still answer, and
    SIGTERM/SIGINT end the process with exit code 0 within the deadline."""
    proc = _start(processes, "stuck", "HangingStep", step_timeout=0.3, status_rate=20.0, heartbeat_timeout=0.5)
    node = Node("manager", context=ros_context)
    status = Recorder(node, ComponentStatus, "/stuck/status")
    with Spinning(ros_context, node):
        _activate(node, "stuck")
        wait_for(lambda: any("step hung for" in m.msg for m in status.snapshot()), 10.0, what="'step hung' status")
        assert _state(node, "stuck") == "active"
        beats = len(status.snapshot())
        wait_for(lambda: len(status.snapshot()) >= beats + 3, 10.0, what="heartbeats while the step hangs")
    node.destroy_node()
    code, took, output = _stopped_in_time(proc, sig)
    assert code == 0, f"exit {code} after {took:.1f}s:\n{output}"
    assert "Traceback" not in output, output


def test_a_hung_fallback_does_not_keep_the_process_alive_after_sigterm(ros_context: Context,
                                                                       processes: ProcessSupervisor) -> None:
    """A fallback action that never returns (and its hung worker) does not block a SIGTERM exit."""
    proc = _start(processes, "hungfb", "HangingFallback", action_timeout=0.3, status_rate=20.0,
                  heartbeat_timeout=0.5)
    node = Node("manager", context=ros_context)
    with Spinning(ros_context, node):
        _activate(node, "hungfb")
        wait_for(lambda: "timed out after 0.3s" in proc.output(), 10.0, what="the fallback to time out")
    node.destroy_node()
    code, took, output = _stopped_in_time(proc, signal.SIGTERM)
    assert code == 0, f"exit {code} after {took:.1f}s:\n{output}"


def test_a_busy_component_keeps_every_message_of_a_1khz_input(ros_context: Context,
                                                              processes: ProcessSupervisor) -> None:
    """1,000 messages at 1 kHz from this process all reach the component process, while its steps
    take 0.3 s, a 2 s execute_method call runs and its fallback hangs forever."""
    proc = _start(processes, "busy", "BusyListener", action_timeout=10.0)
    node = Node("source", context=ros_context)
    pub = node.create_publisher(Header, "/fast", 100)
    with Spinning(ros_context, node):
        _activate(node, "busy")
        wait_for(lambda: pub.get_subscription_count() > 0, 20.0, what="the component to subscribe to /fast")
        long_call = node.create_client(ExecuteMethod, "/busy/execute_method")
        assert long_call.wait_for_service(timeout_sec=10.0)
        pending = long_call.call_async(ExecuteMethod.Request(name="long_call"))
        period, next_at = 0.001, time.monotonic()
        for i in range(1000):
            pub.publish(Header(frame_id=str(i)))
            next_at += period
            time.sleep(max(0.0, next_at - time.monotonic()))  # pacing the publisher, not waiting on a result

        def received() -> int:
            return int(json.loads(call_service(node, ExecuteMethod, "/busy/execute_method",
                                        ExecuteMethod.Request(name="count")).response_json))

        wait_for(lambda: received() >= 1000, 10.0, what="all 1000 messages to arrive")
        assert received() == 1000
        assert wait_for(lambda: pending.result() if pending.done() else None, 10.0, what="the long call").success
    node.destroy_node()
    code, _, output = _stopped_in_time(proc, signal.SIGTERM)
    assert code == 0, output


@pytest.mark.parametrize(("param", "fragment"), [
    ("component_class:=faulty_components:Nope", "cannot be imported"),
    ("component_class:=os:path", "is not a BaseComponent subclass"),
    ("component_class:=no_colon", "is not of the form 'module:Class'"),
    ("config:='{\"loop_rate\": -1}'", "loop_rate must be a finite number > 0"),
    ("config:='{\"loop_rat\": 1}'", "unknown config field(s) loop_rat"),
    ("config:='{\"loop_rate\": 5.0, \"loop_rate\": 0.5}'", "duplicate key"),
    ("config:='{\"loop_rate\": Infinity}'", "Infinity"),
])
def test_bad_start_up_parameters_end_the_process_with_one_clear_line(processes: ProcessSupervisor, param: str,
                                                                     fragment: str) -> None:
    """A component_class or config that cannot be used: exit 1 with the reason, no traceback."""
    env = {**os.environ, "PYTHONPATH": f"{_HERE}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    proc = processes.run_ros("ros_sugar_monitor", "component", "--ros-args", "-r", "__node:=bad", "-p", param,
                             env=env)
    code = proc.wait(timeout=30.0)
    output = proc.output()
    assert code == 1 and fragment in output and "Traceback" not in output, output


def test_a_misspelled_parameter_is_named_by_the_component_process(processes: ProcessSupervisor) -> None:
    """`-p fallbaks:=...` would be ignored in silence: the process says which parameter was meant."""
    env = {**os.environ, "PYTHONPATH": f"{_HERE}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    proc = processes.run_ros("ros_sugar_monitor", "component", "--ros-args", "-r", "__node:=bad", "-p", "fallbaks:=x",
                             "-p", "component_class:=faulty_components:Nope", env=env)
    code = proc.wait(timeout=30.0)
    output = proc.output()
    assert "parameter 'fallbaks' is not one this node reads (did you mean 'fallbacks'?)" in output, output
    assert code == 1 and "cannot be imported" in output  # and it goes on to read the others


def test_a_slow_configure_over_ros_is_answered_with_its_true_outcome(ros_context: Context,
                                                                    processes: ProcessSupervisor) -> None:
    """ChangeState(configure) whose callback takes longer than action_timeout answers success=True when it
    is done (a transition cannot be abandoned, so it is not timed out); meanwhile the node answers
    get_state, and the long transition is reported on the status topic."""
    proc = _start(processes, "slowcfg", "SlowConfigure", action_timeout=0.5, step_timeout=0.3, status_rate=20.0,
                  heartbeat_timeout=0.5)
    node = Node("manager", context=ros_context)
    status = Recorder(node, ComponentStatus, "/slowcfg/status")
    with Spinning(ros_context, node):
        client = node.create_client(ChangeState, "/slowcfg/change_state")
        assert client.wait_for_service(timeout_sec=20.0)
        request = ChangeState.Request()
        request.transition.label = "configure"
        pending = client.call_async(request)
        wait_for(lambda: any("transition 'configure' hung for" in m.msg for m in status.snapshot()), 10.0,
                 what="the long configure reported")
        assert _state(node, "slowcfg") == "configuring"
        answer = wait_for(lambda: pending.result() if pending.done() else None, 10.0, what="the configure answer")
        assert answer.success and _state(node, "slowcfg") == "inactive"
        wait_for(lambda: status.snapshot()[-1].status == ComponentStatus.STATUS_HEALTHY, 10.0,
                 what="health back once the transition is over")
    node.destroy_node()
    code, _, output = _stopped_in_time(proc, signal.SIGTERM)
    assert code == 0, output


_SHUT_DOWN_UNDER_SPIN = """
import threading
from rclpy.node import Node
from ros_sugar_monitor._spin import spin_node

def make(context):
    node = Node("no_timer", context=context)
    def shut_down_as_the_signal_thread_does():
        threading.Event().wait(1.0)  # spin() is blocked in rcl_wait by now
        with context.handle:
            context.handle.shutdown()  # rcl_shutdown: no Python callback, no executor wake-up
        print("context shut down", flush=True)
    threading.Thread(target=shut_down_as_the_signal_thread_does, daemon=True).start()
    return node

raise SystemExit(spin_node(make, ["x"]))
"""


def test_spin_returns_when_the_context_is_shut_down_behind_its_back(processes: ProcessSupervisor) -> None:
    """rclpy's signal thread wakes the executor, then shuts the context down; when the wake-up wins, a
    node with no timer would wait for ever. spin_node notices the shutdown and returns 0."""
    proc = processes.start([sys.executable, "-c", _SHUT_DOWN_UNDER_SPIN])
    code = proc.wait(timeout=1.0 + SIGNAL_DEADLINE)
    assert code == 0 and "context shut down" in proc.output(), proc.output()


def _params_file(path: Path, params: dict[str, str]) -> Path:
    """A ROS params file for every node (``/**``); each value a single-quoted YAML scalar."""
    lines = ["/**:", "  ros__parameters:"]
    lines += [f"    {name}: '{value.replace(chr(39), chr(39) * 2)}'" for name, value in params.items()]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_a_params_file_gives_the_component_its_class_inputs_outputs_and_fallbacks(
        ros_context: Context, processes: ProcessSupervisor, tmp_path: Path) -> None:
    """docs/parameters.md: inputs get subscriptions, outputs publishers, and fallbacks referencing the
    component's own method (as JSON) recover it from the failure its first step reports."""
    fallbacks = ComponentFallbacks(on_algorithm_fail=Fallback(Action.component_method("recovering", "recover")))
    params = _params_file(tmp_path / "recovering.yaml", {
        "component_class": "faulty_components:Recovering",
        "config": json.dumps({"status_rate": 20.0, "heartbeat_timeout": 0.5}),
        "inputs": json.dumps([Topic(name="/scan_in", msg_type="std_msgs/msg/Float32").to_dict()]),
        "outputs": json.dumps([Topic(name="/scan_out", msg_type="std_msgs/msg/Float32").to_dict()]),
        "fallbacks": json.dumps(fallbacks.to_dict()),
    })
    env = {**os.environ, "PYTHONPATH": f"{_HERE}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    proc = processes.run_ros("ros_sugar_monitor", "component", "--ros-args", "-r", "__node:=recovering",
                             "--params-file", str(params), env=env)
    node = Node("manager", context=ros_context)
    status = Recorder(node, ComponentStatus, "/recovering/status")
    with Spinning(ros_context, node):
        _activate(node, "recovering")
        wait_for(lambda: node.count_subscribers("/scan_in") == 1 and node.count_publishers("/scan_out") == 1,
                 10.0, what="the input subscription and the output publisher")
        wait_for(lambda: ComponentStatus.STATUS_FAILURE_ALGORITHM_LEVEL in [m.status for m in status.snapshot()]
                 and status.snapshot()[-1].status == ComponentStatus.STATUS_HEALTHY, 10.0,
                 what="the failure, then HEALTHY through the fallback")
    node.destroy_node()
    code, _, output = _stopped_in_time(proc, signal.SIGTERM)
    assert code == 0, output


@pytest.mark.parametrize(("params", "fragment"), [
    ({"inputs": '{"name": "/x"}'}, "inputs: expected a JSON list of topics"),
    ({"inputs": '[{"name": "/x", "msg_type": "std_msgs/msg/Nope"}]'}, "Nope"),
    ({"fallbacks": '{"schema": "ros_sugar/fallbacks", "version": 1, "on_any_fail": 3}'}, "on_any_fail"),
    ({"config": "3"}, "component config must be an object"),
])
def test_bad_parameters_in_a_params_file_are_refused_with_one_line(processes: ProcessSupervisor, tmp_path: Path,
                                                                   params: dict[str, str], fragment: str) -> None:
    """Each parameter of a params file is checked: exit 1 naming it, no traceback."""
    proc = processes.run_ros("ros_sugar_monitor", "component", "--ros-args", "-r", "__node:=bad",
                             "--params-file", str(_params_file(tmp_path / "bad.yaml", params)))
    code = proc.wait(timeout=30.0)
    output = proc.output()
    assert code == 1 and fragment in output and "Traceback" not in output, output


@pytest.mark.parametrize(("sig", "cls", "config"), [
    (signal.SIGINT, "SlowConfigure", {}),
    (signal.SIGTERM, "SlowConfigure", {}),
    (signal.SIGTERM, "HangingConfigure", {"action_timeout": 60.0}),
], ids=["SIGINT", "SIGTERM", "SIGTERM-hung-for-ever"])
def test_a_signal_during_a_transition_ends_the_process_with_0(ros_context: Context, processes: ProcessSupervisor,
                                                              sig: signal.Signals, cls: str,
                                                              config: dict[str, float]) -> None:
    """SIGINT/SIGTERM while a configure callback is still running (1.5 s, or for ever with a 60 s
    action_timeout): exit 0 in time, nothing left in the process group."""
    from ros_sugar_monitor.testing import group_alive

    proc = _start(processes, "midcfg", cls, **config)
    node = Node("manager", context=ros_context)
    with Spinning(ros_context, node):
        client = node.create_client(ChangeState, "/midcfg/change_state")
        assert client.wait_for_service(timeout_sec=20.0)
        request = ChangeState.Request()
        request.transition.label = "configure"
        client.call_async(request)
        wait_for(lambda: _state(node, "midcfg") == "configuring", 10.0, what="the configure under way")
        code, took, output = _stopped_in_time(proc, sig)
    node.destroy_node()
    assert code == 0 and took < SIGNAL_DEADLINE, output
    assert not group_alive(proc.pid) and "Traceback" not in output, output


def test_losing_the_shutdown_race_to_rclpys_signal_thread_is_not_an_error() -> None:
    """rclpy's signal thread can shut the context down between try_shutdown's check and its call: that
    "already called" is swallowed (it printed a traceback at SIGINT, once in ~40 demo runs); others are not."""
    from ros_sugar_monitor._spin import _shut_down

    class Raced:
        def __init__(self, text: str) -> None:
            self.text = text

        def try_shutdown(self) -> None:
            raise RuntimeError(self.text)

    _shut_down(Raced("failed to shutdown: rcl_shutdown already called on the given context"))  # type: ignore[arg-type]
    with pytest.raises(RuntimeError, match="something else"):
        _shut_down(Raced("something else"))  # type: ignore[arg-type]
