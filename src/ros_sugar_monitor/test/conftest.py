"""Shared Sugar fixtures: private ROS domain, Context per test, supervised child processes, a probe node."""

from collections.abc import Iterator

import pytest
from rclpy.context import Context
from rclpy.node import Node

from ros_sugar.testing import Spinning
from ros_sugar.testing.fixtures import *  # noqa: F403
from ros_sugar_monitor.testing import *  # noqa: F403


@pytest.fixture
def probe(ros_context: Context) -> Iterator[Node]:
    """A node of the test's own, spun on a thread: service calls, subscriptions (a test file may define its own)."""
    node = Node("test_probe", context=ros_context)
    with Spinning(ros_context, node):
        yield node
    node.destroy_node()
