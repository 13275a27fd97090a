"""A component in its own process, driven from this one through the standard lifecycle_msgs services."""

from __future__ import annotations

import signal

from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rclpy.context import Context
from rclpy.node import Node

from ros_sugar import actions
from ros_sugar.core import ActionContext
from ros_sugar.testing import Recorder, ServiceCaller, Spinning, wait_for
from ros_sugar_monitor.processes import ProcessSupervisor
from ros_sugar_msgs.msg import ComponentStatus
from ros_sugar_msgs.srv import ExecuteMethod


def test_lifecycle_driven_from_another_process(ros_context: Context, processes: ProcessSupervisor) -> None:
    """configure/activate/deactivate/cleanup/shutdown via ChangeState, state via GetState, health on
    /lidar/status, an invalid transition refused with an answer; SIGTERM then exits 0."""
    proc = processes.run_ros("ros_sugar_monitor", "component", "--ros-args", "-r", "__node:=lidar")
    manager = Node("manager", context=ros_context)
    services = ServiceCaller(manager)
    status = Recorder(manager, ComponentStatus, "/lidar/status")

    def state() -> str:
        return str(services.call(GetState, "/lidar/get_state", GetState.Request(), retry=True).current_state.label)

    def transition(transition_id: int) -> bool:
        request = ChangeState.Request(transition=Transition(id=transition_id))
        return bool(services.call(ChangeState, "/lidar/change_state", request).success)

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
        response = services.call(ExecuteMethod, "/lidar/execute_method", ExecuteMethod.Request(name="stop"))
        assert response.success and state() == "inactive"
        wait_for(lambda: len(status.snapshot()) >= 3, 10.0, what="heartbeats from the component process")
        assert transition(Transition.TRANSITION_INACTIVE_SHUTDOWN) and state() == "finalized"
    manager.destroy_node()
    assert {m.status for m in status.snapshot()} == {ComponentStatus.STATUS_HEALTHY}
    code = proc.stop(signal.SIGTERM)
    output = proc.output()
    assert code == 0, output
    assert "Traceback" not in output, output
