"""A stand-in for the `monitor` executable (test_monitor_watch.py): a node named by the Launcher's arguments that
subscribes to sugar/started (the Launcher's readiness check) and publishes the Monitor's heartbeat on
``~/status`` at 5 Hz with its SUGAR_INSTANCE_ID, as the contract says. $STAND_IN_EXIT_AFTER (seconds): it then
exits with 1 (a Monitor that keeps crashing)."""

from __future__ import annotations

import os
import threading

from rclpy.context import Context
from rclpy.node import Node
from std_msgs.msg import String

from ros_sugar_monitor._spin import spin_node
from ros_sugar_msgs.msg import ComponentStatus


def _make(context: Context) -> Node:
    node = Node("monitor", context=context)
    instance = os.environ.get("SUGAR_INSTANCE_ID", "")
    status = node.create_publisher(ComponentStatus, "~/status", 10)
    node.create_timer(0.2, lambda: status.publish(ComponentStatus(status=0, instance_id=instance)))
    node.create_subscription(String, "sugar/started", lambda _msg: None, 10)
    exit_after = os.environ.get("STAND_IN_EXIT_AFTER")
    if exit_after:
        threading.Timer(float(exit_after), lambda: os._exit(1)).start()
    return node


if __name__ == "__main__":
    raise SystemExit(spin_node(_make))
