"""`component` executable. Until the Launcher issue lands: a lifecycle node named
`component` (rename with ``--ros-args -r __node:=<name>``) that runs until SIGINT/SIGTERM."""

from __future__ import annotations

from rclpy.context import Context
from rclpy.lifecycle import LifecycleNode
from rclpy.node import Node

from .._spin import spin_node


def _make_component(context: Context) -> Node:
    node = LifecycleNode("component", context=context)
    node.get_logger().info(f"component '{node.get_name()}' ready")
    return node


def main() -> int:
    return spin_node(_make_component)


if __name__ == "__main__":
    raise SystemExit(main())
