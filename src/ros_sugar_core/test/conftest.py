"""Shared Sugar fixtures: private ROS domain, Context per test."""

from ros_sugar.testing.fixtures import *  # noqa: F403
