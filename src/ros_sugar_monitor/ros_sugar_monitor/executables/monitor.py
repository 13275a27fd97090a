"""`monitor` executable. Until the Monitor issue lands: a node named `monitor` that runs
until SIGINT/SIGTERM and exits 0."""

from __future__ import annotations

from rclpy.context import Context
from rclpy.node import Node

from .._spin import spin_node


def _make_monitor(context: Context) -> Node:
    node = Node("monitor", context=context)
    node.get_logger().info("monitor 'monitor' ready")
    return node


def main() -> int:
    return spin_node(_make_monitor)


if __name__ == "__main__":
    raise SystemExit(main())
