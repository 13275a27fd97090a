"""Sugar's ROS edge: the Monitor node, the Launcher and their executables."""

from .launcher import Launcher, LaunchError

__all__ = ["LaunchError", "Launcher"]
