"""Pytest fixtures: a private ROS_DOMAIN_ID per test session, a Context per test.

Import everything into a package's ``test/conftest.py``: ``from ros_sugar.testing.fixtures import *``.
(The `processes` fixture is in `ros_sugar_monitor.testing`: process supervision is the monitor's.)
"""

from __future__ import annotations

import fcntl
import os
from collections.abc import Iterator
from pathlib import Path
from typing import IO, TYPE_CHECKING

import pytest

if TYPE_CHECKING:
    from rclpy.context import Context

__all__ = ["ros_context", "ros_domain"]

_LOCK_DIR = Path(os.environ.get("TMPDIR", "/tmp"))


def _claim_domain() -> tuple[int, IO[str]]:
    """Claim a domain id no other running Sugar test session holds (an flock per id)."""
    start = os.getpid() % 100
    for offset in range(101):
        domain = 1 + (start + offset) % 101
        lock = open(_LOCK_DIR / f"ros_sugar_domain_{domain}.lock", "w")
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            lock.close()
            continue
        return domain, lock
    raise RuntimeError("every ROS_DOMAIN_ID 1..101 is held by another test session")


@pytest.fixture(scope="session", autouse=True)
def ros_domain() -> Iterator[int]:
    """This session's own ROS_DOMAIN_ID, with discovery limited to localhost, and Fast DDS's intra-process
    delivery off (`ros_sugar.core.fastdds`); children inherit them."""
    from ros_sugar.core.fastdds import PROFILE_ENV, disable_intraprocess_delivery

    domain, lock = _claim_domain()
    saved = {k: os.environ.get(k) for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", *PROFILE_ENV)}
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    # a session makes a participant per test in one process: no intra-process delivery (a deadlock)
    disable_intraprocess_delivery()
    try:
        yield domain
    finally:
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value
        lock.close()


@pytest.fixture
def ros_context(ros_domain: int) -> Iterator[Context]:
    """A fresh, initialised rclpy Context for one test; shut down afterwards."""
    import rclpy
    from rclpy.context import Context
    from rclpy.utilities import try_shutdown

    context = Context()
    rclpy.init(context=context, domain_id=ros_domain)
    try:
        yield context
    finally:
        try_shutdown(context=context)

