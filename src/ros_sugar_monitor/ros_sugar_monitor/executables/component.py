"""`component` executable: one Sugar component in its own process.

Until the Launcher issue lands it runs a plain `BaseComponent`, named by
``--ros-args -r __node:=<name>``: a lifecycle node with its status heartbeat,
``execute_method`` service and lifecycle services, driven by any lifecycle manager.
"""

from __future__ import annotations

from rclpy.context import Context
from rclpy.node import Node

from ros_sugar.core.base_component import BaseComponent

from .._spin import spin_node


def _make_component(context: Context) -> Node:
    component = BaseComponent("component")
    component.init_node(context=context)
    return component


def main() -> int:
    return spin_node(_make_component, multithreaded=True)


if __name__ == "__main__":
    raise SystemExit(main())
