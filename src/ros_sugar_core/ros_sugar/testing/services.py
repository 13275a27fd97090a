"""Service calls from a test's node (spun on another thread), with deadlines.

Discovery can be late, and wrong for a while: after a kill -9 the dead server's endpoints linger,
so ``wait_for_service`` may say yes before the live server has matched this client; and Fast DDS
has been seen (once in ~1600 runs) never to match one client with a server other clients reach.
So a client that is still unmatched after `ATTEMPT` seconds is made anew, and a call with
``retry=True`` (for queries: get_state, a getter) is sent again every `ATTEMPT` seconds until an
answer comes. A request that changes something (a transition) is sent once: ``retry=False``.
"""

from __future__ import annotations

import time
from typing import Any

from rclpy.node import Node

from .waiting import wait_for

__all__ = ["ATTEMPT", "ServiceCaller", "call_service"]

ATTEMPT = 2.0  # seconds: one look for a matched server, one wait for an answer to a retried query


class ServiceCaller:
    """Calls services from `node`; one client per service name, kept between calls (`close` ends them)."""

    def __init__(self, node: Node) -> None:
        self.node = node
        self._clients: dict[str, Any] = {}

    def call(self, srv_type: Any, name: str, request: Any, timeout: float = 20.0, *, retry: bool = False) -> Any:
        """The answer of `name` to `request` within `timeout` seconds, else TimeoutError naming it."""
        deadline = time.monotonic() + timeout
        while True:
            client = self._clients.get(name)
            if client is None:
                client = self._clients[name] = self.node.create_client(srv_type, name)
            left = deadline - time.monotonic()
            if client.wait_for_service(timeout_sec=max(0.1, min(ATTEMPT, left))):
                future = client.call_async(request)
                wait = min(ATTEMPT, left) if retry else left
                try:
                    wait_for(future.done, max(0.1, wait), what=f"an answer of {name}")
                    return future.result()
                except TimeoutError:
                    client.remove_pending_request(future)
                    if not retry:
                        raise
            else:
                self.node.destroy_client(self._clients.pop(name))
            if time.monotonic() >= deadline:
                raise TimeoutError(f"{name}: no answer within {timeout:g} s")

    def close(self) -> None:
        for client in self._clients.values():
            self.node.destroy_client(client)
        self._clients.clear()


def call_service(node: Node, srv_type: Any, name: str, request: Any, timeout: float = 20.0, *,
                 retry: bool = False) -> Any:
    """One call of `name` from `node` (see `ServiceCaller.call`), its client made and destroyed here."""
    caller = ServiceCaller(node)
    try:
        return caller.call(srv_type, name, request, timeout, retry=retry)
    finally:
        caller.close()
