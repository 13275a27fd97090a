"""A component in its own process, driven from this one through the standard lifecycle_msgs services."""

from __future__ import annotations

import signal
from typing import Any

from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rclpy.context import Context
from rclpy.node import Node

from ros_sugar import actions
from ros_sugar.core import ActionContext
from ros_sugar.testing import Recorder, Spinning, wait_for
from ros_sugar_monitor.processes import ProcessSupervisor
from ros_sugar_msgs.msg import ComponentStatus
from ros_sugar_msgs.srv import ExecuteMethod


def _call(client: Any, request: Any) -> Any:
    assert client.wait_for_service(timeout_sec=20.0), f"{client.srv_name} not available"
    future = client.call_async(request)
    return wait_for(lambda: future.result() if future.done() else None, 10.0, what=f"{client.srv_name} answer")


def test_lifecycle_driven_from_another_process(ros_context: Context, processes: ProcessSupervisor) -> None:
    """configure/activate/deactivate/cleanup/shutdown via ChangeState, state via GetState, health on
    /lidar/status, an invalid transition refused with an answer; SIGTERM then exits 0."""
    proc = processes.run_ros("ros_sugar_monitor", "component", "--ros-args", "-r", "__node:=lidar")
    manager = Node("manager", context=ros_context)
    change = manager.create_client(ChangeState, "/lidar/change_state")
    get = manager.create_client(GetState, "/lidar/get_state")
    status = Recorder(manager, ComponentStatus, "/lidar/status")

    def state() -> str:
        return str(_call(get, GetState.Request()).current_state.label)

    def transition(transition_id: int) -> bool:
        return bool(_call(change, ChangeState.Request(transition=Transition(id=transition_id))).success)

    with Spinning(ros_context, manager):
        assert state() == "unconfigured"
        assert transition(Transition.TRANSITION_CONFIGURE) and state() == "inactive"
        assert transition(Transition.TRANSITION_ACTIVATE) and state() == "active"
        assert transition(Transition.TRANSITION_DEACTIVATE) and state() == "inactive"
        assert not transition(Transition.TRANSITION_DEACTIVATE)  # not a valid transition from inactive
        assert state() == "inactive"
        # the built-in restart action, from this process, goes through the same services
        assert actions.restart(component="lidar").execute(ActionContext(node=manager, timeout=10.0)) is True
        assert state() == "active"
        # and execute_method answers from the other process
        response = _call(manager.create_client(ExecuteMethod, "/lidar/execute_method"),
                         ExecuteMethod.Request(name="stop"))
        assert response.success and state() == "inactive"
        wait_for(lambda: len(status.snapshot()) >= 3, 10.0, what="heartbeats from the component process")
        assert transition(Transition.TRANSITION_INACTIVE_SHUTDOWN) and state() == "finalized"
    manager.destroy_node()
    assert {m.status for m in status.snapshot()} == {ComponentStatus.STATUS_HEALTHY}
    code = proc.stop(signal.SIGTERM)
    output = proc.output()
    assert code == 0, output
    assert "Traceback" not in output, output
