"""Sugar's messages exist and cross a real publisher/subscriber intact."""

from __future__ import annotations

from typing import Any

from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy

from ros_sugar.testing import wait_for
from ros_sugar_msgs.msg import ComponentStatus, EventTrace
from ros_sugar_msgs.srv import ExecuteMethod


def _round_trip(context: Context, msg_type: Any, msg: Any) -> Any:
    node = Node("round_trip", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    received: list[Any] = []
    qos = QoSProfile(depth=10, reliability=QoSReliabilityPolicy.RELIABLE,
                     durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)
    node.create_subscription(msg_type, "/sugar_test/round_trip", received.append, qos)
    pub = node.create_publisher(msg_type, "/sugar_test/round_trip", qos)
    try:
        wait_for(lambda: pub.get_subscription_count() > 0, 10.0, what="subscriber matched")
        pub.publish(msg)
        wait_for(lambda: received, 10.0, step=lambda: executor.spin_once(timeout_sec=0.05),
                 what="message received")
        return received[0]
    finally:
        executor.shutdown()
        node.destroy_node()


def test_component_status_levels_are_the_seeds_five() -> None:
    """ComponentStatus carries HEALTHY=0 ... GENERAL_FAILURE=4."""
    levels = [ComponentStatus.STATUS_HEALTHY, ComponentStatus.STATUS_FAILURE_ALGORITHM_LEVEL,
              ComponentStatus.STATUS_FAILURE_COMPONENT_LEVEL, ComponentStatus.STATUS_FAILURE_SYSTEM_LEVEL,
              ComponentStatus.STATUS_GENERAL_FAILURE]
    assert levels == [0, 1, 2, 3, 4]


def test_component_status_round_trips(ros_context: Context) -> None:
    """A ComponentStatus with every field set arrives unchanged over DDS."""
    msg = ComponentStatus(status=ComponentStatus.STATUS_FAILURE_SYSTEM_LEVEL, msg="lidar silent",
                          src_topics=["/scan"], src_components=["driver"], src_algorithms=["slam"])
    msg.header.stamp.sec = 42
    got = _round_trip(ros_context, ComponentStatus, msg)
    assert got == msg


def test_event_trace_round_trips(ros_context: Context) -> None:
    """An EventTrace with every field set arrives unchanged over DDS."""
    msg = EventTrace(event_name="low_battery", event_id="abc", values_json='{"/battery_level.data": 9.5}',
                     action_name="navigator.stop", success=True, outcome="True", latency_s=0.0012)
    msg.trigger_stamp.sec = 7
    msg.trigger_stamp.nanosec = 5
    got = _round_trip(ros_context, EventTrace, msg)
    assert got == msg


def test_execute_method_has_the_contracted_fields() -> None:
    """ExecuteMethod: name, kwargs_json -> success, error_msg, response_json."""
    assert list(ExecuteMethod.Request.get_fields_and_field_types()) == ["name", "kwargs_json"]
    assert list(ExecuteMethod.Response.get_fields_and_field_types()) == ["success", "error_msg", "response_json"]
