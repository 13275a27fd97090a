"""How the bench's raw rclpy floors spin: plain ``rclpy.spin`` until SIGINT/SIGTERM, then exit 0.

Only rclpy is imported here (no Sugar module), so the floors' memory and start-up stay raw rclpy's.
"""

from __future__ import annotations

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.utilities import try_shutdown


def spin(node: Node) -> int:
    """Spin `node` until a signal, tear it down, return 0 (the process's exit code)."""
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        try_shutdown()
    return 0
