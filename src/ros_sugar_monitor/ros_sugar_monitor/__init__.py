"""Sugar's ROS edge: the Monitor node, the Launcher and their executables."""

from typing import Any

__all__ = ["Monitor"]


def __getattr__(name: str) -> Any:
    if name == "Monitor":  # imported on first use: the package's pure parts need no rclpy
        from .monitor import Monitor

        return Monitor
    raise AttributeError(f"module 'ros_sugar_monitor' has no attribute {name!r}")
