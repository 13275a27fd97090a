"""Sugar's ROS edge: the Monitor node, the Launcher and their executables."""

from typing import Any

__all__ = ["LaunchError", "Launcher", "Monitor"]


def __getattr__(name: str) -> Any:
    # imported on first use: the package's pure parts (health, processes) need no rclpy
    if name == "Monitor":
        from .monitor import Monitor

        return Monitor
    if name in ("Launcher", "LaunchError"):
        from . import launcher

        return getattr(launcher, name)
    raise AttributeError(f"module 'ros_sugar_monitor' has no attribute {name!r}")
