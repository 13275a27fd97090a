"""Service calls from a test's node (spun on another thread), with deadlines (`ros_sugar.core.service_call`:
why the graph is not a gate). A call with ``retry=True`` (for queries: get_state, a getter) is sent again
every `ATTEMPT` seconds until an answer comes; a request that changes something (a transition) is sent
once, after waiting for the graph at most `ATTEMPT` seconds: ``retry=False``."""

from __future__ import annotations

import time
from typing import Any

from rclpy.node import Node

from ros_sugar.core.service_call import call_once, call_until_answered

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
        if retry:
            response = call_until_answered(client, request, deadline, attempt=ATTEMPT)
        else:
            response = call_once(client, request, deadline, graph_wait=min(ATTEMPT, timeout / 2))
        if response is None:
            raise TimeoutError(f"{name}: no answer within {timeout:g} s")
        return response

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
