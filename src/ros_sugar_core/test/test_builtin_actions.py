"""Every built-in action against real nodes: log, publish_message, start, stop, restart,
update_parameter, send_srv_request, broadcast_status (local and through ROS services)."""

from __future__ import annotations

from typing import Any

import pytest
from rclpy.context import Context
from rclpy.node import Node
from std_msgs.msg import Float32 as RosFloat32
from std_srvs.srv import Trigger

from ros_sugar import actions
from ros_sugar.core import ActionContext, BaseComponentConfig
from ros_sugar.core.base_component import BaseComponent
from ros_sugar.errors import InvalidAction, ServiceTimeout
from ros_sugar.io import QoSConfig, Topic
from ros_sugar.io.supported_types import Float32
from ros_sugar.testing import Recorder, Spinning, wait_for
from ros_sugar.utils import component_action
from ros_sugar_msgs.msg import ComponentStatus

# status_rate 0.01 Hz: no heartbeat within a test, so every status message seen is a broadcast
QUIET = BaseComponentConfig(status_rate=0.01, heartbeat_timeout=300.0, action_timeout=5.0)


class Driver(BaseComponent):
    def __init__(self, name: str) -> None:
        super().__init__(name, config=QUIET)

    def init_node(self, **kwargs: Any) -> None:
        super().init_node(**kwargs)
        self.declare_parameter("speed", 1.0)


class Navigator(BaseComponent):
    """The seed's Navigator: its own @component_action `stop` means "stop the robot", not the lifecycle."""

    def __init__(self, name: str) -> None:
        super().__init__(name, config=QUIET)
        self.robot_stops = 0

    @component_action
    def stop(self) -> bool:
        self.robot_stops += 1
        return True


@pytest.fixture
def rig(ros_context: Context) -> Any:
    """A Driver component and a 'monitor' node doing the actions' I/O, both spinning."""
    driver = Driver("driver")
    driver.init_node(context=ros_context)
    monitor = Node("monitor", context=ros_context)
    with Spinning(ros_context, driver, monitor):
        yield driver, monitor, ActionContext(node=monitor, timeout=5.0)
    driver.destroy_node()
    monitor.destroy_node()


def test_log_writes_the_message(rig: Any, capfd: pytest.CaptureFixture[str]) -> None:
    """log(msg=...) logs at INFO on the context's node (or the named logger) and succeeds."""
    _driver, _monitor, ctx = rig
    assert actions.log(msg="battery low: 9.5").execute(ctx) is True
    assert actions.log(msg="from a named logger", logger_name="sugar_demo").execute(ctx) is True
    err = capfd.readouterr()
    text = err.err + err.out
    assert "battery low: 9.5" in text and "[monitor]" in text
    assert "from a named logger" in text and "[sugar_demo]" in text


def test_publish_message_publishes_through_a_prepared_publisher(rig: Any, ros_context: Context) -> None:
    """publish_message: prepared once (publisher made), then each run publishes the message."""
    _driver, _monitor, ctx = rig
    topic = Topic(name="/sugar_test/cmd", msg_type=Float32, qos_profile=QoSConfig(durability="transient_local"))
    listener = Node("listener", context=ros_context)
    received = Recorder(listener, RosFloat32, "/sugar_test/cmd")
    action = actions.publish_message(topic=topic, msg=RosFloat32(data=0.25))
    action.prepare(ctx)
    publisher = ctx.resources[("publisher", "/sugar_test/cmd")]
    with Spinning(ros_context, listener):
        wait_for(lambda: publisher.get_subscription_count() > 0, 10.0, what="listener matched")
        assert action.execute(ctx) is True
        wait_for(lambda: received.snapshot(), 10.0, what="published message")
    listener.destroy_node()
    assert received.snapshot()[0].data == 0.25
    with pytest.raises(InvalidAction, match="msg must be a std_msgs/msg/Float32"):
        actions.publish_message(topic=topic, msg="0.25")


@pytest.mark.parametrize("by_name", [False, True], ids=["local", "lifecycle_services"])
def test_start_stop_restart(rig: Any, by_name: bool) -> None:
    """start configures+activates, stop deactivates, restart cycles back to active; locally or via services."""
    driver, _monitor, ctx = rig
    target = "driver" if by_name else driver
    assert driver.lifecycle_state == "unconfigured"
    assert actions.start(component=target).execute(ctx) is True
    assert driver.lifecycle_state == "active"
    assert actions.stop(component=target).execute(ctx) is True
    assert driver.lifecycle_state == "inactive"
    assert actions.restart(component=target).execute(ctx) is True
    assert driver.lifecycle_state == "active"


