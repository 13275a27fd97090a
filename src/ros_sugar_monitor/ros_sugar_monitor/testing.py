"""Pytest fixture over `ros_sugar_monitor.processes`, for the tests of packages that start processes.

Import it into a package's ``test/conftest.py``: ``from ros_sugar_monitor.testing import *``
(next to ``from ros_sugar.testing.fixtures import *``, which gives the private ROS domain that
the children inherit).
"""

from __future__ import annotations

import signal
from collections.abc import Iterator

import pytest

from .processes import ManagedProcess, ProcessSupervisor, group_members, proc_table

__all__ = ["child_pids", "group_alive", "interrupt_and_expect_a_clean_exit", "processes"]


@pytest.fixture
def processes() -> Iterator[ProcessSupervisor]:
    """Start child processes through this; after the test every one is stopped and reaped, its log removed."""
    with ProcessSupervisor() as supervisor:
        yield supervisor


def child_pids(pid: int) -> list[int]:
    """The pids whose parent is `pid` now (read from /proc)."""
    return [child for child, parent, _, _ in proc_table() if parent == pid]


def group_alive(pgid: int) -> bool:
    """Whether any process of group `pgid` still runs (zombies do not count)."""
    return any(state not in ("Z", "X") for _, _, state in group_members(pgid))


def interrupt_and_expect_a_clean_exit(proc: ManagedProcess, children: int) -> None:
    """SIGINT to a process running a recipe with `children` child processes: exit 0, no traceback, and
    nothing left running in any child's process group."""
    kids = child_pids(proc.pid)
    assert len(kids) == children, proc.output()
    proc.send_signal(signal.SIGINT)
    assert proc.wait(20.0) == 0, proc.output()
    assert not any(group_alive(pid) for pid in kids), proc.output()
    assert "Traceback" not in proc.output(), proc.output()
