"""Pytest fixture over `ros_sugar_monitor.processes`, for the tests of packages that start processes.

Import it into a package's ``test/conftest.py``: ``from ros_sugar_monitor.testing import *``
(next to ``from ros_sugar.testing.fixtures import *``, which gives the private ROS domain that
the children inherit).
"""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from .processes import ProcessSupervisor

__all__ = ["processes"]


@pytest.fixture
def processes() -> Iterator[ProcessSupervisor]:
    """Start child processes through this; after the test every one is stopped and reaped, its log removed."""
    with ProcessSupervisor() as supervisor:
        yield supervisor
