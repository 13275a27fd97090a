"""Spin nodes on a background single-threaded executor for the length of a test."""

from __future__ import annotations

import threading
from types import TracebackType
from typing import Any


class Spinning:
    """``with Spinning(context, node_a, node_b) as spin:`` spins the nodes until the block ends."""

    def __init__(self, context: Any, *nodes: Any) -> None:
        from rclpy.executors import SingleThreadedExecutor

        self.executor = SingleThreadedExecutor(context=context)
        for node in nodes:
            self.executor.add_node(node)
        self._thread = threading.Thread(target=self._spin, name="sugar-test-spin", daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        from rclpy.executors import ExternalShutdownException

        try:
            self.executor.spin()
        except ExternalShutdownException:
            pass

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=5.0)
        self._thread.join(timeout=5.0)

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
