"""Sugar's ROS edge: the Monitor node, the Launcher and their executables."""

from .launcher import LaunchError, Launcher

__all__ = ["LaunchError", "Launcher"]
