"""Shared Sugar fixtures: private ROS domain, Context per test, reaped child processes."""

from ros_sugar.testing.fixtures import *  # noqa: F403
