"""Shared Sugar fixtures: private ROS domain, Context per test, supervised child processes."""

from ros_sugar.testing.fixtures import *  # noqa: F403
from ros_sugar_monitor.testing import *  # noqa: F403
