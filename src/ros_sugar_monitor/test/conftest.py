"""Shared Sugar fixtures: private ROS domain, Context per test, supervised child processes, a probe node."""

import os
from collections.abc import Iterator
from pathlib import Path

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


@pytest.fixture
def source(ros_context: Context) -> Iterator[Node]:
    """A node of the test's Context, to publish from (spun by the test where it needs to be)."""
    node = Node("source", context=ros_context)
    yield node
    node.destroy_node()


@pytest.fixture
def importable_here(monkeypatch: pytest.MonkeyPatch) -> None:
    """This directory on the PYTHONPATH of the processes a test starts: its recipes and components import."""
    here = str(Path(__file__).resolve().parent)
    monkeypatch.setenv("PYTHONPATH", f"{here}{os.pathsep}{os.environ.get('PYTHONPATH', '')}")
