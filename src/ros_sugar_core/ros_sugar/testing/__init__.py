"""Test helpers shared by every Sugar package: ROS isolation, deadline waits, child processes.

Use from a package's ``test/conftest.py`` with ``from ros_sugar.testing.fixtures import *``.
"""

from .processes import ChildProcesses, resolve_executable
from .spinning import Recorder, Spinning
from .waiting import wait_for

__all__ = ["ChildProcesses", "Recorder", "Spinning", "resolve_executable", "wait_for"]