def test_lifecycle_action_on_a_missing_component_times_out_clearly(rig: Any) -> None:
    """A lifecycle action on a component that is not there raises naming the service."""
    _driver, _monitor, ctx = rig
    ctx.timeout = 0.5
    with pytest.raises(ServiceTimeout, match="'/ghost/get_state' not available") as err:
        actions.start(component="ghost").execute(ctx)
    assert isinstance(err.value, TimeoutError)


@pytest.mark.parametrize("by_name", [False, True], ids=["local", "lifecycle_services"])
def test_shutdown_finalizes_from_any_primary_state(rig: Any, by_name: bool) -> None:
    """shutdown takes the lifecycle "shutdown" transition from ACTIVE (and is done once FINALIZED)."""
    driver, _monitor, ctx = rig
    target = "driver" if by_name else driver
    assert actions.start(component=target).execute(ctx) is True
    assert actions.shutdown(component=target).execute(ctx) is True
    assert driver.lifecycle_state == "finalized"
    assert actions.shutdown(component=target).execute(ctx) is True


@pytest.mark.parametrize("by_name", [False, True], ids=["local", "lifecycle_services"])
def test_lifecycle_builtins_ignore_a_subclass_method_of_the_same_name(ros_context: Context, by_name: bool) -> None:
    """The seed's Navigator defines stop() (stop the robot): actions.stop still deactivates the node."""
    nav = Navigator("navigator")
    nav.init_node(context=ros_context)
    monitor = Node("nav_monitor", context=ros_context)
    ctx = ActionContext(node=monitor, timeout=5.0)
    target = "navigator" if by_name else nav
    try:
        with Spinning(ros_context, nav, monitor):
            assert actions.start(component=target).execute(ctx) is True
            assert actions.stop(component=target).execute(ctx) is True
            assert nav.lifecycle_state == "inactive"
            assert actions.restart(component=target).execute(ctx) is True
            assert nav.lifecycle_state == "active"
        assert nav.robot_stops == 0
    finally:
        nav.destroy_node()
        monitor.destroy_node()


@pytest.mark.parametrize("by_name", [False, True], ids=["local", "set_parameters_service"])
def test_update_parameter(rig: Any, by_name: bool) -> None:
    """update_parameter sets the component's ROS parameter; an unknown parameter is refused."""
    driver, _monitor, ctx = rig
    target = "driver" if by_name else driver
    assert actions.update_parameter(component=target, param_name="speed", new_value=0.5).execute(ctx) is True
    assert driver.get_parameter("speed").value == 0.5
    assert actions.update_parameter(component=target, param_name="nope", new_value=1).execute(ctx) is False


def test_send_srv_request_calls_the_service(rig: Any, ros_context: Context) -> None:
    """send_srv_request calls a real std_srvs/Trigger server once per run."""
    _driver, _monitor, ctx = rig
    server = Node("server", context=ros_context)
    hits: list[int] = []

    def handle(_req: Any, resp: Any) -> Any:
        hits.append(1)
        resp.success = True
        return resp

    server.create_service(Trigger, "/sugar_test/reset", handle)
    action = actions.send_srv_request(srv_name="/sugar_test/reset", srv_type=Trigger,
                                      srv_request_msg=Trigger.Request())
    action.prepare(ctx)
    with Spinning(ros_context, server):
        assert action.execute(ctx) is True
        assert action.execute(ctx) is True
    server.destroy_node()
    assert hits == [1, 1]
    with pytest.raises(InvalidAction, match="not of the form 'pkg/srv/Type'") as err:
        actions.send_srv_request(srv_name="/x", srv_type="os/system")
    assert err.value.__cause__ is not None
    with pytest.raises(InvalidAction, match="no service package 'nope'"):
        actions.send_srv_request(srv_name="/x", srv_type="nope/srv/Trigger")


@pytest.mark.parametrize("by_name", [False, True], ids=["local", "execute_method_service"])
def test_broadcast_status_publishes_the_status_now(rig: Any, ros_context: Context, by_name: bool) -> None:
    """broadcast_status makes the component publish its status at once (no heartbeat runs here)."""
    driver, _monitor, ctx = rig
    listener = Node("status_listener", context=ros_context)
    status = Recorder(listener, ComponentStatus, "/driver/status")
    with Spinning(ros_context, listener):
        wait_for(lambda: driver._status_pub.get_subscription_count() > 0, 10.0, what="status listener matched")
        assert status.snapshot() == []
        result = actions.broadcast_status(component="driver" if by_name else driver).execute(ctx)
        wait_for(lambda: status.snapshot(), 10.0, what="broadcast status")
    listener.destroy_node()
    assert result is None  # a report, not a recovery
    assert status.snapshot()[0].status == ComponentStatus.STATUS_HEALTHY
