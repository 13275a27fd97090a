"""Service calls from a test's node (spun on another thread), with deadlines.

The graph's word that a service is there can be wrong for a while: after a kill -9 the dead
server's endpoints linger, and rmw_fastrtps then says "not available" (a dead server's request
reader and reply writer counted unevenly) for up to ~20 s, while the live server has matched and
would answer. So the graph is not a gate here: a call with ``retry=True`` (for queries: get_state,
a getter) is sent, and sent again every `ATTEMPT` seconds (or at once when the graph starts to show
the service) until an answer comes; a request that changes something (a transition) is sent once,
after waiting for the graph at most `ATTEMPT` seconds: ``retry=False``.
"""

from __future__ import annotations

import functools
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
        client = self._clients.get(name)
        if client is None:
            client = self._clients[name] = self.node.create_client(srv_type, name)
        if not retry:
            if not client.service_is_ready():
                client.wait_for_service(timeout_sec=min(ATTEMPT, timeout / 2))
            future = client.call_async(request)
            try:
                wait_for(future.done, max(0.1, deadline - time.monotonic()), what=f"an answer of {name}")
            except TimeoutError:
                client.remove_pending_request(future)
                raise
            return future.result()
        while True:
            seen = client.service_is_ready()
            future = client.call_async(request)
            try:
                wait_for(functools.partial(_answered_or_seen, future, seen, client),
                         max(0.1, min(ATTEMPT, deadline - time.monotonic())), what=f"an answer of {name}")
            except TimeoutError:
                pass
            if future.done():
                return future.result()
            client.remove_pending_request(future)
            if time.monotonic() >= deadline:
                raise TimeoutError(f"{name}: no answer within {timeout:g} s")

    def close(self) -> None:
        for client in self._clients.values():
            self.node.destroy_client(client)
        self._clients.clear()


def _answered_or_seen(future: Any, seen: bool, client: Any) -> bool:
    """The answer is in, or the graph shows the service that it did not show when the request went."""
    return bool(future.done() or (not seen and client.service_is_ready()))


def call_service(node: Node, srv_type: Any, name: str, request: Any, timeout: float = 20.0, *,
                 retry: bool = False) -> Any:
    """One call of `name` from `node` (see `ServiceCaller.call`), its client made and destroyed here."""
    caller = ServiceCaller(node)
    try:
        return caller.call(srv_type, name, request, timeout, retry=retry)
    finally:
        caller.close()
