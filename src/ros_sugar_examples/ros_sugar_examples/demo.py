"""`make demo`: a battery publisher and the Monitor executable, end to end; exits 0 by itself."""

from __future__ import annotations

import signal
import sys

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import Float32

from ros_sugar.testing import ChildProcesses, wait_for


def main() -> int:
    children = ChildProcesses()
    context = Context()
    rclpy.init(context=context)
    node = Node("battery", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        monitor = children.run_ros("ros_sugar_monitor", "monitor")
        wait_for(lambda: "monitor" in node.get_node_names(), 30.0, what="monitor in the ROS graph")
        print("demo: monitor is up")
        pub = node.create_publisher(Float32, "/battery_level", 10)
        for level in range(100, -1, -10):
            pub.publish(Float32(data=float(level)))
            executor.spin_once(timeout_sec=0.02)
        print("demo: published battery levels 100 -> 0 on /battery_level")
        code = children.stop(monitor, signal.SIGINT)
        print(f"demo: monitor exited with {code}")
        return code
    finally:
        children.reap()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


if __name__ == "__main__":
    sys.exit(main())
