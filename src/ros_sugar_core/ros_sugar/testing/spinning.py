"""Spin nodes on a background single-threaded executor for the length of a test."""

from __future__ import annotations

import threading
from types import TracebackType
from typing import Any

STOP_TIMEOUT = 5.0  # seconds for the spin to end at the end of the block; longer is a stuck callback: an error


class Spinning:
    """``with Spinning(context, node_a, node_b) as spin:`` spins the nodes until the block ends.

    The block's end stops the spin and waits for its thread (`ros_sugar.core.spin_thread`): the nodes
    may then be destroyed. A spin that does not end (a callback stuck) fails the test, and its nodes
    are left as they are (a Sugar node's `destroy_node` refuses while it is spun)."""

    def __init__(self, context: Any, *nodes: Any) -> None:
        from ros_sugar.core.spin_thread import SpinThread

        self._spin = SpinThread(context, *nodes, name="test")
        self.executor = self._spin.executor

    def close(self) -> None:
        if not self._spin.stop(STOP_TIMEOUT):
            raise AssertionError(f"the test's spin did not end within {STOP_TIMEOUT:g} s of its stop (a callback is "
                                 "stuck): its nodes are left undestroyed")

    def __enter__(self) -> Spinning:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


class Recorder:
    """Subscribe `node` to `topic_name` and keep every message received, in order."""

    def __init__(self, node: Any, msg_type: Any, topic_name: str, depth: int = 100) -> None:
        self.messages: list[Any] = []
        self._lock = threading.Lock()
        node.create_subscription(msg_type, topic_name, self._store, depth)

    def _store(self, msg: Any) -> None:
        with self._lock:
            self.messages.append(msg)

    def snapshot(self) -> list[Any]:
        with self._lock:
            return list(self.messages)
